#pragma once
// A hexapod with 3-DOF legs, from a RobotDescription (robot_description.proto): leg
// kinematics (forward, inverse with joint limits, kinematic margin), body pose transforms.
// Legs are indexed 0..5: left front, left middle, left rear, right front, right middle,
// right rear (DESIGN.md); every per-leg array of the system uses this order.
#include <array>
#include <string>

#include <Eigen/Geometry>

#include "common/robot/robot_description.pb.h"

namespace terrain {
namespace robot {

constexpr int kLegCount = 6;
// Leg names in index order.
const std::array<std::string, kLegCount>& LegNames();

struct JointAngles {
  double coxa = 0;   // q1 [rad]
  double femur = 0;  // q2 [rad]
  double tibia = 0;  // q3 [rad]
};

enum class IkStatus {
  kOk,            // reachable within the joint limits
  kOutOfReach,    // farther than femur + tibia, or closer than |femur - tibia|
  kJointLimit,    // geometrically reachable, but only outside a joint's limits
};

struct IkResult {
  IkStatus status = IkStatus::kOutOfReach;
  JointAngles angles;  // valid when status == kOk
};

// Points along one leg in the body frame [m]: hip, femur joint, knee, foot.
struct LegPoints {
  Eigen::Vector3d hip, femur_joint, knee, foot;
};

class LegKinematics {
 public:
  explicit LegKinematics(const Leg& leg);

  // Foot position in the body frame [m].
  Eigen::Vector3d Forward(const JointAngles& q) const;
  LegPoints Points(const JointAngles& q) const;
  // Joint angles placing the foot at `foot_body` (body frame [m]); knee-up solution.
  // Unreachable targets are an answer (status), never an exception.
  IkResult Inverse(const Eigen::Vector3d& foot_body) const;
  // Distance of the foot from the boundary of the leg's workspace [m] (negative outside):
  // the smaller of the reach margins (outer: femur + tibia − d, inner: d − |femur − tibia|)
  // and each joint's angular distance to its nearest limit times the lever arm it moves.
  double KinematicMargin(const Eigen::Vector3d& foot_body) const;

  const Leg& description() const { return leg_; }
  const Eigen::Vector3d& hip() const { return hip_; }

 private:
  Leg leg_;
  Eigen::Vector3d hip_;
};

// Body pose in the map frame: position [m] and roll, pitch, yaw [rad] (R = Rz(yaw) Ry(pitch) Rx(roll)).
struct BodyPose {
  double x = 0, y = 0, z = 0, roll = 0, pitch = 0, yaw = 0;
  Eigen::Isometry3d ToIsometry() const;
};

class Robot {
 public:
  // Validates the description: six legs named and ordered as LegNames(), min < max for every
  // joint limit, every nominal foothold reachable. Throws std::invalid_argument naming the leg
  // and field otherwise.
  explicit Robot(RobotDescription description);
  // Loads and validates a protobuf text file (errors name file, line and field).
  static Robot Load(const std::string& path);

  const RobotDescription& description() const { return description_; }
  const LegKinematics& leg(int index) const { return legs_.at(static_cast<size_t>(index)); }
  // Neutral foothold of a leg in the body frame [m].
  Eigen::Vector3d NominalFoot(int index) const;

 private:
  RobotDescription description_;
  std::array<LegKinematics, kLegCount> legs_;
};

const char* IkStatusName(IkStatus status);

}  // namespace robot
}  // namespace terrain
