#include "terrain/plan_check/plan_checker.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/plan_check/leg_ik.h"
#include "terrain/raster/raster.h"

namespace terrain {
namespace plan_check {

namespace {

double Wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

Eigen::Isometry3d ToIso(const Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(p.yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(p.pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(p.roll, Eigen::Vector3d::UnitX())).toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.x, p.y, p.z);
  return t;
}

Pose Lerp(const Pose& a, const Pose& b, double t) {
  Pose p;
  p.x = a.x + t * (b.x - a.x);
  p.y = a.y + t * (b.y - a.y);
  p.z = a.z + t * (b.z - a.z);
  p.roll = a.roll + t * (b.roll - a.roll);
  p.pitch = a.pitch + t * (b.pitch - a.pitch);
  p.yaw = Wrap(a.yaw + t * Wrap(b.yaw - a.yaw));
  return p;
}

bool Finite(const Pose& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.roll) &&
         std::isfinite(p.pitch) && std::isfinite(p.yaw);
}

bool SamePose(const Pose& a, const Pose& b) {
  return std::abs(a.x - b.x) < 1e-9 && std::abs(a.y - b.y) < 1e-9 && std::abs(a.z - b.z) < 1e-9 &&
         std::abs(a.roll - b.roll) < 1e-9 && std::abs(a.pitch - b.pitch) < 1e-9 &&
         std::abs(Wrap(a.yaw - b.yaw)) < 1e-9;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

// Signed distance of q from the boundary of the convex hull of pts (positive inside); hull by
// gift wrapping.
double HullMargin(const std::vector<Eigen::Vector2d>& pts, const Eigen::Vector2d& q) {
  if (pts.size() < 3) return -1e9;
  size_t start = 0;
  for (size_t i = 1; i < pts.size(); ++i) {
    if (pts[i].x() < pts[start].x() || (pts[i].x() == pts[start].x() && pts[i].y() < pts[start].y())) start = i;
  }
  std::vector<Eigen::Vector2d> hull;
  size_t cur = start;
  do {
    hull.push_back(pts[cur]);
    size_t next = (cur + 1) % pts.size();
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector2d a = pts[next] - pts[cur], b = pts[i] - pts[cur];
      const double cross = a.x() * b.y() - a.y() * b.x();
      if (cross < 0 || (cross == 0 && b.norm() > a.norm())) next = i;  // i is more clockwise
    }
    cur = next;
  } while (cur != start && hull.size() <= pts.size());
  if (hull.size() < 3) return -1e9;
  double m = 1e9;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d a = hull[i], b = hull[(i + 1) % hull.size()];
    const Eigen::Vector2d e = b - a;
    if (e.norm() < 1e-12) continue;
    m = std::min(m, (e.x() * (q.y() - a.y()) - e.y() * (q.x() - a.x())) / e.norm());
  }
  return m;
}

std::array<LegModel, kLegs> MakeLegs(const robot::RobotDescription& d) {
  if (d.legs_size() != kLegs) {
    throw std::invalid_argument("plan checker: the robot description has " + std::to_string(d.legs_size()) +
                                " legs, expected 6");
  }
  return {LegModel(d.legs(0)), LegModel(d.legs(1)), LegModel(d.legs(2)),
          LegModel(d.legs(3)), LegModel(d.legs(4)), LegModel(d.legs(5))};
}

// Where a finding is: state and phase index, and a label of the instant.
struct Where {
  int state = -1;
  int phase = -1;
  std::string label;  // e.g. "state 4", "state 4 phase 1 t=0.4"
};

class Checker {
 public:
  Checker(const robot::RobotDescription& d, const HeightField& t, const Options& o, Report* r)
      : d_(d), t_(t), o_(o), r_(r), legs_(MakeLegs(d)) {
    clearance_ = d.limits().min_clearance();
    link_radius_ = d.collision().link_radius();
    foot_radius_ = d.foot_radius();
    margin_ = d.limits().stability_margin();
    size_ = Eigen::Vector3d(d.body().length(), d.body().width(), d.body().height());
    com_ = Eigen::Vector3d(d.body().centre_of_mass().x(), d.body().centre_of_mass().y(),
                           d.body().centre_of_mass().z());
  }

