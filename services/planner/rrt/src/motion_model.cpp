#include "terrain/rrt/motion_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace terrain {
namespace rrt {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSampleSpacing = 0.01;  // [m] spacing of the height pre-check along a link
constexpr double kShiftLever = 0.35;     // [m] body rotation -> foot motion (shift_sample_spacing)

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Convex hull, counter-clockwise (Andrew's monotone chain).
std::vector<Eigen::Vector2d> Hull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() < b.y();
  });
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

}  // namespace

const char* RejectName(Reject reason) {
  switch (reason) {
    case Reject::kNone: return "none";
    case Reject::kFoothold: return "foothold";
    case Reject::kKinematics: return "kinematics";
    case Reject::kStability: return "stability";
    case Reject::kBodyCollision: return "body_collision";
    case Reject::kLegCollision: return "leg_collision";
    case Reject::kSwing: return "swing";
    case Reject::kOutside: return "outside";
    case Reject::kGroundClearance: return "ground_clearance";
    case Reject::kCount: break;
  }
  return "?";
}

const char* PlanStatusName(PlanStatus status) {
  switch (status) {
    case PlanStatus::kOk: return "ok";
    case PlanStatus::kNoPath: return "no_path";
    case PlanStatus::kTimeout: return "timeout";
    case PlanStatus::kCancelled: return "cancelled";
    case PlanStatus::kInvalidStart: return "invalid_start";
    case PlanStatus::kInvalidGoal: return "invalid_goal";
  }
  return "?";
}

const char* GaitName(Gait gait) { return gait == Gait::kTripod ? "tripod" : "wave"; }

std::vector<std::vector<int>> GaitGroups(Gait gait) {
  if (gait == Gait::kTripod) return {{0, 2, 4}, {1, 3, 5}};
  return {{5}, {4}, {3}, {2}, {1}, {0}};
}

double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

robot::BodyPose Interpolate(const robot::BodyPose& a, const robot::BodyPose& b, double t) {
  robot::BodyPose p;
  p.x = a.x + t * (b.x - a.x);
  p.y = a.y + t * (b.y - a.y);
  p.z = a.z + t * (b.z - a.z);
  p.roll = a.roll + t * (b.roll - a.roll);
  p.pitch = a.pitch + t * (b.pitch - a.pitch);
  p.yaw = WrapAngle(a.yaw + t * WrapAngle(b.yaw - a.yaw));
  return p;
}

MotionModel::MotionModel(const robot::Robot& robot, const RrtOptions& options)
    : robot_(robot), options_(options) {
  const auto& d = robot.description();
  max_step_ = options.max_step() > 0 ? options.max_step() : d.limits().max_step();
  max_yaw_step_ = options.max_yaw_step() > 0 ? options.max_yaw_step() : d.limits().max_yaw_step();
  foot_radius_ = d.foot_radius();
  clearance_ = d.limits().min_clearance() + options.collision().mesh_margin();
  link_radius_ = d.collision().link_radius();
  body_size_ = Eigen::Vector3d(d.body().length(), d.body().width(), d.body().height());
  max_ground_clearance_ = d.limits().max_ground_clearance() - options.collision().ground_clearance_margin();
  if (!(max_ground_clearance_ > 0)) {
    throw std::invalid_argument("RrtOptions.collision.ground_clearance_margin must be below the robot's max_ground_clearance");
  }
  if (options.posture().iterations() < 1) {
    throw std::invalid_argument("RrtOptions.posture.iterations must be >= 1");
  }
}

double MotionModel::Reach() const {
  double r = 0;
  for (int i = 0; i < robot::kLegCount; ++i) r = std::max(r, robot_.NominalFoot(i).head<2>().norm());
  return r + options_.foothold().window() + options_.foothold().edge_radius() + foot_radius_;
}

void MotionModel::Count(Reject reason, Reject* out) const {
  ++rejects_[static_cast<size_t>(reason)];
  if (out) *out = reason;
}

