#include "terrain/pose_bridge/map_frame.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

namespace terrain {
namespace pose_bridge {
namespace {

// Inlier mask and count of a plane n.p + d = 0.
size_t CountInliers(const Eigen::Matrix3Xd& points, const Eigen::Vector3d& n, double d,
                    double threshold, std::vector<char>* mask) {
  size_t count = 0;
  if (mask != nullptr) mask->assign(static_cast<size_t>(points.cols()), 0);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (std::abs(n.dot(points.col(i)) + d) <= threshold) {
      ++count;
      if (mask != nullptr) (*mask)[static_cast<size_t>(i)] = 1;
    }
  }
  return count;
}

// Least-squares plane through the masked points: centroid and smallest principal axis.
bool FitPlanePca(const Eigen::Matrix3Xd& points, const std::vector<char>& mask,
                 Eigen::Vector3d* normal, double* offset) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  size_t n = 0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (!mask[static_cast<size_t>(i)]) continue;
    centroid += points.col(i);
    ++n;
  }
  if (n < 3) return false;
  centroid /= static_cast<double>(n);
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (!mask[static_cast<size_t>(i)]) continue;
    const Eigen::Vector3d c = points.col(i) - centroid;
    covariance += c * c.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  if (solver.info() != Eigen::Success) return false;
  *normal = solver.eigenvectors().col(0).normalized();  // smallest eigenvalue first
  *offset = -normal->dot(centroid);
  return true;
}

void CheckFinite(double v, const std::string& name) {
  if (!std::isfinite(v)) throw std::invalid_argument("'" + name + "' is not finite");
}

}  // namespace

Eigen::Matrix3d OpticalFromBody() {
  Eigen::Matrix3d r;
  // Columns: body x (forward) = optical z, body y (left) = optical -x, body z (up) = optical -y.
  r << 0, -1, 0,
       0, 0, -1,
       1, 0, 0;
  return r;
}

Eigen::Isometry3d BodyPoseFromOptical(const Eigen::Isometry3d& optical_to_frame) {
  Eigen::Isometry3d optical_from_body = Eigen::Isometry3d::Identity();
  optical_from_body.linear() = OpticalFromBody();
  return optical_to_frame * optical_from_body;
}

Eigen::Isometry3d OpticalPoseFromBody(const Eigen::Isometry3d& body_to_frame) {
  Eigen::Isometry3d body_from_optical = Eigen::Isometry3d::Identity();
  body_from_optical.linear() = OpticalFromBody().transpose();
  return body_to_frame * body_from_optical;
}

Eigen::Matrix3d RotationFromRpy(double roll_rad, double pitch_rad, double yaw_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Isometry3d ToIsometry(const Transform3& transform) {
  CheckFinite(transform.x_m(), "x_m");
  CheckFinite(transform.y_m(), "y_m");
  CheckFinite(transform.z_m(), "z_m");
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(transform.x_m(), transform.y_m(), transform.z_m());
  if (transform.has_quaternion()) {
    const auto& q = transform.quaternion();
    const Eigen::Quaterniond quat(q.w(), q.x(), q.y(), q.z());
    if (!quat.coeffs().allFinite() || std::abs(quat.norm() - 1.0) > 1e-6) {
      throw std::invalid_argument("quaternion (x y z w) must be finite with norm 1, got norm " +
                                  std::to_string(quat.norm()));
    }
    t.linear() = quat.normalized().toRotationMatrix();
  } else if (transform.has_rpy()) {
    const auto& r = transform.rpy();
    CheckFinite(r.roll_rad(), "roll_rad");
    CheckFinite(r.pitch_rad(), "pitch_rad");
    CheckFinite(r.yaw_rad(), "yaw_rad");
    t.linear() = RotationFromRpy(r.roll_rad(), r.pitch_rad(), r.yaw_rad());
  }
  return t;
}

GroundPlane FitGroundPlane(const Eigen::Matrix3Xd& points, const GroundPlaneOptions& options) {
  const Eigen::Index n = points.cols();
  if (n < 3) {
    throw std::runtime_error("ground plane: need at least 3 points, got " + std::to_string(n));
  }
  if (!points.allFinite()) throw std::runtime_error("ground plane: the points are not all finite");
  const double pitch = options.expected_pitch_rad();
  const Eigen::Vector3d up(0, -std::cos(pitch), -std::sin(pitch));
  const double cos_max_tilt = std::cos(options.max_tilt_rad());
  const double threshold = options.inlier_distance_m();

  // A candidate normal, oriented up; false if it is no ground (too tilted, or above the origin).
  auto acceptable = [&](Eigen::Vector3d* normal, double* offset) {
    if (normal->dot(up) < 0) {
      *normal = -*normal;
      *offset = -*offset;
    }
    return normal->dot(up) >= cos_max_tilt && *offset > 0;
  };

  std::mt19937_64 rng(options.seed());
  std::uniform_int_distribution<Eigen::Index> pick(0, n - 1);
  size_t best_count = 0;
  Eigen::Vector3d best_normal = up;
  double best_offset = 0;
  for (int it = 0; it < options.ransac_iterations(); ++it) {
    const Eigen::Index i0 = pick(rng), i1 = pick(rng), i2 = pick(rng);
    if (i0 == i1 || i1 == i2 || i0 == i2) continue;
    Eigen::Vector3d normal = (points.col(i1) - points.col(i0)).cross(points.col(i2) - points.col(i0));
    const double norm = normal.norm();
    if (norm < 1e-12) continue;
    normal /= norm;
    double offset = -normal.dot(points.col(i0));
    if (!acceptable(&normal, &offset)) continue;
    const size_t count = CountInliers(points, normal, offset, threshold, nullptr);
    if (count > best_count) {
      best_count = count;
      best_normal = normal;
      best_offset = offset;
    }
  }
  const size_t needed = std::max<size_t>(
      3, static_cast<size_t>(std::ceil(options.min_inlier_fraction() * static_cast<double>(n))));
  if (best_count < needed) {
    throw std::runtime_error("ground plane: no plane within " +
                             std::to_string(options.max_tilt_rad()) +
                             " rad of the expected up holds enough points (best " +
                             std::to_string(best_count) + " of " + std::to_string(n) +
                             ", need " + std::to_string(needed) + ")");
  }

  // Least-squares refinement on the inliers, a few rounds (the inlier set settles quickly).
  GroundPlane plane;
  plane.normal = best_normal;
  plane.offset = best_offset;
  std::vector<char> mask;
  for (int round = 0; round < 3; ++round) {
    CountInliers(points, plane.normal, plane.offset, threshold, &mask);
    Eigen::Vector3d normal;
    double offset = 0;
    if (!FitPlanePca(points, mask, &normal, &offset)) break;
    if (!acceptable(&normal, &offset)) break;  // keep the RANSAC plane
    plane.normal = normal;
    plane.offset = offset;
  }
  plane.inliers = CountInliers(points, plane.normal, plane.offset, threshold, &mask);
  double sum_sq = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!mask[static_cast<size_t>(i)]) continue;
    const double e = plane.normal.dot(points.col(i)) + plane.offset;
    sum_sq += e * e;
  }
  plane.rms_m = plane.inliers > 0 ? std::sqrt(sum_sq / static_cast<double>(plane.inliers)) : 0;
  return plane;
}