  void Fail(Reason reason, const Where& w, const std::string& what) {
    r_->Add(reason, w.state, w.phase, w.label + ": " + what, o_.max_findings);
  }

  double MaxHeight(double x0, double y0, double x1, double y1) const {
    double m = -1e9;
    for (int row = t_.Row(y0); row <= t_.Row(y1); ++row) {
      for (int col = t_.Col(x0); col <= t_.Col(x1); ++col) {
        const float h = t_.At(col, row);
        if (!std::isnan(h)) m = std::max<double>(m, h);
      }
    }
    return m;
  }

  // Distance of p from the union of cell columns within `search` [m] (capped at search;
  // negative inside a column: minus the depth below its top).
  double PointDistance(const Eigen::Vector3d& p, double search) const {
    double best = search;
    const double r = t_.resolution;
    for (int row = t_.Row(p.y() - search); row <= t_.Row(p.y() + search); ++row) {
      for (int col = t_.Col(p.x() - search); col <= t_.Col(p.x() + search); ++col) {
        const float h = t_.At(col, row);
        if (std::isnan(h)) continue;
        const double x0 = t_.origin_x + col * r, x1 = x0 + r, y0 = t_.origin_y + row * r, y1 = y0 + r;
        const double dx = std::max({x0 - p.x(), 0.0, p.x() - x1});
        const double dy = std::max({y0 - p.y(), 0.0, p.y() - y1});
        const double dz = std::max(p.z() - h, 0.0);
        if (dx == 0 && dy == 0 && dz == 0) return p.z() - h;  // inside: <= 0
        best = std::min(best, std::sqrt(dx * dx + dy * dy + dz * dz));
      }
    }
    return best;
  }