bool MotionModel::Reachable(const robot::BodyPose& body, const Eigen::Vector3d& foot_map,
                            int leg) const {
  const Eigen::Vector3d local = body.ToIsometry().inverse() * foot_map;
  return robot_.leg(leg).Inverse(local).status == robot::IkStatus::kOk;
}

double MotionModel::StabilityMargin(const robot::BodyPose& body, const Feet& feet,
                                    const Support& support) const {
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < robot::kLegCount; ++i) {
    if (support[static_cast<size_t>(i)]) points.push_back(feet[static_cast<size_t>(i)].head<2>());
  }
  if (points.size() < 3) return -kInf;
  const auto& c = robot_.description().body().centre_of_mass();
  const Eigen::Vector2d com = (body.ToIsometry() * Eigen::Vector3d(c.x(), c.y(), c.z())).head<2>();
  const std::vector<Eigen::Vector2d> hull = Hull(points);
  if (hull.size() < 3) return -kInf;
  double margin = kInf;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    const double len = (b - a).norm();
    if (len < 1e-12) continue;
    margin = std::min(margin, Cross(a, b, com) / len);
  }
  return margin;
}

bool MotionModel::BodyClear(const TerrainModel& terrain, const robot::BodyPose& body) const {
  const Eigen::Isometry3d T = body.ToIsometry();
  double zmin = kInf, x0 = kInf, y0 = kInf, x1 = -kInf, y1 = -kInf;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner(((i & 1) ? 0.5 : -0.5) * body_size_.x(),
                                 ((i & 2) ? 0.5 : -0.5) * body_size_.y(),
                                 ((i & 4) ? 0.5 : -0.5) * body_size_.z());
    const Eigen::Vector3d p = T * corner;
    zmin = std::min(zmin, p.z());
    x0 = std::min(x0, p.x()); x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()); y1 = std::max(y1, p.y());
  }
  const double pad = clearance_ + terrain.resolution();
  const double h = terrain.MaxHeightInBox(x0 - pad, y0 - pad, x1 + pad, y1 + pad);
  if (zmin - h >= clearance_) {
    ++terrain.stats().prechecks_passed;
    return true;
  }
  return terrain.BoxDistance(T, body_size_) >= clearance_;
}

double MotionModel::GroundClearance(const TerrainModel& terrain, const robot::BodyPose& body) const {
  const Eigen::Isometry3d T = body.ToIsometry();
  const double r = terrain.resolution();
  const int nx = std::max(1, static_cast<int>(std::ceil(body_size_.x() / r)));
  const int ny = std::max(1, static_cast<int>(std::ceil(body_size_.y() / r)));
  double g = kInf;
  for (int i = 0; i <= nx; ++i) {
    for (int j = 0; j <= ny; ++j) {
      const Eigen::Vector3d p = T * Eigen::Vector3d((static_cast<double>(i) / nx - 0.5) * body_size_.x(),
                                                    (static_cast<double>(j) / ny - 0.5) * body_size_.y(),
                                                    -0.5 * body_size_.z());
      const float h = terrain.Height(p.x(), p.y());
      if (!std::isnan(h)) g = std::min(g, p.z() - h);
    }
  }
  return g;
}

bool MotionModel::SegmentClear(const TerrainModel& terrain, const Eigen::Vector3d& a,
                               const Eigen::Vector3d& b, double radius) const {
  const double need = radius + clearance_;
  const double pad = need + terrain.resolution();
  // Whole segment at once.
  const double h_all = terrain.MaxHeightInBox(std::min(a.x(), b.x()) - pad, std::min(a.y(), b.y()) - pad,
                                              std::max(a.x(), b.x()) + pad, std::max(a.y(), b.y()) + pad);
  if (std::min(a.z(), b.z()) - h_all >= need) {
    ++terrain.stats().prechecks_passed;
    return true;
  }
  // Sample by sample.
  const double length = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(length / kSampleSpacing)));
  const double half = pad + 0.5 * length / n;
  bool pass = true;
  for (int i = 0; i <= n && pass; ++i) {
    const Eigen::Vector3d q = a + (b - a) * (static_cast<double>(i) / n);
    const double h = terrain.MaxHeightInBox(q.x() - half, q.y() - half, q.x() + half, q.y() + half);
    pass = q.z() - h >= need + 0.5 * length / n;
  }
  if (pass) {
    ++terrain.stats().prechecks_passed;
    return true;
  }
  return terrain.CapsuleDistance(a, b, radius) >= clearance_;
}

