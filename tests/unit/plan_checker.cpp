#include "plan_checker.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Geometry>

namespace plan_check {

namespace {

using terrain::grid::CellIndex;
using terrain::grid::ElevationGrid;

double Wrap(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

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

bool SamePose(const Pose& a, const Pose& b) {
  return std::abs(a.x - b.x) < 1e-9 && std::abs(a.y - b.y) < 1e-9 && std::abs(a.z - b.z) < 1e-9 &&
         std::abs(a.roll - b.roll) < 1e-9 && std::abs(a.pitch - b.pitch) < 1e-9 &&
         std::abs(Wrap(a.yaw - b.yaw)) < 1e-9;
}

// Signed distance of q from the boundary of the convex hull of pts (positive inside),
// hull by gift wrapping.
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

class Checker {
 public:
  Checker(const terrain::robot::Robot& robot, const ElevationGrid& grid, const Options& o, Report* r)
      : robot_(robot), view_(grid.Read()), res_(grid.resolution()), o_(o), r_(r) {
    const auto& d = robot.description();
    clearance_ = d.limits().min_clearance();
    link_radius_ = d.collision().link_radius();
    foot_radius_ = d.foot_radius();
    margin_ = d.limits().stability_margin();
    size_ = Eigen::Vector3d(d.body().length(), d.body().width(), d.body().height());
    com_ = Eigen::Vector3d(d.body().centre_of_mass().x(), d.body().centre_of_mass().y(),
                           d.body().centre_of_mass().z());
  }

  void Fail(const std::string& where, const std::string& what) {
    r_->ok = false;
    if (r_->errors.size() < 20) r_->errors.push_back(where + ": " + what);
  }

  float H(int64_t ix, int64_t iy) const {
    return view_.Height(CellIndex{static_cast<int32_t>(ix), static_cast<int32_t>(iy)});
  }
  int64_t Ix(double v) const { return static_cast<int64_t>(std::floor(v / res_)); }

  double MaxHeight(double x0, double y0, double x1, double y1) const {
    double m = -1e9;
    for (int64_t iy = Ix(y0); iy <= Ix(y1); ++iy) {
      for (int64_t ix = Ix(x0); ix <= Ix(x1); ++ix) {
        const float h = H(ix, iy);
        if (!std::isnan(h)) m = std::max<double>(m, h);
      }
    }
    return m;
  }

  // Distance of p from the union of cell columns within `search` [m] (capped at search;
  // negative inside a column).
  double PointDistance(const Eigen::Vector3d& p, double search) const {
    double best = search;
    for (int64_t iy = Ix(p.y() - search); iy <= Ix(p.y() + search); ++iy) {
      for (int64_t ix = Ix(p.x() - search); ix <= Ix(p.x() + search); ++ix) {
        const float h = H(ix, iy);
        if (std::isnan(h)) continue;
        const double x0 = ix * res_, x1 = x0 + res_, y0 = iy * res_, y1 = y0 + res_;
        const double dx = std::max({x0 - p.x(), 0.0, p.x() - x1});
        const double dy = std::max({y0 - p.y(), 0.0, p.y() - y1});
        const double dz = std::max(p.z() - h, 0.0);
        if (dx == 0 && dy == 0 && dz == 0) return p.z() - h;  // inside: <= 0
        best = std::min(best, std::sqrt(dx * dx + dy * dy + dz * dz));
      }
    }
    return best;
  }

  void Clearance(const std::string& where, const std::string& what, double d) {
    r_->min_clearance = std::min(r_->min_clearance, d);
    if (d < clearance_ - o_.tolerance) {
      std::ostringstream s;
      s << what << " clearance " << d << " m < " << clearance_ << " m";
      Fail(where, s.str());
    }
  }

  void CheckCapsule(const std::string& where, const std::string& what, const Eigen::Vector3d& a,
                    const Eigen::Vector3d& b, double radius) {
    const double pad = radius + clearance_ + res_;
    const double h = MaxHeight(std::min(a.x(), b.x()) - pad, std::min(a.y(), b.y()) - pad,
                               std::max(a.x(), b.x()) + pad, std::max(a.y(), b.y()) + pad);
    if (std::min(a.z(), b.z()) - radius - h >= clearance_ + 0.01) return;  // far above everything
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / o_.link_spacing)));
    double d = 1e9;
    for (int i = 0; i <= n; ++i) {
      d = std::min(d, PointDistance(a + (b - a) * (double(i) / n), radius + clearance_ + 0.01) - radius);
    }
    Clearance(where, what, d);
  }