  // Smallest distance of the capsule a-b (radius) from the terrain, capped a little above the
  // clearance.
  double CapsuleClearance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) const {
    const double pad = radius + clearance_ + t_.resolution;
    const double h = MaxHeight(std::min(a.x(), b.x()) - pad, std::min(a.y(), b.y()) - pad,
                               std::max(a.x(), b.x()) + pad, std::max(a.y(), b.y()) + pad);
    const double cap = clearance_ + 0.01;
    if (std::min(a.z(), b.z()) - radius - h >= cap) return cap;  // far above everything
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / o_.link_spacing)));
    double d = 1e9;
    for (int i = 0; i <= n; ++i) {
      d = std::min(d, PointDistance(a + (b - a) * (double(i) / n), radius + cap) - radius);
    }
    return d;
  }

  void Clearance(Reason reason, const Where& w, const std::string& what, double d) {
    r_->min_clearance = std::min(r_->min_clearance, d);
    if (d < clearance_ - o_.tolerance) {
      Fail(reason, w, what + " clearance " + Num(d) + " m < " + Num(clearance_) + " m");
    }
  }

  void CheckBody(const Where& w, const Pose& pose) {
    const Eigen::Isometry3d t = ToIso(pose);
    double zmin = 1e9, x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d c = t * Eigen::Vector3d((i & 1 ? 0.5 : -0.5) * size_.x(),
                                                    (i & 2 ? 0.5 : -0.5) * size_.y(),
                                                    (i & 4 ? 0.5 : -0.5) * size_.z());
      zmin = std::min(zmin, c.z());
      x0 = std::min(x0, c.x()); x1 = std::max(x1, c.x());
      y0 = std::min(y0, c.y()); y1 = std::max(y1, c.y());
    }
    const double pad = clearance_ + t_.resolution;
    if (zmin - MaxHeight(x0 - pad, y0 - pad, x1 + pad, y1 + pad) >= clearance_ + 0.01) {
      r_->min_clearance = std::min(r_->min_clearance, clearance_ + 0.01);
      return;
    }
    // Sample the bottom and the four side faces (a terrain column that enters the box crosses
    // one of them).
    double d = 1e9;
    const int nx = static_cast<int>(std::ceil(size_.x() / o_.body_spacing));
    const int ny = static_cast<int>(std::ceil(size_.y() / o_.body_spacing));
    const int nz = static_cast<int>(std::ceil(size_.z() / o_.body_spacing));
    auto sample = [&](double u, double v, double s) {
      const Eigen::Vector3d p = t * Eigen::Vector3d((u - 0.5) * size_.x(), (v - 0.5) * size_.y(), (s - 0.5) * size_.z());
      d = std::min(d, PointDistance(p, clearance_ + 0.01));
    };
    for (int i = 0; i <= nx; ++i) for (int j = 0; j <= ny; ++j) sample(double(i) / nx, double(j) / ny, 0.0);
    for (int k = 0; k <= nz; ++k) {
      for (int i = 0; i <= nx; ++i) { sample(double(i) / nx, 0.0, double(k) / nz); sample(double(i) / nx, 1.0, double(k) / nz); }
      for (int j = 0; j <= ny; ++j) { sample(0.0, double(j) / ny, double(k) / nz); sample(1.0, double(j) / ny, double(k) / nz); }
    }
    Clearance(Reason::kBodyCollision, w, "body", d);
  }

  void CheckGroundClearance(const Where& w, const Pose& pose) {
    const double g = GroundClearance(d_, t_, pose, o_.body_spacing);
    if (!std::isfinite(g)) return;
    r_->max_ground_clearance = std::max(r_->max_ground_clearance, g);
    const double limit = d_.limits().max_ground_clearance();
    if (g > limit + o_.tolerance) {
      Fail(Reason::kGroundClearance, w, "body " + Num(g) + " m above the terrain under it > max_ground_clearance " +
                                            Num(limit) + " m");
    }
  }

  // IK and link clearance of one leg with its foot at `foot` (map) and the body at `pose`.
  // Swinging legs report collisions as kSwingCollision, their foot sphere included when
  // `foot_sphere`.
  void CheckLeg(const Where& w, const Pose& pose, int leg, const Eigen::Vector3d& foot, bool swinging,
                bool foot_sphere) {
    const std::string name = (swinging ? "swing of leg " : "leg ") + std::to_string(leg);
    if (!foot.allFinite()) {
      Fail(Reason::kMalformed, w, name + ": foot position is not finite");
      return;
    }
    const Eigen::Isometry3d t = ToIso(pose);
    const Eigen::Vector3d local = t.inverse() * foot;
    const LegModel& k = legs_[static_cast<size_t>(leg)];
    std::optional<Joints>& warm = warm_[static_cast<size_t>(leg)];
    const IkSolution ik = k.Solve(local, warm ? &*warm : nullptr, o_.tolerance);
    if (ik.status != IkStatus::kOk) {
      std::ostringstream s;
      s << name << ": foot at " << Num(local.x()) << ", " << Num(local.y()) << ", " << Num(local.z())
        << " m from the body centre is ";
      if (ik.status == IkStatus::kOutOfReach) {
        s << "out of reach (closest " << Num(ik.residual) << " m away)";
        Fail(Reason::kOutOfReach, w, s.str());
      } else {
        s << "reachable only beyond a joint limit (q = " << Num(ik.q.q1) << ", " << Num(ik.q.q2) << ", "
          << Num(ik.q.q3) << " rad)";
        Fail(Reason::kJointLimit, w, s.str());
      }
      return;
    }
    warm = ik.q;
    const LegChain p = k.Chain(ik.q);
    const Eigen::Vector3d hip = t * p.hip, fj = t * p.femur_joint, knee = t * p.knee, tip = t * p.foot;
    const Reason reason = swinging ? Reason::kSwingCollision : Reason::kLegCollision;
    Clearance(reason, w, name + " coxa", CapsuleClearance(hip, fj, link_radius_));
    Clearance(reason, w, name + " femur", CapsuleClearance(fj, knee, link_radius_));
    const double len = (tip - knee).norm();
    if (len > o_.foot_exclusion) {
      Clearance(reason, w, name + " tibia",
                CapsuleClearance(knee, tip + (knee - tip) * (o_.foot_exclusion / len), link_radius_));
    }
    if (foot_sphere) Clearance(reason, w, name + " foot", CapsuleClearance(foot, foot, foot_radius_));
  }

  // One instant with the body at `pose`, standing feet `feet` where support[i].
  void CheckInstant(const Where& w, const Pose& pose, const Feet& feet, const Support& support) {
    ++r_->checked_instants;
    if (!Finite(pose)) {
      Fail(Reason::kMalformed, w, "body pose is not finite");
      return;
    }
    std::vector<Eigen::Vector2d> pts;
    for (int i = 0; i < kLegs; ++i) {
      if (!support[static_cast<size_t>(i)]) continue;
      const Eigen::Vector3d& f = feet[static_cast<size_t>(i)];
      if (!f.allFinite()) {
        Fail(Reason::kMalformed, w, "foot " + std::to_string(i) + " is not finite");
        continue;
      }
      pts.push_back(f.head<2>());
      CheckLeg(w, pose, i, f, false, false);
      const float h = t_.At(t_.Col(f.x()), t_.Row(f.y()));
      if (std::isnan(h)) {
        Fail(Reason::kFootOnUnknown, w, "foot " + std::to_string(i) + " on an unknown cell");
        continue;
      }
      const double search = foot_radius_ + o_.air_tolerance + 0.02;
      const double gap = PointDistance(f, search) - foot_radius_;
      if (gap > o_.air_tolerance + o_.tolerance) {
        Fail(Reason::kFootInAir, w, "foot " + std::to_string(i) + " " + (gap >= search - foot_radius_ - 1e-12 ? "more than " : "") +
                                        Num(gap) + " m above the terrain (tolerance " + Num(o_.air_tolerance) + " m)");
      } else if (gap < -o_.penetration_tolerance - o_.tolerance) {
        Fail(Reason::kFootInTerrain, w, "foot " + std::to_string(i) + " " + Num(-gap) +
                                            " m inside the terrain (tolerance " + Num(o_.penetration_tolerance) + " m)");
      }
    }
    if (pts.size() < 3) {
      Fail(Reason::kTooFewFeet, w, std::to_string(pts.size()) + " feet in support");
    } else {
      const double m = HullMargin(pts, (ToIso(pose) * com_).head<2>());
      r_->min_stability = std::min(r_->min_stability, m);
      if (m < margin_ - o_.tolerance) {
        Fail(Reason::kUnstable, w, "centre of mass " + Num(m) + " m inside the support polygon < stability margin " +
                                       Num(margin_) + " m");
      }
    }
    CheckBody(w, pose);
    CheckGroundClearance(w, pose);
  }

  void CheckSwing(const Where& w, const Phase& ph, int leg) {
    const auto& sw = ph.swing[static_cast<size_t>(leg)];
    const double dz = std::abs(sw.back().z() - sw.front().z());
    r_->max_step_height = std::max(r_->max_step_height, dz);
    const double max_step_height = d_.limits().max_step_height();
    if (dz > max_step_height + o_.tolerance) {
      Fail(Reason::kStepTooHigh, w, "leg " + std::to_string(leg) + " steps " + Num(dz) + " m up or down > max_step_height " +
                                        Num(max_step_height) + " m");
    }
    double total = 0;
    for (size_t k = 1; k < sw.size(); ++k) total += (sw[k] - sw[k - 1]).norm();
    const Eigen::Vector2d lift = sw.front().head<2>(), touch = sw.back().head<2>();
    double done = 0;
    for (size_t k = 1; k < sw.size(); ++k) {
      const double len = (sw[k] - sw[k - 1]).norm();
      const int m = std::max(1, static_cast<int>(std::ceil(len / o_.swing_spacing)));
      for (int j = (k == 1 ? 0 : 1); j <= m; ++j) {
        const Eigen::Vector3d q = sw[k - 1] + (sw[k] - sw[k - 1]) * (double(j) / m);
        const double u = total > 0 ? (done + len * j / m) / total : 1.0;
        const bool lifted = (q.head<2>() - lift).norm() > o_.swing_contact_radius &&
                            (q.head<2>() - touch).norm() > o_.swing_contact_radius;
        CheckLeg(w, Lerp(ph.body_start, ph.body_end, u), leg, q, true, lifted);
      }
      done += len;
    }
  }

  void Run(const Plan& plan) {
    const auto& lim = d_.limits();
    for (size_t si = 0; si < plan.size(); ++si) {
      const State& s = plan[si];
      const int state = static_cast<int>(si);
      const Where where{state, -1, "state " + std::to_string(si)};
      CheckInstant(where, s.body, s.feet, s.support);
      if (si == 0) continue;
      const State& prev = plan[si - 1];
      const double step = std::hypot(s.body.x - prev.body.x, s.body.y - prev.body.y);
      if (step > lim.max_step() + o_.tolerance) {
        Fail(Reason::kTeleport, where, "body moves " + Num(step) + " m from the previous state > max_step " +
                                           Num(lim.max_step()) + " m");
      }
      const double yaw_step = std::abs(Wrap(s.body.yaw - prev.body.yaw));
      if (yaw_step > lim.max_yaw_step() + o_.tolerance) {
        Fail(Reason::kTeleport, where, "body turns " + Num(yaw_step) + " rad from the previous state > max_yaw_step " +
                                           Num(lim.max_yaw_step()) + " rad");
      }
      if (s.phases.empty()) {
        Fail(Reason::kTeleport, where, "no transition from the previous state");
        continue;
      }
      // The transition's own feet: backward from the state (before a swing the leg stood where
      // the swing starts). Its instants are checked with them, so a transition that does not
      // start where the previous state is, is a teleport at that junction only.
      const size_t n_phases = s.phases.size();
      bool structure_ok = true;
      for (size_t pi = 0; pi < n_phases; ++pi) {
        const Phase& ph = s.phases[pi];
        const Where pw{state, static_cast<int>(pi), where.label + " phase " + std::to_string(pi)};
        if (!Finite(ph.body_start) || !Finite(ph.body_end)) {
          Fail(Reason::kMalformed, pw, "phase body pose is not finite");
          structure_ok = false;
        }
        for (int i = 0; i < kLegs; ++i) {
          const auto& sw = ph.swing[static_cast<size_t>(i)];
          if (ph.support[static_cast<size_t>(i)] && !sw.empty()) {
            Fail(Reason::kMalformed, pw, "standing leg " + std::to_string(i) + " has a swing");
            structure_ok = false;
          } else if (!ph.support[static_cast<size_t>(i)] && sw.size() < 2) {
            Fail(Reason::kMalformed, pw, "leg " + std::to_string(i) + " neither stands nor swings (swing of " +
                                             std::to_string(sw.size()) + " points)");
            structure_ok = false;
          }
          for (const Eigen::Vector3d& p : sw) {
            if (!p.allFinite()) {
              Fail(Reason::kMalformed, pw, "swing of leg " + std::to_string(i) + " has a non-finite point");
              structure_ok = false;
              break;
            }
          }
        }
      }
      if (!structure_ok) continue;
      std::vector<Feet> feet_at(n_phases + 1);
      feet_at[n_phases] = s.feet;
      for (size_t pi = n_phases; pi-- > 0;) {
        feet_at[pi] = feet_at[pi + 1];
        for (int i = 0; i < kLegs; ++i) {
          if (!s.phases[pi].support[static_cast<size_t>(i)]) feet_at[pi][static_cast<size_t>(i)] = s.phases[pi].swing[static_cast<size_t>(i)].front();
        }
      }
      auto jump = [&](const Feet& a, const Feet& b, const Where& w, const std::string& what) {
        for (int i = 0; i < kLegs; ++i) {
          const double d = (a[static_cast<size_t>(i)] - b[static_cast<size_t>(i)]).norm();
          if (d > 1e-9) Fail(Reason::kTeleport, w, "foot " + std::to_string(i) + " jumps " + Num(d) + " m " + what);
        }
      };
      auto body_jump = [&](const Pose& a, const Pose& b, const Where& w, const std::string& what) {
        if (!SamePose(a, b)) {
          Fail(Reason::kTeleport, w, "body jumps " + Num(std::hypot(a.x - b.x, a.y - b.y)) + " m " + what);
        }
      };
      jump(prev.feet, feet_at[0], where, "from the previous state into the transition");
      body_jump(prev.body, s.phases.front().body_start, where, "from the previous state into the transition");
      for (size_t pi = 0; pi < n_phases; ++pi) {
        const Phase& ph = s.phases[pi];
        const std::string label = where.label + " phase " + std::to_string(pi);
        const Where pw{state, static_cast<int>(pi), label};
        if (pi > 0) body_jump(s.phases[pi - 1].body_end, ph.body_start, pw, "from the previous phase");
        Feet after = feet_at[pi];
        for (int i = 0; i < kLegs; ++i) {
          if (!ph.support[static_cast<size_t>(i)]) after[static_cast<size_t>(i)] = ph.swing[static_cast<size_t>(i)].back();
        }
        jump(after, feet_at[pi + 1], pw, "between this phase and the next");
        const bool moving = !SamePose(ph.body_start, ph.body_end);
        const int n = moving ? o_.phase_samples + 1 : 0;
        for (int j = 0; j <= n; ++j) {
          const double t = n ? double(j) / n : 0.0;
          CheckInstant({state, static_cast<int>(pi), label + " t=" + Num(t)},
                       n ? Lerp(ph.body_start, ph.body_end, t) : ph.body_start, feet_at[pi], ph.support);
        }
        for (int i = 0; i < kLegs; ++i) {
          if (!ph.support[static_cast<size_t>(i)]) CheckSwing(pw, ph, i);
        }
      }
      body_jump(s.phases.back().body_end, s.body, where, "from the transition's end to the state");
    }
    auto endpoint = [&](const std::optional<Eigen::Vector3d>& want, const State& s, Reason reason, int index,
                        const char* what) {
      if (!want) return;
      const double d = std::hypot(s.body.x - want->x(), s.body.y - want->y());
      const double dyaw = std::abs(Wrap(s.body.yaw - want->z()));
      if (d > o_.position_tolerance || dyaw > o_.yaw_tolerance) {
        Fail(reason, {index, -1, "state " + std::to_string(index)},
             std::string("body ") + Num(d) + " m / " + Num(dyaw) + " rad from the " + what);
      }
    };
    endpoint(o_.start, plan.front(), Reason::kStartMismatch, 0, "start");
    endpoint(o_.goal, plan.back(), Reason::kGoalNotReached, static_cast<int>(plan.size()) - 1, "goal");
  }

 private:
  const robot::RobotDescription& d_;
  const HeightField& t_;
  Options o_;
  Report* r_;
  std::array<LegModel, kLegs> legs_;
  std::array<std::optional<Joints>, kLegs> warm_;
  double clearance_, link_radius_, foot_radius_, margin_;
  Eigen::Vector3d size_, com_;
};

}  // namespace

