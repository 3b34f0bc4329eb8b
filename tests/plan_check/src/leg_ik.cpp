#include "terrain/plan_check/leg_ik.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace terrain {
namespace plan_check {
namespace {

constexpr double kConverged = 1e-7;  // [m] residual of a solution
constexpr int kMaxIterations = 80;

double Wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

Joints Wrapped(const Joints& q) { return {Wrap(q.q1), Wrap(q.q2), Wrap(q.q3)}; }

}  // namespace

const char* IkStatusName(IkStatus status) {
  switch (status) {
    case IkStatus::kOk: return "ok";
    case IkStatus::kOutOfReach: return "out_of_reach";
    case IkStatus::kJointLimit: return "joint_limit";
  }
  return "?";
}

LegModel::LegModel(const robot::Leg& leg)
    : hip_(leg.hip().x(), leg.hip().y(), leg.hip().z()),
      mount_yaw_(leg.mount_yaw()),
      coxa_(leg.coxa_length()),
      femur_(leg.femur_length()),
      tibia_(leg.tibia_length()) {
  if (!(femur_ > 0) || !(tibia_ > 0) || !(coxa_ >= 0)) {
    throw std::invalid_argument("leg '" + leg.name() + "': link lengths must be positive");
  }
  const robot::JointLimits* limits[3] = {&leg.coxa_limits(), &leg.femur_limits(), &leg.tibia_limits()};
  const char* names[3] = {"coxa_limits", "femur_limits", "tibia_limits"};
  for (int j = 0; j < 3; ++j) {
    min_[static_cast<size_t>(j)] = limits[j]->min();
    max_[static_cast<size_t>(j)] = limits[j]->max();
    if (!(limits[j]->min() < limits[j]->max())) {
      throw std::invalid_argument("leg '" + leg.name() + "': " + names[j] + " min must be below max");
    }
  }
}

LegChain LegModel::Chain(const Joints& q) const {
  using Eigen::AngleAxisd;
  using Eigen::Translation3d;
  using Eigen::Vector3d;
  const Eigen::Isometry3d at_hip(Translation3d(hip_) * AngleAxisd(mount_yaw_ + q.q1, Vector3d::UnitZ()));
  const Eigen::Isometry3d at_femur(at_hip * Translation3d(coxa_, 0, 0) * AngleAxisd(-q.q2, Vector3d::UnitY()));
  const Eigen::Isometry3d at_knee(at_femur * Translation3d(femur_, 0, 0) * AngleAxisd(-q.q3, Vector3d::UnitY()));
  LegChain c;
  c.hip = at_hip.translation();
  c.femur_joint = at_femur.translation();
  c.knee = at_knee.translation();
  c.foot = at_knee * Vector3d(tibia_, 0, 0);
  return c;
}

bool LegModel::WithinLimits(const Joints& q, double tolerance) const {
  const double v[3] = {q.q1, q.q2, q.q3};
  for (size_t j = 0; j < 3; ++j) {
    if (v[j] < min_[j] - tolerance || v[j] > max_[j] + tolerance) return false;
  }
  return true;
}

double LegModel::Descend(const Eigen::Vector3d& target, Joints* q) const {
  Eigen::Vector3d x(q->q1, q->q2, q->q3);
  auto residual = [&](const Eigen::Vector3d& v) { return Eigen::Vector3d(Foot({v.x(), v.y(), v.z()}) - target); };
  Eigen::Vector3d r = residual(x);
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  for (int it = 0; it < kMaxIterations && cost > 1e-22; ++it) {
    Eigen::Matrix3d jacobian;
    constexpr double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d plus = x, minus = x;
      plus[k] += h;
      minus[k] -= h;
      jacobian.col(k) = (residual(plus) - residual(minus)) / (2 * h);
    }
    const Eigen::Matrix3d a = jacobian.transpose() * jacobian;
    const Eigen::Vector3d g = jacobian.transpose() * r;
    bool accepted = false;
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    while (lambda < 1e10) {
      step = (a + lambda * Eigen::Matrix3d::Identity()).ldlt().solve(-g);
      const Eigen::Vector3d candidate = x + step;
      const Eigen::Vector3d rc = residual(candidate);
      const double cc = rc.squaredNorm();
      if (cc < cost) {
        x = candidate;
        r = rc;
        cost = cc;
        lambda = std::max(lambda * 0.1, 1e-12);
        accepted = true;
        break;
      }
      lambda *= 10;
    }
    if (!accepted || step.norm() < 1e-14) break;
  }
  *q = Wrapped({x.x(), x.y(), x.z()});
  return std::sqrt(cost);
}

bool LegModel::Preferred(const Joints& q, const Eigen::Vector3d& target) const {
  const Eigen::Vector2d d = (target - hip_).head<2>();
  if (d.norm() < 1e-9) return true;
  const double yaw = mount_yaw_ + q.q1;
  return std::cos(yaw) * d.x() + std::sin(yaw) * d.y() > 0;
}

IkSolution LegModel::Solve(const Eigen::Vector3d& foot_body, const Joints* warm, double limit_tolerance) const {
  IkSolution out;
  out.residual = std::numeric_limits<double>::infinity();
  if (!foot_body.allFinite()) return out;
  auto valid = [&](const Joints& q) { return q.q3 <= limit_tolerance && WithinLimits(q, limit_tolerance); };
  std::vector<Joints> converged;
  if (warm != nullptr) {
    Joints q = *warm;
    const double r = Descend(foot_body, &q);
    out.residual = r;
    if (r < kConverged) {
      if (valid(q) && Preferred(q, foot_body)) {
        out.status = IkStatus::kOk;
        out.q = q;
        return out;
      }
    }
  }
  // Seeds: the coxa toward the foot and away from it, femur low / level / high, tibia bent
  // down strongly or mildly and (to find the knee-down branch too) up.
  const Eigen::Vector3d d = foot_body - hip_;
  const double toward = std::hypot(d.x(), d.y()) < 1e-9 ? 0.0 : Wrap(std::atan2(d.y(), d.x()) - mount_yaw_);
  for (const double q1 : {toward, Wrap(toward + M_PI)}) {
    for (const double q2 : {-1.0, 0.4, 1.2}) {
      for (const double q3 : {-2.2, -1.0, 0.9, 2.0}) {
        Joints q{q1, q2, q3};
        const double r = Descend(foot_body, &q);
        out.residual = std::min(out.residual, r);
        if (r < kConverged) converged.push_back(q);
      }
    }
  }
  if (converged.empty()) {
    out.status = IkStatus::kOutOfReach;
    return out;
  }
  const Joints* fallback = nullptr;
  for (const Joints& q : converged) {
    if (!valid(q)) continue;
    if (Preferred(q, foot_body)) {
      out.status = IkStatus::kOk;
      out.q = q;
      out.residual = (Foot(q) - foot_body).norm();
      return out;
    }
    if (fallback == nullptr) fallback = &q;
  }
  if (fallback != nullptr) {
    out.status = IkStatus::kOk;
    out.q = *fallback;
    out.residual = (Foot(*fallback) - foot_body).norm();
    return out;
  }
  out.status = IkStatus::kJointLimit;
  out.q = converged.front();
  out.residual = (Foot(out.q) - foot_body).norm();
  return out;
}

}  // namespace plan_check
}  // namespace terrain