  void CheckBody(const std::string& where, const Pose& pose) {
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
    const double pad = clearance_ + res_;
    if (zmin - MaxHeight(x0 - pad, y0 - pad, x1 + pad, y1 + pad) >= clearance_ + 0.01) return;
    // Sample the bottom and the four side faces.
    double d = 1e9;
    const int nx = static_cast<int>(std::ceil(size_.x() / o_.body_spacing));
    const int ny = static_cast<int>(std::ceil(size_.y() / o_.body_spacing));
    const int nz = static_cast<int>(std::ceil(size_.z() / o_.body_spacing));
    auto sample = [&](double u, double v, double w) {
      const Eigen::Vector3d p = t * Eigen::Vector3d((u - 0.5) * size_.x(), (v - 0.5) * size_.y(), (w - 0.5) * size_.z());
      d = std::min(d, PointDistance(p, clearance_ + 0.01));
    };
    for (int i = 0; i <= nx; ++i) for (int j = 0; j <= ny; ++j) sample(double(i) / nx, double(j) / ny, 0.0);
    for (int k = 0; k <= nz; ++k) {
      for (int i = 0; i <= nx; ++i) { sample(double(i) / nx, 0.0, double(k) / nz); sample(double(i) / nx, 1.0, double(k) / nz); }
      for (int j = 0; j <= ny; ++j) { sample(0.0, double(j) / ny, double(k) / nz); sample(1.0, double(j) / ny, double(k) / nz); }
    }
    Clearance(where, "body", d);
  }

  // IK and link clearance of one leg with its foot at `foot` (map) and the body at `pose`.
  void CheckLeg(const std::string& where, const Pose& pose, int leg, const Eigen::Vector3d& foot,
                bool foot_sphere) {
    const Eigen::Isometry3d t = ToIso(pose);
    const auto& k = robot_.leg(leg);
    const terrain::robot::IkResult ik = k.Inverse(t.inverse() * foot);
    if (ik.status != terrain::robot::IkStatus::kOk) {
      Fail(where, "leg " + std::to_string(leg) + " IK " + terrain::robot::IkStatusName(ik.status));
      return;
    }
    const terrain::robot::LegPoints p = k.Points(ik.angles);
    const Eigen::Vector3d hip = t * p.hip, fj = t * p.femur_joint, knee = t * p.knee, tip = t * p.foot;
    const std::string name = "leg " + std::to_string(leg);
    CheckCapsule(where, name + " coxa", hip, fj, link_radius_);
    CheckCapsule(where, name + " femur", fj, knee, link_radius_);
    const double len = (tip - knee).norm();
    if (len > o_.foot_exclusion) {
      CheckCapsule(where, name + " tibia", knee, tip + (knee - tip) * (o_.foot_exclusion / len), link_radius_);
    }
    if (foot_sphere) CheckCapsule(where, name + " swinging foot", tip, tip, foot_radius_);
  }

  // One instant with the body at `pose`, standing feet `feet` where support[i].
  void CheckInstant(const std::string& where, const Pose& pose, const Feet& feet,
                    const std::array<bool, 6>& support) {
    ++r_->checked_instants;
    std::vector<Eigen::Vector2d> pts;
    for (int i = 0; i < 6; ++i) {
      if (!support[static_cast<size_t>(i)]) continue;
      const Eigen::Vector3d& f = feet[static_cast<size_t>(i)];
      pts.push_back(f.head<2>());
      CheckLeg(where, pose, i, f, false);
      const float h = H(Ix(f.x()), Ix(f.y()));
      if (std::isnan(h)) {
        Fail(where, "foot " + std::to_string(i) + " on an unknown cell");
      } else if (std::abs(f.z() - foot_radius_ - h) > o_.foot_surface_tolerance + o_.tolerance) {
        std::ostringstream s;
        s << "foot " << i << " not on the surface: sole " << f.z() - foot_radius_ << " m, cell " << h << " m";
        Fail(where, s.str());
      }
    }
    if (pts.size() < 3) {
      Fail(where, std::to_string(pts.size()) + " feet in support");
      return;
    }
    const double m = HullMargin(pts, (ToIso(pose) * com_).head<2>());
    r_->min_stability = std::min(r_->min_stability, m);
    if (m < margin_ - o_.tolerance) {
      std::ostringstream s;
      s << "CoM " << m << " m inside the support polygon < margin " << margin_ << " m";
      Fail(where, s.str());
    }
    CheckBody(where, pose);
  }

