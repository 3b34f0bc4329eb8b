#include "terrain/sim/moving_objects.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

namespace terrain {
namespace sim {
namespace {

constexpr double kPersonRadius = 0.22;             // body cylinder [m]
constexpr double kPersonBodyHeight = 1.45;         // [m] from the ground to the shoulders
constexpr double kHeadRadius = 0.11;               // [m]
const Eigen::Vector3d kCartHalf(0.45, 0.3, 0.45);  // [m]

Primitive Part(Shape shape, const Eigen::Vector3d& centre, const Eigen::Vector3d& half, double yaw,
               const Hsv& colour) {
  Primitive p;
  p.shape = shape;
  p.centre = centre;
  p.half = half;
  p.yaw = yaw;
  p.class_id = 255;  // no class
  p.material.base = colour;
  p.material.point_variation = 0.03;
  p.material.patch_variation = 0.05;
  DeriveBounds(&p);
  return p;
}

// Clothing colours: saturated or dark, unlike the terrain.
Hsv ClothingColour(std::mt19937_64& rng) {
  static const Hsv palette[] = {{0, 0.8, 0.7},  {220, 0.7, 0.6}, {50, 0.9, 0.9}, {280, 0.5, 0.5},
                                {0, 0.0, 0.15}, {200, 0.2, 0.9}, {20, 0.7, 0.5}, {330, 0.6, 0.8}};
  std::uniform_int_distribution<size_t> pick(0, sizeof(palette) / sizeof(palette[0]) - 1);
  return palette[pick(rng)];
}

// An object of `kind` crossing from `from` to `to` at `speed` [m/s], leaving at `start_ns` and
// standing `stand_s` halfway: its footprint and colours by kind (the clothing colour drawn from
// `rng`).
MovingObject Crossing(MovingObject::Kind kind, const Eigen::Vector2d& from, const Eigen::Vector2d& to, double speed,
                      int64_t start_ns, double stand_s, std::mt19937_64& rng) {
  MovingObject o;
  o.kind = kind;
  o.from = from;
  o.to = to;
  o.speed = speed;
  o.start_ns = start_ns;
  o.stand_s = stand_s;
  const bool person = kind == MovingObject::Kind::kPerson;
  o.footprint_radius = person ? kPersonRadius + 0.03 : kCartHalf.norm();
  o.colour = ClothingColour(rng);
  o.second_colour = person ? Hsv{220, 0.5, 0.25} : Hsv{0, 0.0, 0.3};
  return o;
}

}  // namespace

Eigen::Vector2d MovingObject::PositionAt(int64_t stamp_ns) const {
  const double length = (to - from).norm();
  const double walk = length / speed;  // [s]
  double t = static_cast<double>(stamp_ns - start_ns) * 1e-9;
  if (t <= 0.0 || length <= 0.0) return from;
  // Walk to the middle, stand, walk on.
  const double half_walk = 0.5 * walk;
  if (t > half_walk) t = t < half_walk + stand_s ? half_walk : t - stand_s;
  const double s = std::min(1.0, t / walk);
  return from + s * (to - from);
}

int64_t MovingObject::end_ns() const {
  const double walk = (to - from).norm() / speed + stand_s;  // [s]
  return start_ns + static_cast<int64_t>(walk * 1e9);
}

bool MovingObject::PresentAt(int64_t stamp_ns) const {
  return stamp_ns >= start_ns && stamp_ns <= end_ns();
}

bool MovingObject::Occupies(double x, double y, int64_t stamp_ns) const {
  return PresentAt(stamp_ns) &&
         (Eigen::Vector2d(x, y) - PositionAt(stamp_ns)).norm() <= footprint_radius;
}

std::vector<Primitive> MovingObject::PrimitivesAt(int64_t stamp_ns, const World& world) const {
  if (!PresentAt(stamp_ns)) return {};
  const Eigen::Vector2d p = PositionAt(stamp_ns);
  const double ground = world.GroundHeight(p.x(), p.y());
  const Eigen::Vector2d dir = to - from;
  const double yaw = std::atan2(dir.y(), dir.x());
  std::vector<Primitive> parts;
  if (kind == Kind::kPerson) {
    const double legs = 0.8;  // [m] trousers up to here
    parts.push_back(Part(Shape::kCylinder, Eigen::Vector3d(p.x(), p.y(), ground + 0.5 * legs),
                         Eigen::Vector3d(kPersonRadius * 0.8, kPersonRadius * 0.8, 0.5 * legs), 0.0,
                         second_colour));
    const double torso = kPersonBodyHeight - legs;
    parts.push_back(Part(Shape::kCylinder,
                         Eigen::Vector3d(p.x(), p.y(), ground + legs + 0.5 * torso),
                         Eigen::Vector3d(kPersonRadius, kPersonRadius, 0.5 * torso), 0.0, colour));
    parts.push_back(Part(
        Shape::kEllipsoid, Eigen::Vector3d(p.x(), p.y(), ground + kPersonBodyHeight + kHeadRadius),
        Eigen::Vector3d(kHeadRadius, kHeadRadius, 1.2 * kHeadRadius), 0.0, Hsv{25, 0.45, 0.75}));
  } else {
    parts.push_back(Part(Shape::kBox, Eigen::Vector3d(p.x(), p.y(), ground + 0.1 + kCartHalf.z()),
                         kCartHalf, yaw, colour));
  }
  return parts;
}

std::vector<MovingObject> MakeMovingObjects(const MovingObjectsOptions& options,
                                            const std::vector<CameraPose>& trajectory,
                                            uint64_t seed, const Scene& scene) {
  if (options.people() < 0 || options.carts() < 0 || !(options.walking_speed() > 0)) {
    throw std::invalid_argument("moving objects: people and carts must be >= 0, walking_speed > 0");
  }
  if (!(options.blocker_until() >= 0 && options.blocker_until() <= 1)) {
    throw std::invalid_argument("moving objects: blocker_until must be in [0, 1]");
  }
  if (options.blocker_until() > 0 && !scene.passage) {
    throw std::invalid_argument("moving objects: blocker_until needs a scene with a narrow passage (passage), not '" +
                                scene.name + "'");
  }
  std::vector<MovingObject> out;
  if (options.blocker_until() > 0 && !trajectory.empty()) {
    // People side by side across the passage, as many as fill its width, stand in it from the
    // first frame to blocker_until of the walk, then walk on through it and are gone: each a
    // crossing of 2 x 1.2 m centred on the passage.
    std::mt19937_64 rng(seed ^ 0x626c6f636b6572ULL);
    const Eigen::Vector2d along(std::cos(scene.passage_heading), std::sin(scene.passage_heading));
    const Eigen::Vector2d across(-along.y(), along.x());
    const double spacing = 2.0 * kPersonRadius - 0.04;  // shoulder to shoulder [m]
    const int count = std::max(1, static_cast<int>(std::ceil(scene.passage_width / spacing - 1e-9)));
    const double half = 1.2;  // [m]
    const int64_t t0 = trajectory.front().stamp_ns, t1 = trajectory.back().stamp_ns;
    const double speed = options.walking_speed();
    for (int k = 0; k < count; ++k) {
      const Eigen::Vector2d centre = *scene.passage + (k - 0.5 * (count - 1)) * spacing * across;
      out.push_back(Crossing(MovingObject::Kind::kPerson, centre - half * along, centre + half * along, speed,
                             t0 - static_cast<int64_t>(half / speed * 1e9),  // in the passage at the first frame
                             options.blocker_until() * static_cast<double>(t1 - t0) * 1e-9, rng));
    }
  }
  const int count = options.people() + options.carts();
  if (count == 0 || trajectory.empty()) return out;
  std::mt19937_64 rng(seed ^ 0x6d6f76696e67ULL);
  for (int k = 0; k < count; ++k) {
    // The frame it is timed to meet: spread over the trajectory's middle.
    const size_t meet = std::min(
        trajectory.size() - 1, static_cast<size_t>((k + 1.0) * trajectory.size() / (count + 1.0)));
    const Eigen::Isometry3d& cam = trajectory[meet].camera_to_world;
    Eigen::Vector3d view = cam.linear().col(2);  // optical axis in the world
    Eigen::Vector2d heading(view.x(), view.y());
    if (heading.norm() < 1e-6) heading = Eigen::Vector2d::UnitX();
    heading.normalize();
    const Eigen::Vector2d side(-heading.y(), heading.x());
    const Eigen::Vector2d centre = Eigen::Vector2d(cam.translation().x(), cam.translation().y()) +
                                   options.cross_distance() * heading;
    const MovingObject::Kind kind = k < options.people() ? MovingObject::Kind::kPerson : MovingObject::Kind::kCart;
    const bool left_to_right = std::uniform_int_distribution<int>(0, 1)(rng) == 1;
    const double speed = options.walking_speed() * (kind == MovingObject::Kind::kCart ? 0.7 : 1.0);
    // Halfway (in front of the camera) at the meeting frame.
    const double half_walk_s = options.cross_half_length() / speed;
    out.push_back(Crossing(kind, centre + (left_to_right ? -1.0 : 1.0) * options.cross_half_length() * side,
                           centre + (left_to_right ? 1.0 : -1.0) * options.cross_half_length() * side, speed,
                           trajectory[meet].stamp_ns - static_cast<int64_t>(half_walk_s * 1e9), options.stand_s(),
                           rng));
  }
  return out;
}

std::vector<Primitive> MovingPrimitivesAt(const std::vector<MovingObject>& objects,
                                          int64_t stamp_ns, const World& world) {
  std::vector<Primitive> out;
  for (const MovingObject& o : objects) {
    for (Primitive& p : o.PrimitivesAt(stamp_ns, world)) out.push_back(std::move(p));
  }
  return out;
}

}  // namespace sim
}  // namespace terrain
