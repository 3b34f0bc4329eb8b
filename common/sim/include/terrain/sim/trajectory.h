#pragma once
// Hand-held camera trajectory: a back-and-forth sweep over the planning area at 0.5-1.5 m
// above the ground, looking down and ahead, with smooth wobble; never inside an object.
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "common/sim/sim_options.pb.h"
#include "terrain/sim/scenes.h"

namespace terrain {
namespace sim {

struct CameraPose {
  int64_t stamp_ns = 0;  // [ns]
  Eigen::Isometry3d camera_to_world = Eigen::Isometry3d::Identity();  // optical frame
};

// Optical frame (x right, y down, z forward) of a camera heading `yaw` (0 = +x, CCW),
// tilted `pitch` below the horizon and rolled `roll` about its axis [rad].
Eigen::Matrix3d CameraRotation(double yaw, double pitch, double roll);

// Throws std::invalid_argument on inconsistent options (e.g. height_min > height_max).
std::vector<CameraPose> MakeTrajectory(const Scene& scene, const TrajectoryOptions& options,
                                       uint64_t seed);

}  // namespace sim
}  // namespace terrain
