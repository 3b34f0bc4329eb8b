#include "terrain/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "terrain/sim/noise.h"

namespace terrain {
namespace sim {
namespace {

using Vec2 = Eigen::Vector2d;

// Smooth 1-D noise in [-1, 1] along the path (value noise with unit lattice).
double Noise1(uint64_t seed, double s) { return ValueNoise2(seed, s, 0.5); }

// Moves a camera position out of every object (inflated by a clearance): below an elevated
// object (canopy), above a low one (bush, slab, wall, box), or sideways (trunk).
Eigen::Vector3d AvoidObjects(const World& world, Eigen::Vector3d c, double ground, double max_height) {
  constexpr double kClear = 0.25;  // [m]
  for (int pass = 0; pass < 3; ++pass) {
    bool moved = false;
    for (const Primitive& p : world.primitives()) {
      bool inside = false;
      const Eigen::Vector3d q = c - p.centre;
      switch (p.shape) {
        case Shape::kEllipsoid:
          inside = q.cwiseQuotient(p.half + Eigen::Vector3d::Constant(kClear)).norm() < 1.0;
          break;
        case Shape::kCylinder:
          inside = std::hypot(q.x(), q.y()) < p.half.x() + kClear && std::abs(q.z()) < p.half.z() + kClear;
          break;
        case Shape::kBox: {
          const double lx = p.cos_yaw * q.x() + p.sin_yaw * q.y(), ly = -p.sin_yaw * q.x() + p.cos_yaw * q.y();
          inside = std::abs(lx) < p.half.x() + kClear && std::abs(ly) < p.half.y() + kClear &&
                   std::abs(q.z()) < p.half.z() + kClear;
          break;
        }
      }
      if (!inside) continue;
      moved = true;
      if (p.box_min.z() > ground + 0.9) {
        c.z() = std::max(ground + 0.3, p.box_min.z() - kClear - 0.05);
      } else if (p.box_max.z() < ground + max_height + 0.8) {
        c.z() = p.box_max.z() + kClear + 0.05;
      } else {
        Vec2 r(q.x(), q.y());
        if (r.norm() < 1e-6) r = Vec2(1, 0);
        const double radius = std::max(p.half.x(), p.half.y()) + kClear + 0.05;
        c.head<2>() = p.centre.head<2>() + r.normalized() * radius;
      }
    }
    if (!moved) break;
  }
  return c;
}

}  // namespace

Eigen::Matrix3d CameraRotation(double yaw, double pitch, double roll) {
  const Eigen::Vector3d f(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), -std::sin(pitch));
  const Eigen::Vector3d r(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d d = f.cross(r);
  const Eigen::Vector3d r2 = std::cos(roll) * r + std::sin(roll) * d;
  const Eigen::Vector3d d2 = -std::sin(roll) * r + std::cos(roll) * d;
  Eigen::Matrix3d R;
  R.col(0) = r2;
  R.col(1) = d2;
  R.col(2) = f;
  return R;
}

std::vector<CameraPose> MakeTrajectory(const Scene& scene, const TrajectoryOptions& o, uint64_t seed) {
  if (o.height_min() > o.height_max()) {
    throw std::invalid_argument("trajectory: height_min " + std::to_string(o.height_min()) +
                                " m is above height_max " + std::to_string(o.height_max()) + " m");
  }
  const World& w = *scene.world;
  const double border = 0.3;  // keep the camera inside the world [m]
  const double W = w.size_x(), H = w.size_y();
  Rect a = scene.planning_area;
  a.min_x = std::clamp(a.min_x - o.margin(), border, W - border);
  a.max_x = std::clamp(a.max_x + o.margin(), border, W - border);
  a.min_y = std::clamp(a.min_y - o.margin(), border, H - border);
  a.max_y = std::clamp(a.max_y + o.margin(), border, H - border);
  const bool along_x = (a.max_x - a.min_x) >= (a.max_y - a.min_y);
  // Work in (u, v): u along the lanes, v across.
  const double u0 = along_x ? a.min_x : a.min_y, u1 = along_x ? a.max_x : a.max_y;
  const double v0 = along_x ? a.min_y : a.min_x, v1 = along_x ? a.max_y : a.max_x;
  const double u_lo = border, u_hi = (along_x ? W : H) - border;
  const double spacing = o.lane_spacing() > 0 ? o.lane_spacing() : scene.lane_spacing;
  const int lanes = std::max(1, static_cast<int>(std::ceil((v1 - v0) / spacing - 1e-9)));
  const double lead = 1.0;  // lanes start behind the area: the view begins ~0.3 m ahead [m]
  std::vector<Vec2> uv;     // dense polyline
  auto add_segment = [&](const Vec2& p, const Vec2& q) {
    const int n = std::max(1, static_cast<int>(std::ceil((q - p).norm() / 0.02)));
    for (int k = uv.empty() ? 0 : 1; k <= n; ++k) uv.push_back(p + (q - p) * (static_cast<double>(k) / n));
  };
  Vec2 prev_end = Vec2::Zero(), prev_dir = Vec2::Zero();
  for (int k = 0; k < lanes; ++k) {
    const double v = v0 + (k + 0.5) * (v1 - v0) / lanes;
    const bool forward = k % 2 == 0;
    const Vec2 begin(forward ? std::max(u_lo, u0 - lead) : std::min(u_hi, u1 + lead), v);
    const Vec2 end(forward ? u1 : u0, v);
    const Vec2 dir(forward ? 1.0 : -1.0, 0.0);
    if (k > 0) {  // turn: cubic Bezier from the previous lane's end to this lane's begin
      const double reach = 0.6 * std::max(0.5, (begin - prev_end).norm());
      const Vec2 c1 = prev_end + prev_dir * reach, c2 = begin - dir * reach;
      Vec2 last = prev_end;
      for (int s = 1; s <= 40; ++s) {
        const double t = s / 40.0;
        Vec2 p = std::pow(1 - t, 3) * prev_end + 3 * std::pow(1 - t, 2) * t * c1 + 3 * (1 - t) * t * t * c2 +
                 std::pow(t, 3) * begin;
        p.x() = std::clamp(p.x(), u_lo, u_hi);
        add_segment(last, p);
        last = p;
      }
    }
    add_segment(begin, end);
    prev_end = end;
    prev_dir = dir;
  }
  // Arc length.
  std::vector<double> s(uv.size(), 0.0);
  for (size_t k = 1; k < uv.size(); ++k) s[k] = s[k - 1] + (uv[k] - uv[k - 1]).norm();
  const double length = s.back();
  int frames = o.frames();
  if (frames == 0) frames = std::max(2, static_cast<int>(std::floor(length / o.step())) + 1);
  const double step = frames > 1 ? length / (frames - 1) : 0.0;
  auto at = [&](double sq) {
    sq = std::clamp(sq, 0.0, length);
    const size_t k = static_cast<size_t>(std::upper_bound(s.begin(), s.end(), sq) - s.begin());
    if (k == 0) return uv.front();
    if (k >= uv.size()) return uv.back();
    const double seg = s[k] - s[k - 1];
    const double t = seg > 0 ? (sq - s[k - 1]) / seg : 0.0;
    return Vec2(uv[k - 1] + t * (uv[k] - uv[k - 1]));
  };
  const uint64_t ns = Hash(seed, 0x7a5);
  std::vector<CameraPose> poses;
  poses.reserve(frames);
  const int64_t t0 = static_cast<int64_t>(std::llround(o.start_time() * 1e9));
  for (int i = 0; i < frames; ++i) {
    const double sq = i * step;
    const Vec2 p = at(sq);
    const Vec2 ahead = at(sq + 0.5) - at(sq - 0.5);
    const double heading_uv = std::atan2(ahead.y(), ahead.x());
    const double x = along_x ? p.x() : p.y(), y = along_x ? p.y() : p.x();
    const double heading = along_x ? heading_uv : std::atan2(std::cos(heading_uv), std::sin(heading_uv));
    const double ground = w.GroundHeight(x, y);
    const double hn = 0.5 + 0.5 * Noise1(Hash(ns, 1), sq / 4.0);
    const double height = o.height_min() + (o.height_max() - o.height_min()) * hn;
    Eigen::Vector3d c(x, y, ground + height);
    c = AvoidObjects(w, c, ground, o.height_max());
    const double yaw = heading + o.wobble() * Noise1(Hash(ns, 2), sq / 2.0);
    const double pitch = o.pitch() + o.wobble() * Noise1(Hash(ns, 3), sq / 1.5);
    const double roll = 0.5 * o.wobble() * Noise1(Hash(ns, 4), sq / 1.7);
    CameraPose pose;
    pose.stamp_ns = t0 + static_cast<int64_t>(std::llround(sq / o.speed() * 1e9));
    if (i > 0 && pose.stamp_ns <= poses.back().stamp_ns) pose.stamp_ns = poses.back().stamp_ns + 1;
    pose.camera_to_world.linear() = CameraRotation(yaw, pitch, roll);
    pose.camera_to_world.translation() = c;
    poses.push_back(pose);
  }
  return poses;
}

}  // namespace sim
}  // namespace terrain