Eigen::Isometry3d GravityAlignmentFromPlane(const GroundPlane& plane_in_w,
                                            const Eigen::Vector3d& forward_in_w,
                                            const Eigen::Vector3d& fallback_forward_in_w,
                                            bool origin_on_ground) {
  const Eigen::Vector3d z = plane_in_w.normal.normalized();
  Eigen::Vector3d x = forward_in_w - forward_in_w.dot(z) * z;
  if (x.norm() < 1e-6) x = fallback_forward_in_w - fallback_forward_in_w.dot(z) * z;
  if (x.norm() < 1e-6) throw std::invalid_argument("gravity alignment: no forward direction");
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d g_from_w = Eigen::Isometry3d::Identity();
  g_from_w.linear().row(0) = x.transpose();
  g_from_w.linear().row(1) = y.transpose();
  g_from_w.linear().row(2) = z.transpose();
  // W's origin is at height `offset` above the plane: put the plane at z = 0.
  if (origin_on_ground) g_from_w.translation() = Eigen::Vector3d(0, 0, plane_in_w.offset);
  return g_from_w;
}

MapFrame::MapFrame(const MapFrameOptions& options)
    : options_(options),
      map_in_gravity_(Eigen::Isometry3d::Identity()),
      gravity_from_world_(Eigen::Isometry3d::Identity()) {
  try {
    map_in_gravity_ = ToIsometry(options.map_transform());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("map_frame.map_transform: ") + e.what());
  }
  switch (options.gravity_alignment()) {
    case MapFrameOptions::NONE:
      ready_ = true;
      break;
    case MapFrameOptions::GIVEN_ROTATION:
      if (!options.has_gravity_rotation()) {
        throw std::invalid_argument(
            "map_frame.gravity_rotation must be set when gravity_alignment is GIVEN_ROTATION");
      }
      try {
        gravity_from_world_.linear() = ToIsometry(options.gravity_rotation()).linear();
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("map_frame.gravity_rotation: ") + e.what());
      }
      ready_ = true;
      break;
    case MapFrameOptions::GROUND_PLANE:
      ready_ = false;
      break;
  }
}

GroundPlane MapFrame::AlignToGroundPlane(const Eigen::Matrix3Xd& points_camera,
                                         const Eigen::Isometry3d& camera_to_world) {
  if (options_.gravity_alignment() != MapFrameOptions::GROUND_PLANE) {
    throw std::logic_error("AlignToGroundPlane: gravity_alignment is not GROUND_PLANE");
  }
  if (ready_) throw std::logic_error("AlignToGroundPlane: the map frame is already aligned");
  GroundPlane in_camera = FitGroundPlane(points_camera, options_.ground_plane());
  // The plane and the camera's view directions in W.
  GroundPlane in_world = in_camera;
  in_world.normal = camera_to_world.linear() * in_camera.normal;
  in_world.offset = in_camera.offset - in_world.normal.dot(camera_to_world.translation());
  const Eigen::Vector3d forward = camera_to_world.linear() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d top = camera_to_world.linear() * -Eigen::Vector3d::UnitY();
  gravity_from_world_ = GravityAlignmentFromPlane(in_world, forward, top, false);
  if (options_.origin_on_ground()) {
    // Origin on the ground below the camera (not below W's origin).
    const Eigen::Vector3d camera_in_g = gravity_from_world_ * camera_to_world.translation();
    gravity_from_world_.pretranslate(
        Eigen::Vector3d(-camera_in_g.x(), -camera_in_g.y(), in_world.offset));
    // Now the camera is at (0, 0, height above the ground).
  }
  ready_ = true;
  return in_camera;
}

const Eigen::Isometry3d& MapFrame::gravity_from_world() const {
  if (!ready_) throw std::logic_error("map frame not aligned yet (GROUND_PLANE mode)");
  return gravity_from_world_;
}

Eigen::Isometry3d MapFrame::MapFromWorld() const {
  return map_in_gravity_.inverse() * gravity_from_world();
}

Eigen::Isometry3d MapFrame::CameraToMap(const Eigen::Isometry3d& camera_to_world) const {
  return MapFromWorld() * camera_to_world;
}

}  // namespace pose_bridge
}  // namespace terrain