const char* ReasonName(Reason reason) {
  switch (reason) {
    case Reason::kMalformed: return "malformed";
    case Reason::kFootOnUnknown: return "foot_on_unknown";
    case Reason::kFootInAir: return "foot_in_air";
    case Reason::kFootInTerrain: return "foot_in_terrain";
    case Reason::kTooFewFeet: return "too_few_feet";
    case Reason::kUnstable: return "unstable";
    case Reason::kOutOfReach: return "out_of_reach";
    case Reason::kJointLimit: return "joint_limit";
    case Reason::kBodyCollision: return "body_collision";
    case Reason::kLegCollision: return "leg_collision";
    case Reason::kSwingCollision: return "swing_collision";
    case Reason::kStepTooHigh: return "step_too_high";
    case Reason::kGroundClearance: return "ground_clearance";
    case Reason::kTeleport: return "teleport";
    case Reason::kStartMismatch: return "start_mismatch";
    case Reason::kGoalNotReached: return "goal_not_reached";
    case Reason::kPlanStatus: return "plan_status";
    case Reason::kReportMismatch: return "report_mismatch";
    case Reason::kCount: break;
  }
  return "?";
}

bool Report::ok() const {
  for (size_t c : counts) {
    if (c > 0) return false;
  }
  return true;
}