bool MotionModel::LegClear(const TerrainModel& terrain, const Eigen::Isometry3d& body, int leg,
                           const Eigen::Vector3d& foot_map, bool check_foot_sphere) const {
  const robot::LegKinematics& k = robot_.leg(leg);
  const robot::IkResult ik = k.Inverse(body.inverse() * foot_map);
  if (ik.status != robot::IkStatus::kOk) return false;
  const robot::LegPoints p = k.Points(ik.angles);
  const Eigen::Vector3d hip = body * p.hip, femur = body * p.femur_joint, knee = body * p.knee,
                        foot = body * p.foot;
  if (!SegmentClear(terrain, hip, femur, link_radius_)) return false;
  if (!SegmentClear(terrain, femur, knee, link_radius_)) return false;
  const double exclusion = options_.collision().foot_exclusion();
  const double tibia = (foot - knee).norm();
  if (tibia > exclusion) {
    const Eigen::Vector3d end = foot + (knee - foot) * (exclusion / tibia);
    if (!SegmentClear(terrain, knee, end, link_radius_)) return false;
  }
  if (check_foot_sphere && !SegmentClear(terrain, foot, foot, foot_radius_)) return false;
  return true;
}

bool MotionModel::CheckStance(const TerrainModel& terrain, const robot::BodyPose& body,
                              const Feet& feet, const Support& support, Reject* reason) const {
  for (int i = 0; i < robot::kLegCount; ++i) {
    if (!Reachable(body, feet[static_cast<size_t>(i)], i)) {
      Count(Reject::kKinematics, reason);
      return false;
    }
  }
  if (StabilityMargin(body, feet, support) < robot_.description().limits().stability_margin()) {
    Count(Reject::kStability, reason);
    return false;
  }
  if (!BodyClear(terrain, body)) {
    Count(Reject::kBodyCollision, reason);
    return false;
  }
  if (GroundClearance(terrain, body) > max_ground_clearance_) {
    Count(Reject::kGroundClearance, reason);
    return false;
  }
  const Eigen::Isometry3d T = body.ToIsometry();
  for (int i = 0; i < robot::kLegCount; ++i) {
    if (!LegClear(terrain, T, i, feet[static_cast<size_t>(i)], false)) {
      Count(Reject::kLegCollision, reason);
      return false;
    }
  }
  return true;
}

bool MotionModel::SelectFoothold(const TerrainModel& terrain, int leg, const Eigen::Vector2d& nominal,
                                 const Eigen::Vector3d* previous, Eigen::Vector3d* foot) const {
  int col, row;
  if (!terrain.CellOf(nominal.x(), nominal.y(), &col, &row)) return false;
  const auto& fo = options_.foothold();
  const int half = static_cast<int>(std::floor(fo.window() / terrain.resolution() + 1e-9));
  const double max_step_height = robot_.description().limits().max_step_height();
  double best = kInf;
  for (int dr = -half; dr <= half; ++dr) {
    for (int dc = -half; dc <= half; ++dc) {
      const int c = col + dc, r = row + dr;
      if (c < 0 || r < 0 || c >= terrain.size_x() || r >= terrain.size_y()) continue;
      const FootFeatures& f = terrain.Foot(c, r);
      if (!f.valid || f.roughness > fo.max_roughness() || f.slope > fo.max_slope()) continue;
      if (previous && std::abs(f.centre_z - previous->z()) > max_step_height) continue;
      const double dist = std::hypot(terrain.CellCentreX(c) - nominal.x(), terrain.CellCentreY(r) - nominal.y());
      const double score = fo.w_roughness() * f.roughness + fo.w_slope() * f.slope +
                           fo.w_edge() * f.edge + fo.w_distance() * dist;
      if (score < best) {
        best = score;
        *foot = Eigen::Vector3d(terrain.CellCentreX(c), terrain.CellCentreY(r), f.centre_z);
      }
    }
  }
  return best < kInf;
}

