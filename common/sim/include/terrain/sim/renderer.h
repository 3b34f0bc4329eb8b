#pragma once
// CPU ray-casting RGB-D renderer with a Kinect-v2-like sensor model: depth noise growing with
// range and incidence, missing returns (random, dark surfaces, grazing angles, out of range),
// flying pixels at depth edges, colour registered to depth, and per-pixel labels.
// Every pixel's noise comes from a hash of (seed, frame index, pixel), so the output does not
// depend on the number of threads or their scheduling.
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "common/sim/sim_options.pb.h"
#include "terrain/dataset/frame.h"
#include "terrain/sim/world.h"

namespace terrain {
namespace sim {

// Intrinsics of the camera options (principal point resolved, depth limits and scale).
map_types::CameraModel IntrinsicsOf(const CameraModelOptions& options);

class Renderer {
 public:
  // Throws std::invalid_argument on inconsistent options (min_depth >= max_depth, ...).
  Renderer(const World& world, CameraModelOptions options, uint64_t seed, int threads);

  const map_types::CameraModel& intrinsics() const { return intrinsics_; }
  // Renders one frame: depth (0 = missing), rgb, labels (255 = nothing within range), pose.
  // `moving`: primitives of moving objects at this frame's time (moving_objects.h), drawn
  // over the world, labelled 255, shaded without shadows.
  dataset::Frame Render(const Eigen::Isometry3d& camera_to_world, int64_t stamp_ns,
                        uint64_t frame_index, const std::vector<Primitive>& moving = {}) const;

  // The depth noise sigma [m] at depth z [m], incidence cosine and direct infrared irradiance
  // (World::Shade) — the model the tests check.
  double DepthSigma(double z, double cos_incidence, double sun_infrared = 0.0) const;

 private:
  const World& world_;
  CameraModelOptions options_;
  map_types::CameraModel intrinsics_;
  uint64_t seed_;
  int threads_;
};

}  // namespace sim
}  // namespace terrain