std::vector<Reason> Report::Reasons() const {
  std::vector<Reason> out;
  for (size_t i = 0; i < counts.size(); ++i) {
    if (counts[i] > 0) out.push_back(static_cast<Reason>(i));
  }
  return out;
}

void Report::Add(Reason reason, int state, int phase, std::string message, size_t max_findings) {
  ++counts[static_cast<size_t>(reason)];
  if (findings.size() < max_findings) findings.push_back({reason, state, phase, std::move(message)});
}

std::string Report::Summary() const {
  std::ostringstream s;
  s << (ok() ? "ok" : "FAILED") << " (" << checked_instants << " instants, min clearance " << min_clearance
    << " m, min stability margin " << min_stability << " m, max ground clearance " << max_ground_clearance
    << " m, max step height " << max_step_height << " m)";
  if (!ok()) {
    s << "\n  reasons:";
    for (Reason r : Reasons()) s << " " << ReasonName(r) << " x" << counts[static_cast<size_t>(r)];
  }
  for (const Finding& f : findings) s << "\n  " << ReasonName(f.reason) << ": " << f.message;
  return s.str();
}

namespace {
// Cell index of a coordinate, clamped to [-1, size] (outside = unknown; no overflow for far or
// non-finite coordinates).
int CellIndexOf(double v, double origin, double resolution, int size) {
  const double c = std::floor((v - origin) / resolution);
  if (!(c >= 0)) return -1;
  if (c >= size) return size;
  return static_cast<int>(c);
}
}  // namespace