double MotionModel::PostureObjective(const robot::BodyPose& body, const Feet& feet,
                                     const Feet* context,
                                     const std::array<bool, robot::kLegCount>& context_used,
                                     const TerrainModel& terrain) const {
  const Eigen::Isometry3d inv = body.ToIsometry().inverse();
  double m = kInf;
  for (int i = 0; i < robot::kLegCount; ++i) {
    m = std::min(m, robot_.leg(i).KinematicMargin(inv * feet[static_cast<size_t>(i)]));
    if (context && context_used[static_cast<size_t>(i)]) {
      m = std::min(m, robot_.leg(i).KinematicMargin(inv * (*context)[static_cast<size_t>(i)]));
    }
  }
  return m;
}

Gait MotionModel::GaitFor(const TerrainModel& terrain, const RobotState& from, const RobotState& to) const {
  const auto& g = options_.gait();
  if (g.gait() == GaitOptions::TRIPOD) return Gait::kTripod;
  if (g.gait() == GaitOptions::WAVE) return Gait::kWave;
  for (const RobotState* s : {&from, &to}) {
    for (const Eigen::Vector3d& f : s->feet) {
      const uint8_t label = terrain.Label(f.x(), f.y());
      for (int c : g.compliant_classes()) {
        if (c == label) return Gait::kWave;
      }
    }
  }
  return Gait::kTripod;
}