  void Run(const std::vector<State>& plan) {
    const auto& lim = robot_.description().limits();
    for (size_t si = 0; si < plan.size(); ++si) {
      const State& s = plan[si];
      const std::string where = "state " + std::to_string(si);
      CheckInstant(where, s.body, s.feet, s.support);
      if (si == 0) continue;
      const State& prev = plan[si - 1];
      const double step = std::hypot(s.body.x - prev.body.x, s.body.y - prev.body.y);
      if (step > lim.max_step() + o_.tolerance) Fail(where, "body step " + std::to_string(step) + " m");
      if (std::abs(Wrap(s.body.yaw - prev.body.yaw)) > lim.max_yaw_step() + o_.tolerance) Fail(where, "yaw step too large");
      if (s.phases.empty()) Fail(where, "no transition from the previous state");
      Feet feet = prev.feet;
      Pose body = prev.body;
      for (size_t pi = 0; pi < s.phases.size(); ++pi) {
        const Phase& ph = s.phases[pi];
        const std::string pw = where + " phase " + std::to_string(pi);
        if (!SamePose(ph.body_start, body)) Fail(pw, "body does not continue the previous phase");
        for (int i = 0; i < 6; ++i) {
          if ((ph.feet_start[static_cast<size_t>(i)] - feet[static_cast<size_t>(i)]).norm() > 1e-9) Fail(pw, "foot " + std::to_string(i) + " jumps");
        }
        const bool moving = !SamePose(ph.body_start, ph.body_end);
        const int n = moving ? o_.phase_samples + 1 : 0;
        for (int j = 0; j <= n; ++j) {
          CheckInstant(pw, n ? Lerp(ph.body_start, ph.body_end, double(j) / n) : ph.body_start, feet, ph.support);
        }
        for (int i = 0; i < 6; ++i) {
          const auto& w = ph.swing[static_cast<size_t>(i)];
          if (ph.support[static_cast<size_t>(i)]) {
            if (!w.empty()) Fail(pw, "standing leg with a swing");
            continue;
          }
          if (w.size() < 2 || (w.front() - feet[static_cast<size_t>(i)]).norm() > 1e-9) {
            Fail(pw, "swing of leg " + std::to_string(i) + " does not start at its foot");
            continue;
          }
          double total = 0;
          for (size_t k = 1; k < w.size(); ++k) total += (w[k] - w[k - 1]).norm();
          double done = 0;
          for (size_t k = 1; k < w.size(); ++k) {
            const double len = (w[k] - w[k - 1]).norm();
            const int m = std::max(1, static_cast<int>(std::ceil(len / 0.005)));
            const bool lifted = k != 1 && k + 1 != w.size();
            for (int j = 0; j <= m; ++j) {
              const Eigen::Vector3d q = w[k - 1] + (w[k] - w[k - 1]) * (double(j) / m);
              const double u = total > 0 ? (done + len * j / m) / total : 1.0;
              CheckLeg(pw + " swing", Lerp(ph.body_start, ph.body_end, u), i, q, lifted);
            }
            done += len;
          }
          feet[static_cast<size_t>(i)] = w.back();
        }
        body = ph.body_end;
      }
      if (!s.phases.empty()) {
        if (!SamePose(body, s.body)) Fail(where, "transition does not end at the state's body pose");
        for (int i = 0; i < 6; ++i) {
          if ((feet[static_cast<size_t>(i)] - s.feet[static_cast<size_t>(i)]).norm() > 1e-9) Fail(where, "transition does not end at foot " + std::to_string(i));
        }
      }
    }
  }

 private:
  const terrain::robot::Robot& robot_;
  ElevationGrid::View view_;
  double res_;
  Options o_;
  Report* r_;
  double clearance_, link_radius_, foot_radius_, margin_;
  Eigen::Vector3d size_, com_;
};

}  // namespace

std::string Report::Summary() const {
  std::ostringstream s;
  s << (ok ? "ok" : "FAILED") << " (" << checked_instants << " instants, min clearance " << min_clearance
    << " m, min stability margin " << min_stability << " m)";
  for (const std::string& e : errors) s << "\n  " << e;
  return s.str();
}

Report CheckPlan(const terrain::robot::Robot& robot, const terrain::grid::ElevationGrid& grid,
                 const std::vector<State>& plan, const Options& options) {
  Report report;
  if (plan.empty()) {
    report.ok = false;
    report.errors.push_back("empty plan");
    return report;
  }
  Checker(robot, grid, options, &report).Run(plan);
  return report;
}

}  // namespace plan_check
