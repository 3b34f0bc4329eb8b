#include "terrain/robot/robot.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "terrain/config/options_file.h"

namespace terrain {
namespace robot {
namespace {

Eigen::Vector3d ToEigen(const Vector3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }

double LimitDistance(double q, const JointLimits& limits) {
  return std::min(q - limits.min(), limits.max() - q);
}

bool Within(double q, const JointLimits& limits) { return q >= limits.min() && q <= limits.max(); }

double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

std::array<LegKinematics, kLegCount> MakeLegs(const RobotDescription& d) {
  if (d.legs_size() != kLegCount) {
    throw std::invalid_argument("robot '" + d.name() + "': expected 6 legs, got " +
                                std::to_string(d.legs_size()));
  }
  return {LegKinematics(d.legs(0)), LegKinematics(d.legs(1)), LegKinematics(d.legs(2)),
          LegKinematics(d.legs(3)), LegKinematics(d.legs(4)), LegKinematics(d.legs(5))};
}

}  // namespace

const std::array<std::string, kLegCount>& LegNames() {
  static const std::array<std::string, kLegCount> kNames = {
      "left_front", "left_middle", "left_rear", "right_front", "right_middle", "right_rear"};
  return kNames;
}

const char* IkStatusName(IkStatus status) {
  switch (status) {
    case IkStatus::kOk: return "ok";
    case IkStatus::kOutOfReach: return "out_of_reach";
    case IkStatus::kJointLimit: return "joint_limit";
  }
  return "?";
}

LegKinematics::LegKinematics(const Leg& leg) : leg_(leg), hip_(ToEigen(leg.hip())) {}

LegPoints LegKinematics::Points(const JointAngles& q) const {
  const double yaw = leg_.mount_yaw() + q.coxa;
  const Eigen::Vector3d radial(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d up(0, 0, 1);
  LegPoints p;
  p.hip = hip_;
  p.femur_joint = hip_ + leg_.coxa_length() * radial;
  p.knee = p.femur_joint + leg_.femur_length() * (std::cos(q.femur) * radial + std::sin(q.femur) * up);
  const double tibia_angle = q.femur + q.tibia;
  p.foot = p.knee + leg_.tibia_length() * (std::cos(tibia_angle) * radial + std::sin(tibia_angle) * up);
  return p;
}

Eigen::Vector3d LegKinematics::Forward(const JointAngles& q) const { return Points(q).foot; }

IkResult LegKinematics::Inverse(const Eigen::Vector3d& foot_body) const {
  IkResult result;
  const Eigen::Vector3d d = foot_body - hip_;
  if (!d.allFinite()) return result;
  const double horizontal = std::hypot(d.x(), d.y());
  const double f = leg_.femur_length();
  const double t = leg_.tibia_length();
  const double toward = horizontal < 1e-9 ? 0.0 : WrapAngle(std::atan2(d.y(), d.x()) - leg_.mount_yaw());
  // Two coxa solutions: pointing toward the foot (radial distance horizontal − coxa), or away
  // from it with the leg folded back under the hip. The first one within the limits wins.
  const std::array<std::pair<double, double>, 2> candidates = {
      std::make_pair(toward, horizontal - leg_.coxa_length()),
      std::make_pair(WrapAngle(toward + M_PI), -horizontal - leg_.coxa_length())};
  bool geometric = false;
  for (const auto& [coxa, r] : candidates) {
    const double z = d.z();
    const double cos_tibia = (r * r + z * z - f * f - t * t) / (2.0 * f * t);
    if (cos_tibia > 1.0 + 1e-12 || cos_tibia < -1.0 - 1e-12) continue;
    const double tibia = -std::acos(std::clamp(cos_tibia, -1.0, 1.0));  // knee up
    const double femur = std::atan2(z, r) - std::atan2(t * std::sin(tibia), f + t * std::cos(tibia));
    const JointAngles q{coxa, WrapAngle(femur), tibia};
    if (!geometric) {
      result.angles = q;
      result.status = IkStatus::kJointLimit;
      geometric = true;
    }
    if (Within(q.coxa, leg_.coxa_limits()) && Within(q.femur, leg_.femur_limits()) &&
        Within(q.tibia, leg_.tibia_limits())) {
      result.angles = q;
      result.status = IkStatus::kOk;
      return result;
    }
  }
  return result;
}

double LegKinematics::KinematicMargin(const Eigen::Vector3d& foot_body) const {
  const Eigen::Vector3d d = foot_body - hip_;
  const double f = leg_.femur_length();
  const double t = leg_.tibia_length();
  const double r = std::hypot(d.x(), d.y()) - leg_.coxa_length();
  const double reach = std::hypot(r, d.z());
  double margin = std::min(f + t - reach, reach - std::abs(f - t));
  const IkResult ik = Inverse(foot_body);
  if (ik.status == IkStatus::kOutOfReach) return std::min(margin, 0.0);
  const double horizontal_lever = std::max(std::hypot(d.x(), d.y()), 1e-3);
  margin = std::min(margin, LimitDistance(ik.angles.coxa, leg_.coxa_limits()) * horizontal_lever);
  margin = std::min(margin, LimitDistance(ik.angles.femur, leg_.femur_limits()) * std::max(reach, 1e-3));
  margin = std::min(margin, LimitDistance(ik.angles.tibia, leg_.tibia_limits()) * t);
  return margin;
}

Eigen::Isometry3d BodyPose::ToIsometry() const {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

Robot::Robot(RobotDescription description)
    : description_(std::move(description)), legs_(MakeLegs(description_)) {
  config::Validate(description_, "robot '" + description_.name() + "'");
  for (int i = 0; i < kLegCount; ++i) {
    const Leg& leg = description_.legs(i);
    const std::string where = "robot '" + description_.name() + "' leg " + std::to_string(i);
    if (leg.name() != LegNames()[static_cast<size_t>(i)]) {
      throw std::invalid_argument(where + ": expected name '" + LegNames()[static_cast<size_t>(i)] +
                                  "', got '" + leg.name() + "' (legs must be in DESIGN.md order)");
    }
    for (const auto& [limits, joint] :
         {std::pair<const JointLimits*, const char*>{&leg.coxa_limits(), "coxa_limits"},
          {&leg.femur_limits(), "femur_limits"},
          {&leg.tibia_limits(), "tibia_limits"}}) {
      if (!(limits->min() < limits->max())) {
        throw std::invalid_argument(where + " (" + leg.name() + "): " + joint + " min must be below max");
      }
    }
    const IkResult ik = legs_[static_cast<size_t>(i)].Inverse(NominalFoot(i));
    if (ik.status != IkStatus::kOk) {
      throw std::invalid_argument(where + " (" + leg.name() + "): nominal_foot is not reachable (" +
                                  IkStatusName(ik.status) + ")");
    }
  }
}

Robot Robot::Load(const std::string& path) {
  return Robot(config::LoadOptions<RobotDescription>(path));
}

Eigen::Vector3d Robot::NominalFoot(int index) const {
  const Leg& leg = description_.legs(index);
  return ToEigen(leg.hip()) + ToEigen(leg.nominal_foot());
}

}  // namespace robot
}  // namespace terrain