std::optional<RobotState> MotionModel::Stance(const TerrainModel& terrain, const Pose2& pose,
                                              const RobotState* previous, bool forward,
                                              Reject* reason) const {
  const auto& limits = robot_.description().limits();
  RobotState s;
  s.body.x = pose.x;
  s.body.y = pose.y;
  s.body.yaw = WrapAngle(pose.yaw);
  const double c = std::cos(s.body.yaw), sn = std::sin(s.body.yaw);
  for (int i = 0; i < robot::kLegCount; ++i) {
    const Eigen::Vector3d nf = robot_.NominalFoot(i);
    const Eigen::Vector2d nominal(pose.x + c * nf.x() - sn * nf.y(), pose.y + sn * nf.x() + c * nf.y());
    if (!SelectFoothold(terrain, i, nominal, previous ? &previous->feet[static_cast<size_t>(i)] : nullptr,
                        &s.feet[static_cast<size_t>(i)])) {
      Count(Reject::kFoothold, reason);
      return std::nullopt;
    }
  }
  // Static stability depends on the footholds only (CoM over the body centre line): check it
  // for the six feet before optimising the posture.
  s.body.z = 0;
  if (StabilityMargin(s.body, s.feet, s.support) < limits.stability_margin()) {
    Count(Reject::kStability, reason);
    return std::nullopt;
  }

  // Initial posture: body parallel to the plane fitted to the footholds (in the yaw frame).
  double su = 0, sv = 0, sz = 0, suu = 0, suv = 0, svv = 0, suz = 0, svz = 0;
  for (const Eigen::Vector3d& f : s.feet) {
    const double u = c * (f.x() - pose.x) + sn * (f.y() - pose.y);
    const double v = -sn * (f.x() - pose.x) + c * (f.y() - pose.y);
    su += u; sv += v; sz += f.z(); suu += u * u; suv += u * v; svv += v * v; suz += u * f.z(); svz += v * f.z();
  }
  const double n = robot::kLegCount;
  Eigen::Matrix3d A;
  A << suu, suv, su, suv, svv, sv, su, sv, n;
  const Eigen::Vector3d plane = A.ldlt().solve(Eigen::Vector3d(suz, svz, sz));
  const double rp = limits.roll_pitch_range();
  const double z_ref = sz / n + limits.nominal_body_height();
  const double z_lo = z_ref - limits.body_height_range(), z_hi = z_ref + limits.body_height_range();
  double x[3] = {z_ref, 0.0, 0.0};  // z [m], roll, pitch [rad]
  if (plane.allFinite()) {
    x[0] = plane.z() + limits.nominal_body_height();
    x[1] = std::clamp(std::atan(plane.y()), -rp, rp);
    x[2] = std::clamp(-std::atan(plane.x()), -rp, rp);
    x[0] = std::clamp(x[0], z_lo, z_hi);
  }
  const double lo[3] = {z_lo, -rp, -rp}, hi[3] = {z_hi, rp, rp};

  // Ground clearance: the body may not hang more than max_ground_clearance above the terrain
  // under it. For roll r and pitch p the underside point (u, v, -h/2) of the body frame lies
  // at z + (-sin p) u + (cos p sin r) v + (cos p cos r)(-h/2) (yaw does not change heights),
  // over the cell below its level position, so the clearance bound is a ceiling on z per
  // (roll, pitch); the search stays under it (CheckStance checks the exact pose).
  struct UnderPoint {
    double u, v, h;  // body-frame underside point [m], height of the cell below [m]
  };
  std::vector<UnderPoint> under;
  {
    const double r = terrain.resolution();
    const int nu = std::max(1, static_cast<int>(std::ceil(body_size_.x() / r)));
    const int nv = std::max(1, static_cast<int>(std::ceil(body_size_.y() / r)));
    for (int i = 0; i <= nu; ++i) {
      for (int j = 0; j <= nv; ++j) {
        const double u = (static_cast<double>(i) / nu - 0.5) * body_size_.x();
        const double v = (static_cast<double>(j) / nv - 0.5) * body_size_.y();
        const float h = terrain.Height(pose.x + c * u - sn * v, pose.y + sn * u + c * v);
        if (!std::isnan(h)) under.push_back({u, v, h});
      }
    }
  }
  const double bottom = -0.5 * body_size_.z();
  auto z_ceiling = [&](double roll, double pitch) {
    double m = kInf;
    const double a = -std::sin(pitch), b = std::cos(pitch) * std::sin(roll), cz = std::cos(pitch) * std::cos(roll);
    for (const UnderPoint& q : under) m = std::min(m, a * q.u + b * q.v + cz * bottom - q.h);
    return max_ground_clearance_ - m;  // +inf without known cells
  };
  x[0] = std::max(lo[0], std::min(x[0], z_ceiling(x[1], x[2])));

  // Context feet: those of `previous` that stand while the body is at this pose.
  std::array<bool, robot::kLegCount> used{};
  if (previous) {
    const auto groups = GaitGroups(forward ? GaitFor(terrain, *previous, s) : GaitFor(terrain, s, *previous));
    const std::vector<int>& g = forward ? groups.back() : groups.front();
    for (int leg : g) used[static_cast<size_t>(leg)] = true;
  }
  auto eval = [&](const double* v) {
    robot::BodyPose b = s.body;
    b.z = v[0];
    b.roll = v[1];
    b.pitch = v[2];
    return PostureObjective(b, s.feet, previous ? &previous->feet : nullptr, used, terrain);
  };
  const auto& po = options_.posture();
  double best = eval(x);
  double step[3] = {po.height_step(), po.angle_step(), po.angle_step()};
  for (int it = 0; it < po.iterations(); ++it) {
    bool improved = true;
    for (int guard = 0; improved && guard < 20; ++guard) {
      improved = false;
      for (int k = 0; k < 3; ++k) {
        for (double sign : {1.0, -1.0}) {
          double y[3] = {x[0], x[1], x[2]};
          y[k] = std::clamp(x[k] + sign * step[k], lo[k], hi[k]);
          if (y[k] == x[k]) continue;
          const double ceiling = z_ceiling(y[1], y[2]);
          if (ceiling < lo[0]) continue;  // no body height keeps this inclination low enough
          y[0] = std::min(y[0], ceiling);
          const double value = eval(y);
          if (value > best + 1e-9) {
            best = value;
            x[0] = y[0]; x[1] = y[1]; x[2] = y[2];
            improved = true;
            break;
          }
        }
      }
    }
    for (double& st : step) st *= 0.5;
  }
  s.body.z = x[0];
  s.body.roll = x[1];
  s.body.pitch = x[2];
  if (best < po.min_kinematic_margin()) {
    Count(Reject::kKinematics, reason);
    return std::nullopt;
  }
  if (!CheckStance(terrain, s.body, s.feet, s.support, reason)) return std::nullopt;
  return s;
}