int HeightField::Col(double x) const { return CellIndexOf(x, origin_x, resolution, size_x); }
int HeightField::Row(double y) const { return CellIndexOf(y, origin_y, resolution, size_y); }

HeightField HeightField::FromGrid(const grid::ElevationGrid& grid, double min_x, double min_y, double max_x,
                                  double max_y) {
  const grid::RegionRaster region = grid.Read().ExtractFine(min_x, min_y, max_x, max_y);
  HeightField f;
  f.origin_x = region.origin_x;
  f.origin_y = region.origin_y;
  f.resolution = region.resolution;
  f.size_x = static_cast<int>(region.size_x);
  f.size_y = static_cast<int>(region.size_y);
  f.heights = region.heights;
  return f;
}

HeightField HeightField::FromRaster(const raster::RasterGrid& raster) {
  HeightField f;
  f.origin_x = raster.origin_x;
  f.origin_y = raster.origin_y;
  f.resolution = raster.resolution;
  f.size_x = raster.width;
  f.size_y = raster.height;
  f.heights.resize(static_cast<size_t>(raster.width) * static_cast<size_t>(raster.height));
  for (int row = 0; row < raster.height; ++row) {
    const int y_index = raster.height - 1 - row;  // raster row 0 = largest y
    std::copy_n(raster.heights.begin() + static_cast<std::ptrdiff_t>(row) * raster.width, raster.width,
                f.heights.begin() + static_cast<std::ptrdiff_t>(y_index) * raster.width);
  }
  return f;
}

