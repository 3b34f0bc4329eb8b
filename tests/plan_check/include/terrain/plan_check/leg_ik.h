#pragma once
// The plan checker's own leg kinematics, written apart from terrain_robot's so that one bug
// cannot hide in both. Built only from the description's numbers (hip, mount yaw,
// link lengths, joint limits of robot_description.proto).
//
// Forward kinematics is a chain of rigid transforms in the body frame [m]:
//   T = Trans(hip) * Rz(mount_yaw + q1) * Trans(coxa, 0, 0) * Ry(-q2) * Trans(femur, 0, 0)
//       * Ry(-q3) * Trans(tibia, 0, 0)
// (q2 > 0 lifts the knee, q3 < 0 bends the tibia down: the convention of the proto comment).
// Inverse kinematics is numeric: damped Gauss-Newton (Levenberg-Marquardt) on |FK(q) - target|
// with a finite-difference Jacobian, from a warm start and a fixed set of seeds covering both
// coxa directions and both knee branches; a target is reachable when some seed converges to
// within 1e-7 m. The robot's controller uses the knee-up branch (q3 <= 0) with the coxa turned
// toward the foot, or, if that violates a limit, turned away from it (leg folded back), so
// the checker accepts a foot when a knee-up solution lies within the joint limits and prefers
// the coxa-toward one (the configuration whose links it then checks for collisions).
#include <array>
#include <optional>

#include <Eigen/Core>

#include "common/robot/robot_description.pb.h"

namespace terrain {
namespace plan_check {

struct Joints {
  double q1 = 0, q2 = 0, q3 = 0;  // coxa yaw, femur pitch, tibia pitch [rad]
};

enum class IkStatus {
  kOk,          // a knee-up solution within the joint limits
  kOutOfReach,  // no joint angles put the foot there (no seed converges)
  kJointLimit,  // the foot can be reached, but only beyond a joint limit (or knee down)
};
const char* IkStatusName(IkStatus status);

struct IkSolution {
  IkStatus status = IkStatus::kOutOfReach;
  Joints q;               // kOk: the chosen solution; kJointLimit: a geometric one
  double residual = 0;    // [m] |FK(q) - target| of the best attempt
};

// Points along the leg in the body frame [m].
struct LegChain {
  Eigen::Vector3d hip, femur_joint, knee, foot;
};

class LegModel {
 public:
  // Throws std::invalid_argument for non-positive femur/tibia lengths or a limit with min >= max.
  explicit LegModel(const robot::Leg& leg);

  LegChain Chain(const Joints& q) const;
  Eigen::Vector3d Foot(const Joints& q) const { return Chain(q).foot; }
  // `warm`: a previous solution to start from (speeds up sampled trajectories; the answer does
  // not depend on it except through the choice among equally preferred solutions, of which
  // there is at most one).
  IkSolution Solve(const Eigen::Vector3d& foot_body, const Joints* warm = nullptr,
                   double limit_tolerance = 1e-6) const;
  bool WithinLimits(const Joints& q, double tolerance) const;

 private:
  // Levenberg-Marquardt from `q`; returns the residual [m] and leaves the result in `q`.
  double Descend(const Eigen::Vector3d& target, Joints* q) const;
  bool Preferred(const Joints& q, const Eigen::Vector3d& target) const;

  Eigen::Vector3d hip_;
  double mount_yaw_, coxa_, femur_, tibia_;
  std::array<double, 3> min_{}, max_{};
};

}  // namespace plan_check
}  // namespace terrain