std::vector<Eigen::Vector3d> MotionModel::SwingWaypoints(const TerrainModel& terrain,
                                                         const Eigen::Vector3d& p0,
                                                         const Eigen::Vector3d& p1) const {
  const double r = terrain.resolution();
  const double length = (p1.head<2>() - p0.head<2>()).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(length / r)));
  const double half = foot_radius_ + r;
  double hmax = -kInf;
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector3d q = p0 + (p1 - p0) * (static_cast<double>(i) / n);
    hmax = std::max<double>(hmax, terrain.MaxHeightInBox(q.x() - half, q.y() - half, q.x() + half, q.y() + half));
  }
  const double apex = std::max({p0.z(), p1.z(), hmax + foot_radius_}) +
                      robot_.description().limits().swing_height();
  return {p0, Eigen::Vector3d(p0.x(), p0.y(), apex), Eigen::Vector3d(p1.x(), p1.y(), apex), p1};
}

std::optional<Transition> MotionModel::MakeTransition(const TerrainModel& terrain,
                                                      const RobotState& from, const RobotState& to,
                                                      Reject* reason) const {
  const auto& limits = robot_.description().limits();
  for (int i = 0; i < robot::kLegCount; ++i) {
    if (std::abs(to.feet[static_cast<size_t>(i)].z() - from.feet[static_cast<size_t>(i)].z()) > limits.max_step_height()) {
      Count(Reject::kFoothold, reason);
      return std::nullopt;
    }
  }
  const auto groups = GaitGroups(GaitFor(terrain, from, to));
  const size_t n = groups.size();
  const double spacing = options_.collision().swing_sample_spacing();
  const double ik_spacing = options_.collision().swing_ik_spacing();
  const int shift_samples = options_.collision().shift_samples();
  const double shift_spacing = options_.collision().shift_sample_spacing();
  Transition tr;
  Feet feet = from.feet;
  robot::BodyPose prev_body = from.body;
  for (size_t k = 0; k < n; ++k) {
    const double t = n == 1 ? 1.0 : static_cast<double>(k) / static_cast<double>(n - 1);
    const robot::BodyPose body = Interpolate(from.body, to.body, t);
    if (k > 0) {
      Phase shift;
      shift.body_start = prev_body;
      shift.body_end = body;
      shift.feet_start = feet;
      const double motion = std::sqrt((body.x - prev_body.x) * (body.x - prev_body.x) +
                                      (body.y - prev_body.y) * (body.y - prev_body.y) +
                                      (body.z - prev_body.z) * (body.z - prev_body.z)) +
                            kShiftLever * (std::abs(body.roll - prev_body.roll) + std::abs(body.pitch - prev_body.pitch) +
                                           std::abs(WrapAngle(body.yaw - prev_body.yaw)));
      const int poses = std::max(shift_samples + 1, static_cast<int>(std::ceil(motion / shift_spacing)));
      for (int s = 1; s <= poses; ++s) {
        const robot::BodyPose p = Interpolate(prev_body, body, static_cast<double>(s) / poses);
        if (!CheckStance(terrain, p, feet, shift.support, reason)) return std::nullopt;
      }
      tr.phases.push_back(std::move(shift));
    }
    Phase swing;
    swing.body_start = swing.body_end = body;
    swing.feet_start = feet;
    bool any = false;
    for (int leg : groups[k]) {
      const size_t l = static_cast<size_t>(leg);
      if ((to.feet[l] - feet[l]).norm() > 1e-9) {
        swing.support[l] = false;
        any = true;
      }
    }
    if (any) {
      if (!CheckStance(terrain, body, feet, swing.support, reason)) return std::nullopt;
      const Eigen::Isometry3d T = body.ToIsometry();
      const Eigen::Isometry3d T_inverse = T.inverse();
      for (int leg : groups[k]) {
        const size_t l = static_cast<size_t>(leg);
        if (swing.support[l]) continue;
        std::vector<Eigen::Vector3d> w = SwingWaypoints(terrain, feet[l], to.feet[l]);
        for (size_t seg = 0; seg + 1 < w.size(); ++seg) {
          const double len = (w[seg + 1] - w[seg]).norm();
          const int mi = std::max(1, static_cast<int>(std::ceil(len / ik_spacing)));
          for (int j = 1; j <= mi; ++j) {
            const Eigen::Vector3d q = w[seg] + (w[seg + 1] - w[seg]) * (static_cast<double>(j) / mi);
            if (robot_.leg(leg).Inverse(T_inverse * q).status != robot::IkStatus::kOk) {
              Count(Reject::kSwing, reason);
              return std::nullopt;
            }
          }
          const int m = std::max(1, static_cast<int>(std::ceil(len / spacing)));
          for (int j = 1; j <= m; ++j) {
            const Eigen::Vector3d q = w[seg] + (w[seg + 1] - w[seg]) * (static_cast<double>(j) / m);
            const bool apex_segment = seg == 1;
            const bool last = seg + 2 == w.size() && j == m;
            if (!LegClear(terrain, T, leg, q, apex_segment && !last)) {
              Count(Reject::kSwing, reason);
              return std::nullopt;
            }
          }
        }
        swing.swing[l] = std::move(w);
        feet[l] = to.feet[l];
      }
      tr.phases.push_back(std::move(swing));
    }
    prev_body = body;
  }
  return tr;
}