double GroundClearance(const robot::RobotDescription& d, const HeightField& terrain, const Pose& pose,
                       double spacing) {
  const Eigen::Isometry3d t = ToIso(pose);
  const double length = d.body().length(), width = d.body().width(), bottom = -0.5 * d.body().height();
  const int nx = std::max(1, static_cast<int>(std::ceil(length / spacing)));
  const int ny = std::max(1, static_cast<int>(std::ceil(width / spacing)));
  double g = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= nx; ++i) {
    for (int j = 0; j <= ny; ++j) {
      const Eigen::Vector3d p = t * Eigen::Vector3d((double(i) / nx - 0.5) * length, (double(j) / ny - 0.5) * width, bottom);
      const float h = terrain.At(terrain.Col(p.x()), terrain.Row(p.y()));
      if (!std::isnan(h)) g = std::min(g, p.z() - h);
    }
  }
  return g;
}

Report CheckPlan(const robot::RobotDescription& description, const HeightField& terrain, const Plan& plan,
                 const Options& options) {
  Report report;
  if (plan.empty()) {
    report.Add(Reason::kMalformed, -1, -1, "empty plan", options.max_findings);
    return report;
  }
  Checker(description, terrain, options, &report).Run(plan);
  return report;
}

Report CheckPlan(const robot::RobotDescription& description, const grid::ElevationGrid& grid, const Plan& plan,
                 const Options& options) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  auto extend = [&](double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    x0 = std::min(x0, x); x1 = std::max(x1, x);
    y0 = std::min(y0, y); y1 = std::max(y1, y);
  };
  for (const State& s : plan) {
    extend(s.body.x, s.body.y);
    for (const auto& f : s.feet) extend(f.x(), f.y());
  }
  if (!(x1 >= x0)) return CheckPlan(description, HeightField(), plan, options);
  const HeightField field = HeightField::FromGrid(grid, x0 - 1.0, y0 - 1.0, x1 + 1.0, y1 + 1.0);
  return CheckPlan(description, field, plan, options);
}

}  // namespace plan_check
}  // namespace terrain
