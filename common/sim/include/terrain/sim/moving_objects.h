#pragma once
// Objects that move through the simulated world over time (MovingObjectsOptions): people who
// walk across the camera's path and leave, pushed carts. Each appears at the start of a
// straight crossing on the ground, walks it at constant speed (optionally standing still
// halfway) and is gone at its end. They are rendered on top
// of the static world (Renderer::Render's `moving`), labelled 255 ("no class") and cast no
// shadows; their footprint over time is the ground truth of what really stood where.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/sim/sim_options.pb.h"
#include "terrain/sim/trajectory.h"
#include "terrain/sim/world.h"

namespace terrain {
namespace sim {

struct MovingObject {
  enum class Kind : uint8_t { kPerson, kCart };
  Kind kind = Kind::kPerson;
  Eigen::Vector2d from = Eigen::Vector2d::Zero();  // crossing start on the ground (x, y) [m]
  Eigen::Vector2d to = Eigen::Vector2d::Zero();    // crossing end [m]
  int64_t start_ns = 0;            // when it leaves `from` [ns], the trajectory's clock
  double speed = 1.2;              // [m/s]
  double stand_s = 0.0;            // standing still halfway [s]
  double footprint_radius = 0.25;  // [m] of the disc it occupies on the ground
  Hsv colour;                      // clothing / cart colour
  Hsv second_colour;               // trousers / handle

  // When it reaches `to` and leaves the scene [ns].
  int64_t end_ns() const;
  // Whether it is in the scene at `stamp_ns` (start_ns <= stamp_ns <= end_ns()).
  bool PresentAt(int64_t stamp_ns) const;
  // Ground position (x, y) along the crossing at `stamp_ns` [m] (clamped to from / to).
  Eigen::Vector2d PositionAt(int64_t stamp_ns) const;
  // Whether the ground point (x, y) [m] lies in the object's footprint at `stamp_ns`.
  bool Occupies(double x, double y, int64_t stamp_ns) const;
  // The primitives at `stamp_ns` standing on the world's ground; none when not present.
  std::vector<Primitive> PrimitivesAt(int64_t stamp_ns, const World& world) const;
};

// The scene's moving objects: people and carts cross the trajectory at evenly spread frames,
// `cross_distance` ahead of the camera, perpendicular to its heading, timed to be in front of
// it then; with blocker_until, first people standing side by side in the scene's passage
// (Scene::passage).
// Seeded; throws std::invalid_argument for options out of range or blocker_until in a scene
// without a passage.
std::vector<MovingObject> MakeMovingObjects(const MovingObjectsOptions& options,
                                            const std::vector<CameraPose>& trajectory,
                                            uint64_t seed, const Scene& scene);

// Every moving object's primitives at `stamp_ns`.
std::vector<Primitive> MovingPrimitivesAt(const std::vector<MovingObject>& objects,
                                          int64_t stamp_ns, const World& world);

}  // namespace sim
}  // namespace terrain