std::optional<MotionModel::Extension> MotionModel::Extend(const TerrainModel& terrain,
                                                          const RobotState& near, const Pose2& target,
                                                          bool forward, Reject* reason) const {
  const double dx = target.x - near.body.x, dy = target.y - near.body.y;
  const double d = std::hypot(dx, dy);
  const double dyaw = WrapAngle(target.yaw - near.body.yaw);
  Extension e;
  e.reached = d <= max_step_ && std::abs(dyaw) <= max_yaw_step_;
  Pose2 p;
  const double scale = d > max_step_ ? max_step_ / d : 1.0;
  p.x = near.body.x + dx * scale;
  p.y = near.body.y + dy * scale;
  p.yaw = WrapAngle(near.body.yaw + std::clamp(dyaw, -max_yaw_step_, max_yaw_step_));
  if (!(p.x >= terrain.min_x() && p.x < terrain.max_x() && p.y >= terrain.min_y() && p.y < terrain.max_y())) {
    Count(Reject::kOutside, reason);
    return std::nullopt;
  }
  std::optional<RobotState> s = Stance(terrain, p, &near, forward, reason);
  if (!s) return std::nullopt;
  std::optional<Transition> tr = forward ? MakeTransition(terrain, near, *s, reason)
                                         : MakeTransition(terrain, *s, near, reason);
  if (!tr) return std::nullopt;
  e.state = std::move(*s);
  e.transition = std::move(*tr);
  return e;
}

}  // namespace rrt
}  // namespace terrain
