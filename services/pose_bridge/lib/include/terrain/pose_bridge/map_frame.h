#pragma once
// The map frame of eq. 1, p^M = M^-1 * C * p^C, and the conventions around it.
//
// Frames:
//   camera optical (C's child): x right, y down, z forward (the image axes; what SLAM and
//                               TUM trajectories give the pose of).
//   camera body:                x forward, y left, z up, same origin as the optical frame.
//                               p_optical = kOpticalFromBody * p_body, with
//                               kOpticalFromBody = [0 -1 0; 0 0 -1; 1 0 0].
//   world W:                    the trajectory's frame (ORB-SLAM2: the first camera's optical
//                               frame; ground truth: the motion-capture / simulator frame).
//   gravity frame G:            z up (along the ground plane's normal), x the first camera's
//                               viewing direction projected on the ground, y left.
//   map:                        the planner's frame, x forward, y left, z up.
// Composition: camera_to_map = M^-1 * G_from_W * camera_to_world, where G_from_W is the
// one-time gravity alignment (identity, a given rotation, or from the ground plane) and M is
// the configured pose of the map in G. Eq. 1's M (world -> map) is thus (G_from_W)^-1 * M.
// The wire type's camera_to_map keeps the optical camera frame (p_map = T * p_optical);
// BodyPoseFromOptical gives the body-aligned pose of the camera when a consumer wants it.
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "services/pose_bridge/lib/pose_bridge_options.pb.h"

namespace terrain {
namespace pose_bridge {

// Rotation with p_optical = OpticalFromBody() * p_body.
Eigen::Matrix3d OpticalFromBody();

// camera_body_to_X = camera_optical_to_X * OpticalFromBody() (any target frame X).
Eigen::Isometry3d BodyPoseFromOptical(const Eigen::Isometry3d& optical_to_frame);
// The inverse conversion.
Eigen::Isometry3d OpticalPoseFromBody(const Eigen::Isometry3d& body_to_frame);

// Transform3 options -> isometry. Throws std::invalid_argument on a non-unit quaternion
// (| |q| - 1 | > 1e-6) or non-finite values.
Eigen::Isometry3d ToIsometry(const Transform3& transform);

// R = Rz(yaw) * Ry(pitch) * Rx(roll) [rad].
Eigen::Matrix3d RotationFromRpy(double roll_rad, double pitch_rad, double yaw_rad);

// A plane n . p + offset = 0 with unit normal n pointing to the side of the frame's origin
// (for a fit in camera coordinates: towards the camera, i.e. up).
struct GroundPlane {
  Eigen::Vector3d normal{0, 0, 1};
  double offset = 0;   // [m] = height of the frame origin above the plane
  size_t inliers = 0;  // points within inlier_distance of the final plane
  double rms_m = 0;    // [m] RMS distance of the inliers to the plane
};

// Fits the dominant ground plane of `points` (3 x N, [m], in a camera-like frame whose expected
// up is (0, -cos(pitch), -sin(pitch)), pitch = options.expected_pitch_rad) robustly: seeded
// RANSAC over planes whose normal is within max_tilt of the expected up and that lie below the
// origin (walls, ceilings and objects above the camera are rejected), then least-squares (PCA)
// refinement on the inliers. Throws std::runtime_error if fewer than 3 points, or no plane
// holds min_inlier_fraction of them.
GroundPlane FitGroundPlane(const Eigen::Matrix3Xd& points, const GroundPlaneOptions& options);

// G_from_W for a ground plane given in W: rotation making the plane normal +z and the view
// direction `forward_in_w` (e.g. the first camera's optical z in W) +x after projection on
// the plane (if it is nearly vertical, `fallback_forward_in_w` is used); with
// `origin_on_ground` the translation moves W's origin to its height above the plane on z.
Eigen::Isometry3d GravityAlignmentFromPlane(const GroundPlane& plane_in_w,
                                            const Eigen::Vector3d& forward_in_w,
                                            const Eigen::Vector3d& fallback_forward_in_w,
                                            bool origin_on_ground);

// The map frame: gravity alignment (once) and the map transform M.
class MapFrame {
 public:
  // Validates the options; throws std::invalid_argument naming the field on a bad transform.
  explicit MapFrame(const MapFrameOptions& options = MapFrameOptions());

  // False in GROUND_PLANE mode until AlignToGroundPlane succeeded.
  bool ready() const { return ready_; }
  MapFrameOptions::GravityAlignment mode() const { return options_.gravity_alignment(); }

  // GROUND_PLANE mode, once: fits the ground in `points_camera` (3 x N [m], in the optical
  // frame of a camera whose pose in W is `camera_to_world`, typically the first frame's, identity
  // for ORB-SLAM2) and fixes G_from_W. Throws std::logic_error if the mode differs or the frame
  // is already aligned, std::runtime_error if no ground plane is found (then still not ready).
  GroundPlane AlignToGroundPlane(const Eigen::Matrix3Xd& points_camera,
                                 const Eigen::Isometry3d& camera_to_world = Eigen::Isometry3d::Identity());

  // G_from_W and M^-1 * G_from_W (= eq. 1's M^-1 from W). Throw std::logic_error if not ready.
  const Eigen::Isometry3d& gravity_from_world() const;
  Eigen::Isometry3d MapFromWorld() const;

  // Eq. 1: camera_to_map = M^-1 * G_from_W * camera_to_world. Throws std::logic_error if not ready.
  Eigen::Isometry3d CameraToMap(const Eigen::Isometry3d& camera_to_world) const;

 private:
  MapFrameOptions options_;
  Eigen::Isometry3d map_in_gravity_;  // M
  Eigen::Isometry3d gravity_from_world_;
  bool ready_ = false;
};

}  // namespace pose_bridge
}  // namespace terrain
