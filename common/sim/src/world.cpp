#include "terrain/sim/world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "terrain/sim/noise.h"
#include "parallel.h"

namespace terrain {
namespace sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

Eigen::Vector3f HsvToRgb(const Hsv& hsv) {
  double h = std::fmod(hsv.h, 360.0);
  if (h < 0) h += 360.0;
  const double s = std::clamp(hsv.s, 0.0, 1.0);
  const double v = std::clamp(hsv.v, 0.0, 1.0);
  const double c = v * s;
  const double hp = h / 60.0;
  const double x = c * (1.0 - std::abs(std::fmod(hp, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  if (hp < 1) { r = c; g = x; }
  else if (hp < 2) { r = x; g = c; }
  else if (hp < 3) { g = c; b = x; }
  else if (hp < 4) { g = x; b = c; }
  else if (hp < 5) { r = x; b = c; }
  else { r = c; b = x; }
  const double m = v - c;
  return Eigen::Vector3f(static_cast<float>(r + m), static_cast<float>(g + m), static_cast<float>(b + m));
}

namespace {

Hsv RgbToHsv(const Eigen::Vector3f& rgb) {
  const double r = rgb.x(), g = rgb.y(), b = rgb.z();
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b}), c = mx - mn;
  Hsv out;
  out.v = mx;
  out.s = mx > 0 ? c / mx : 0.0;
  if (c > 0) {
    if (mx == r) out.h = 60.0 * std::fmod((g - b) / c + 6.0, 6.0);
    else if (mx == g) out.h = 60.0 * ((b - r) / c + 2.0);
    else out.h = 60.0 * ((r - g) / c + 4.0);
  }
  return out;
}

// Moves `hsv` towards hue `target` [deg] by at most `shift` [deg], saturation times `scale`.
Hsv ShiftHue(Hsv hsv, double target, double shift, double scale) {
  double d = std::fmod(target - hsv.h + 540.0, 360.0) - 180.0;  // (-180, 180]
  hsv.h += std::clamp(d, -shift, shift);
  hsv.s = std::clamp(hsv.s * scale, 0.0, 1.0);
  return hsv;
}

}  // namespace

void World::ShiftVegetationHue(const std::vector<uint8_t>& vegetation, double target_hue, double shift,
                               double saturation_scale) {
  if (finalized_) throw std::logic_error("World::ShiftVegetationHue after Finalize");
  std::array<bool, 256> veg{};
  for (uint8_t c : vegetation) veg[c] = true;
  for (size_t k = 0; k < albedo_.size(); ++k) {
    if (!veg[class_[k]]) continue;
    albedo_[k] = HsvToRgb(ShiftHue(RgbToHsv(albedo_[k]), target_hue, shift, saturation_scale));
  }
  for (Primitive& p : primitives_) {
    if (p.material.pattern != Pattern::kFoliage || !veg[p.class_id]) continue;
    p.material.base = ShiftHue(p.material.base, target_hue, shift, saturation_scale);
  }
}

World::World(int nx, int ny, double resolution, std::vector<std::string> class_names)
    : nx_(nx), ny_(ny), res_(resolution), class_names_(std::move(class_names)) {
  if (nx < 2 || ny < 2 || !(resolution > 0)) {
    throw std::invalid_argument("world needs at least 2x2 cells of positive size");
  }
  const size_t n = static_cast<size_t>(nx) * ny;
  height_.assign(n, 0.0f);
  class_.assign(n, 0);
  albedo_.assign(n, Eigen::Vector3f(0.5f, 0.5f, 0.5f));
  albedo_value_.assign(n, 0.5f);
  fine_texture_.fill(0.05f);
}

double World::GroundHeight(double x, double y) const {
  double gx = x / res_ - 0.5, gy = y / res_ - 0.5;
  gx = std::clamp(gx, 0.0, static_cast<double>(nx_ - 1));
  gy = std::clamp(gy, 0.0, static_cast<double>(ny_ - 1));
  const int j = std::min(static_cast<int>(gx), nx_ - 2);
  const int i = std::min(static_cast<int>(gy), ny_ - 2);
  const double tx = gx - j, ty = gy - i;
  const float* r0 = &height_[Index(i, j)];
  const float* r1 = r0 + nx_;
  const double a = r0[0] + tx * (r0[1] - r0[0]);
  const double b = r1[0] + tx * (r1[1] - r1[0]);
  return a + ty * (b - a);
}

Eigen::Vector3d World::GroundNormal(double x, double y) const {
  // Gradient of the bilinear patch under (x, y).
  double gx = std::clamp(x / res_ - 0.5, 0.0, static_cast<double>(nx_ - 1));
  double gy = std::clamp(y / res_ - 0.5, 0.0, static_cast<double>(ny_ - 1));
  const int j = std::min(static_cast<int>(gx), nx_ - 2);
  const int i = std::min(static_cast<int>(gy), ny_ - 2);
  const double tx = gx - j, ty = gy - i;
  const float* r0 = &height_[Index(i, j)];
  const float* r1 = r0 + nx_;
  const double dhdx = ((1 - ty) * (r0[1] - r0[0]) + ty * (r1[1] - r1[0])) / res_;
  const double dhdy = ((1 - tx) * (r1[0] - r0[0]) + tx * (r1[1] - r0[1])) / res_;
  return Eigen::Vector3d(-dhdx, -dhdy, 1.0).normalized();
}

uint8_t World::GroundClass(double x, double y) const {
  const int j = static_cast<int>(std::floor(x / res_));
  const int i = static_cast<int>(std::floor(y / res_));
  if (i < 0 || j < 0 || i >= ny_ || j >= nx_) return 255;
  return class_[Index(i, j)];
}

void DeriveBounds(Primitive* p) {
  p->cos_yaw = std::cos(p->yaw);
  p->sin_yaw = std::sin(p->yaw);
  Eigen::Vector3d ext = p->half;
  if (p->shape == Shape::kBox) {
    ext.x() = std::abs(p->cos_yaw) * p->half.x() + std::abs(p->sin_yaw) * p->half.y();
    ext.y() = std::abs(p->sin_yaw) * p->half.x() + std::abs(p->cos_yaw) * p->half.y();
  }
  p->box_min = p->centre - ext;
  p->box_max = p->centre + ext;
  p->bounding_radius = ext.norm();
}

void World::AddPrimitive(Primitive p) {
  if (finalized_) throw std::logic_error("World::AddPrimitive after Finalize");
  DeriveBounds(&p);
  primitives_.push_back(p);
}

void World::Finalize() {
  double sum = 0.0;
  for (int j = 0; j < nx_; ++j) sum += height_[Index(0, j)] + height_[Index(ny_ - 1, j)];
  for (int i = 0; i < ny_; ++i) sum += height_[Index(i, 0)] + height_[Index(i, nx_ - 1)];
  apron_height_ = static_cast<float>(sum / (2.0 * (nx_ + ny_)));
  BuildBlocks();
  BakeLighting();
  finalized_ = true;
}

void World::BuildBlocks() {
  bnx_ = (nx_ + kBlock - 1) / kBlock;
  bny_ = (ny_ + kBlock - 1) / kBlock;
  block_max_.assign(static_cast<size_t>(bnx_) * bny_, -1e9f);
  block_slope_.assign(static_cast<size_t>(bnx_) * bny_, 0.0f);
  global_max_ = -1e9f;
  for (int bi = 0; bi < bny_; ++bi) {
    for (int bj = 0; bj < bnx_; ++bj) {
      const int i0 = std::max(0, bi * kBlock - 1), i1 = std::min(ny_ - 1, (bi + 1) * kBlock + 1);
      const int j0 = std::max(0, bj * kBlock - 1), j1 = std::min(nx_ - 1, (bj + 1) * kBlock + 1);
      float mx = -1e9f, gx = 0.0f, gy = 0.0f;
      for (int i = i0; i <= i1; ++i) {
        for (int j = j0; j <= j1; ++j) {
          const float h = height_[Index(i, j)];
          mx = std::max(mx, h);
          if (j < j1) gx = std::max(gx, std::abs(height_[Index(i, j + 1)] - h));
          if (i < i1) gy = std::max(gy, std::abs(height_[Index(i + 1, j)] - h));
        }
      }
      const size_t b = static_cast<size_t>(bi) * bnx_ + bj;
      block_max_[b] = mx + 1e-4f;
      block_slope_[b] = static_cast<float>((gx + gy) / res_);
      global_max_ = std::max(global_max_, block_max_[b]);
    }
  }
}

void World::BakeLighting() {
  const Lighting& L = lighting_;
  const Eigen::Vector3d l = L.sun_direction.normalized();
  // Object shadows on the ground: for every primitive, only the cells its shadow can reach.
  cv::Mat shadow(ny_, nx_, CV_32FC1, cv::Scalar(1.0f));
  sun_ir_.assign(height_.size(), 0.0f);
  float hmin = 1e9f, hmax = -1e9f;
  for (float h : height_) {
    hmin = std::min(hmin, h);
    hmax = std::max(hmax, h);
  }
  if (l.z() > 0.05) {
    for (size_t k = 0; k < primitives_.size(); ++k) {
      const Primitive& p = primitives_[k];
      double x0 = kInf, y0 = kInf, x1 = -kInf, y1 = -kInf;
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d q((c & 1) ? p.box_max.x() : p.box_min.x(),
                                (c & 2) ? p.box_max.y() : p.box_min.y(),
                                (c & 4) ? p.box_max.z() : p.box_min.z());
        for (double z0 : {static_cast<double>(hmin), static_cast<double>(hmax)}) {
          const double s = std::max(0.0, (q.z() - z0) / l.z());
          const double x = q.x() - l.x() * s, y = q.y() - l.y() * s;
          x0 = std::min(x0, x);
          x1 = std::max(x1, x);
          y0 = std::min(y0, y);
          y1 = std::max(y1, y);
        }
      }
      const int j0 = std::max(0, static_cast<int>(std::floor(x0 / res_)));
      const int j1 = std::min(nx_ - 1, static_cast<int>(std::ceil(x1 / res_)));
      const int i0 = std::max(0, static_cast<int>(std::floor(y0 / res_)));
      const int i1 = std::min(ny_ - 1, static_cast<int>(std::ceil(y1 / res_)));
      ParallelRows(i1 - i0 + 1, DefaultThreads(), [&](int r) {
        const int i = i0 + r;
        float* row = shadow.ptr<float>(i);
        for (int j = j0; j <= j1; ++j) {
          const Eigen::Vector3d o(CellX(j), CellY(i), height_[Index(i, j)] + 0.002);
          double t;
          Eigen::Vector3d n;
          if (IntersectPrimitive(p, o, l, 1e-4, 1e3, &t, &n)) {
            double trans = p.shadow_transmittance;
            if (trans > 0.0) {  // dappled light through foliage
              const double nz = ValueNoise2(Hash(p.material.seed, 77), o.x() / 0.12, o.y() / 0.12);
              trans = std::clamp(trans + 0.5 * nz, 0.0, 1.0);
            }
            row[j] *= static_cast<float>(trans);
          }
        }
      });
    }
    cv::GaussianBlur(shadow, shadow, cv::Size(0, 0), 1.5);
  }
  ParallelRows(ny_, DefaultThreads(), [&](int i) {
    for (int j = 0; j < nx_; ++j) {
      const int jm = std::max(0, j - 1), jp = std::min(nx_ - 1, j + 1);
      const int im = std::max(0, i - 1), ip = std::min(ny_ - 1, i + 1);
      const double dx = (height_[Index(i, jp)] - height_[Index(i, jm)]) / ((jp - jm) * res_);
      const double dy = (height_[Index(ip, j)] - height_[Index(im, j)]) / ((ip - im) * res_);
      const Eigen::Vector3d n = Eigen::Vector3d(-dx, -dy, 1.0).normalized();
      const double direct = L.sun * std::max(0.0, n.dot(l)) * shadow.at<float>(i, j);
      sun_ir_[Index(i, j)] = static_cast<float>(direct * L.infrared);
      const double sky = L.ambient * (0.55 + 0.45 * n.z());
      Eigen::Vector3f& a = albedo_[Index(i, j)];
      if (L.wetness > 0.0) a *= static_cast<float>(1.0 - 0.4 * L.wetness);
      albedo_value_[Index(i, j)] = a.maxCoeff();
      a = (a * static_cast<float>(direct + sky)).cwiseProduct(L.tint);
    }
  });
}

bool World::IntersectPrimitive(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                               double t_min, double t_max, double* t_out, Eigen::Vector3d* normal) {
  switch (p.shape) {
    case Shape::kEllipsoid: {
      const Eigen::Vector3d oc = (o - p.centre).cwiseQuotient(p.half);
      const Eigen::Vector3d dc = d.cwiseQuotient(p.half);
      const double a = dc.squaredNorm();
      const double b = oc.dot(dc);
      const double c = oc.squaredNorm() - 1.0;
      const double disc = b * b - a * c;
      if (disc < 0) return false;
      const double sq = std::sqrt(disc);
      double t = (-b - sq) / a;
      if (t <= t_min) t = (-b + sq) / a;
      if (t <= t_min || t >= t_max) return false;
      *t_out = t;
      const Eigen::Vector3d q = o + t * d - p.centre;
      *normal = q.cwiseQuotient(p.half.cwiseProduct(p.half)).normalized();
      if (normal->dot(d) > 0) *normal = -*normal;
      return true;
    }
    case Shape::kCylinder: {
      const double r = p.half.x();
      const double z0 = p.centre.z() - p.half.z(), z1 = p.centre.z() + p.half.z();
      double best = t_max;
      Eigen::Vector3d bn;
      bool found = false;
      const double ox = o.x() - p.centre.x(), oy = o.y() - p.centre.y();
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a > 1e-14) {
        const double b = ox * d.x() + oy * d.y();
        const double c = ox * ox + oy * oy - r * r;
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double sq = std::sqrt(disc);
          for (double t : {(-b - sq) / a, (-b + sq) / a}) {
            if (t <= t_min || t >= best) continue;
            const double z = o.z() + t * d.z();
            if (z < z0 || z > z1) continue;
            best = t;
            bn = Eigen::Vector3d(ox + t * d.x(), oy + t * d.y(), 0.0) / r;
            found = true;
            break;
          }
        }
      }
      if (std::abs(d.z()) > 1e-14) {
        for (double zc : {z1, z0}) {
          const double t = (zc - o.z()) / d.z();
          if (t <= t_min || t >= best) continue;
          const double x = ox + t * d.x(), y = oy + t * d.y();
          if (x * x + y * y > r * r) continue;
          best = t;
          bn = Eigen::Vector3d(0, 0, zc == z1 ? 1.0 : -1.0);
          found = true;
        }
      }
      if (!found) return false;
      *t_out = best;
      *normal = bn.dot(d) > 0 ? -bn : bn;
      return true;
    }
    case Shape::kBox: {
      // Into the box frame (rotation by -yaw).
      const Eigen::Vector3d q = o - p.centre;
      const double c = p.cos_yaw, s = p.sin_yaw;
      const Eigen::Vector3d ol(c * q.x() + s * q.y(), -s * q.x() + c * q.y(), q.z());
      const Eigen::Vector3d dl(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
      double tn = -kInf, tf = kInf;
      int axis_n = -1, axis_f = -1;
      for (int k = 0; k < 3; ++k) {
        if (std::abs(dl[k]) < 1e-14) {
          if (ol[k] < -p.half[k] || ol[k] > p.half[k]) return false;
          continue;
        }
        double t1 = (-p.half[k] - ol[k]) / dl[k], t2 = (p.half[k] - ol[k]) / dl[k];
        if (t1 > t2) std::swap(t1, t2);
        if (t1 > tn) { tn = t1; axis_n = k; }
        if (t2 < tf) { tf = t2; axis_f = k; }
        if (tn > tf) return false;
      }
      double t = tn;
      int axis = axis_n;
      if (t <= t_min) { t = tf; axis = axis_f; }
      if (t <= t_min || t >= t_max || axis < 0) return false;
      Eigen::Vector3d nl = Eigen::Vector3d::Zero();
      nl[axis] = dl[axis] > 0 ? -1.0 : 1.0;
      if (t == tf && tn <= t_min) nl = -nl;  // inside the box: the exit face
      *t_out = t;
      *normal = Eigen::Vector3d(c * nl.x() - s * nl.y(), s * nl.x() + c * nl.y(), nl.z());
      if (normal->dot(d) > 0) *normal = -*normal;
      return true;
    }
  }
  return false;
}

bool World::IntersectHeightfield(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                                 double t_max, Hit* hit) const {
  double t0 = t_min, t1 = t_max;
  // Clip to the height range and to the world's extent.
  if (d.z() >= 0.0) {
    if (o.z() + t0 * d.z() > global_max_) return false;
  } else {
    t0 = std::max(t0, (o.z() - global_max_) / -d.z());
  }
  const double ext[2] = {size_x(), size_y()};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(d[k]) < 1e-14) {
      if (o[k] < 0.0 || o[k] > ext[k]) return false;
      continue;
    }
    double a = (0.0 - o[k]) / d[k], b = (ext[k] - o[k]) / d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (t0 >= t1) return false;
  const double dxy = std::hypot(d.x(), d.y());
  const double down = std::max(-d.z(), 0.0);
  // Never less than ~one cell: a sign change is then refined by bisection.
  const double min_step = 0.9 * res_ / std::max(dxy, std::abs(d.z()));
  const double block_size = kBlock * res_;
  const double inv_dx = std::abs(d.x()) > 1e-14 ? 1.0 / d.x() : kInf;
  const double inv_dy = std::abs(d.y()) > 1e-14 ? 1.0 / d.y() : kInf;

  double t = t0;
  double prev_t = -1.0, prev_f = 0.0;
  while (t < t1) {
    const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
    const int bj = std::clamp(static_cast<int>(x / block_size), 0, bnx_ - 1);
    const int bi = std::clamp(static_cast<int>(y / block_size), 0, bny_ - 1);
    double t_exit = t1;
    if (inv_dx != kInf) {
      const double bx = (d.x() > 0 ? bj + 1 : bj) * block_size;
      t_exit = std::min(t_exit, (bx - o.x()) * inv_dx);
    }
    if (inv_dy != kInf) {
      const double by = (d.y() > 0 ? bi + 1 : bi) * block_size;
      t_exit = std::min(t_exit, (by - o.y()) * inv_dy);
    }
    t_exit = std::max(t_exit, t);
    const size_t b = static_cast<size_t>(bi) * bnx_ + bj;
    const double bm = block_max_[b];
    const double z_in = o.z() + t * d.z(), z_out = o.z() + t_exit * d.z();
    if (std::min(z_in, z_out) > bm) {
      prev_t = t_exit;
      prev_f = -1.0;  // not evaluated (positive: the ray is above the block); see below
      t = t_exit + 1e-7 + 1e-9 * t_exit;
      continue;
    }
    // March inside the block with a Lipschitz-safe step (never below min_step).
    const double denom = std::max(down + block_slope_[b] * dxy, 1e-9);
    while (t <= t_exit && t < t1) {
      const Eigen::Vector3d p = o + t * d;
      const double f = p.z() - GroundHeight(p.x(), p.y());
      if (f <= 1e-4) {
        double hit_t = t;
        if (f < 0.0 && prev_t >= 0.0 && prev_t < t && prev_f < 0.0) {
          const Eigen::Vector3d q = o + prev_t * d;
          prev_f = q.z() - GroundHeight(q.x(), q.y());
        }
        if (f < 0.0 && prev_t >= 0.0 && prev_t < t && prev_f > 0.0) {
          // Regula falsi: the surface is smooth within the bracket (about one cell).
          double lo = prev_t, hi = t, f_lo = prev_f, f_hi = f;
          for (int k = 0; k < 3; ++k) {
            hit_t = lo + (hi - lo) * f_lo / (f_lo - f_hi);
            const Eigen::Vector3d m = o + hit_t * d;
            const double fm = m.z() - GroundHeight(m.x(), m.y());
            if (std::abs(fm) < 2e-4) break;
            if (fm > 0.0) { lo = hit_t; f_lo = fm; } else { hi = hit_t; f_hi = fm; }
          }
        }
        hit->t = hit_t;
        hit->point = o + hit_t * d;
        hit->normal = GroundNormal(hit->point.x(), hit->point.y());
        hit->class_id = GroundClass(hit->point.x(), hit->point.y());
        hit->primitive = -1;
        return true;
      }
      prev_t = t;
      prev_f = f;
      t += std::max(f / denom, min_step);
    }
  }
  return false;
}

bool World::Intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                      const std::vector<int>* candidates, Hit* hit) const {
  double best = t_max;
  int best_k = -1;
  Eigen::Vector3d best_n;
  auto test = [&](int k) {
    double t;
    Eigen::Vector3d n;
    if (IntersectPrimitive(primitives_[k], o, d, t_min, best, &t, &n)) {
      best = t;
      best_k = k;
      best_n = n;
    }
  };
  if (candidates) {
    for (int k : *candidates) test(k);
  } else {
    for (int k = 0; k < static_cast<int>(primitives_.size()); ++k) test(k);
  }
  if (IntersectHeightfield(o, d, t_min, best, hit)) return true;
  if (best_k < 0) {
    // The unlabelled plain around the world, so that views over the edge still see ground.
    if (d.z() >= 0.0) return false;
    const double t = (apron_height_ - o.z()) / d.z();
    if (t <= t_min || t >= t_max) return false;
    const Eigen::Vector3d p = o + t * d;
    if (p.x() >= 0.0 && p.y() >= 0.0 && p.x() <= size_x() && p.y() <= size_y()) return false;
    hit->t = t;
    hit->point = p;
    hit->normal = Eigen::Vector3d::UnitZ();
    hit->class_id = 255;
    hit->primitive = -2;
    return true;
  }
  hit->t = best;
  hit->point = o + best * d;
  hit->normal = best_n;
  hit->class_id = primitives_[best_k].class_id;
  hit->primitive = best_k;
  return true;
}

Eigen::Vector3f World::ObjectAlbedo(const Primitive& p, const Eigen::Vector3d& q,
                                    const Eigen::Vector3d& n) const {
  const Material& m = p.material;
  Hsv hsv = m.base;
  const double patch = ValueNoise3(m.seed, q.x() / 0.3, q.y() / 0.3, q.z() / 0.3);
  const double patch_h = ValueNoise3(Hash(m.seed, 1), q.x() / 0.5, q.y() / 0.5, q.z() / 0.5);
  double v_scale = 1.0 + m.patch_variation * patch + m.point_variation * CellNoise3(Hash(m.seed, 2), q.x(), q.y(), q.z(), 0.01);
  hsv.h += m.hue_variation * patch_h;
  switch (m.pattern) {
    case Pattern::kBark: {
      const double furrow = ValueNoise3(Hash(m.seed, 3), q.x() / 0.025, q.y() / 0.025, q.z() / 0.25);
      v_scale *= 1.0 + 0.25 * furrow;
      break;
    }
    case Pattern::kFoliage: {
      const double clump = ValueNoise3(Hash(m.seed, 4), q.x() / 0.07, q.y() / 0.07, q.z() / 0.07);
      const double fine = CellNoise3(Hash(m.seed, 5), q.x(), q.y(), q.z(), 0.02);
      v_scale *= 1.0 + 0.35 * clump + 0.15 * fine;
      hsv.h += 8.0 * clump;
      hsv.s *= 1.0 + 0.1 * fine;
      break;
    }
    case Pattern::kWoodGrain: {
      const double lx = p.cos_yaw * (q.x() - p.centre.x()) + p.sin_yaw * (q.y() - p.centre.y());
      const double grain = std::sin((q.z() + lx * 0.05 + 0.01 * ValueNoise2(m.seed, lx / 0.2, q.z() / 0.05)) *
                                    6.283185307179586 / 0.011);
      v_scale *= 1.0 + 0.07 * grain;
      break;
    }
    case Pattern::kPanels: {
      const double joint = std::fmod(q.z() + 10.0, 0.6);
      if (joint < 0.012) v_scale *= 0.7;
      v_scale *= 1.0 + 0.12 * ValueNoise3(Hash(m.seed, 6), q.x() / 0.8, q.y() / 0.8, q.z() / 0.4);
      break;
    }
    case Pattern::kConcrete: {
      v_scale *= 1.0 + 0.08 * CellNoise3(Hash(m.seed, 7), q.x(), q.y(), q.z(), 0.004);
      break;
    }
    case Pattern::kPlain:
      break;
  }
  (void)n;
  hsv.v *= v_scale;
  return HsvToRgb(hsv);
}

Eigen::Vector3f World::Shade(const Hit& hit, float* albedo_value, float* sun_infrared) const {
  *sun_infrared = 0.0f;
  if (hit.primitive == -2) {
    *sun_infrared = static_cast<float>(lighting_.sun * lighting_.infrared *
                                       std::max(0.0, lighting_.sun_direction.normalized().z()));
    const double n = 0.15 * Fbm2(0xa760, hit.point.x(), hit.point.y(), 1.0, 3) +
                     0.1 * CellNoise3(0xa761, hit.point.x(), hit.point.y(), 0.0, 0.01);
    Eigen::Vector3f apron = apron_colour_;
    if (lighting_.wetness > 0.0) apron *= static_cast<float>(1.0 - 0.4 * lighting_.wetness);
    *albedo_value = apron.maxCoeff();
    const double light = lighting_.sun * std::max(0.0, lighting_.sun_direction.normalized().z()) + lighting_.ambient;
    return (apron * static_cast<float>(light * (1.0 + n))).cwiseProduct(lighting_.tint);
  }
  if (hit.primitive < 0) {
    // Bilinear between cell centres (no blocky cells up close) plus texture below the cell size.
    const double gx = std::clamp(hit.point.x() / res_ - 0.5, 0.0, static_cast<double>(nx_ - 1));
    const double gy = std::clamp(hit.point.y() / res_ - 0.5, 0.0, static_cast<double>(ny_ - 1));
    const int j = std::min(static_cast<int>(gx), nx_ - 2);
    const int i = std::min(static_cast<int>(gy), ny_ - 2);
    const float tx = static_cast<float>(gx - j), ty = static_cast<float>(gy - i);
    const size_t k = Index(i, j);
    const Eigen::Vector3f a = albedo_[k] + tx * (albedo_[k + 1] - albedo_[k]);
    const Eigen::Vector3f b = albedo_[k + nx_] + tx * (albedo_[k + nx_ + 1] - albedo_[k + nx_]);
    const uint8_t cls = hit.class_id;
    const double fine = CellNoise3(0x5eed, hit.point.x(), hit.point.y(), 0.0, 0.003);
    const int jc = std::clamp(static_cast<int>(hit.point.x() / res_), 0, nx_ - 1);
    const int ic = std::clamp(static_cast<int>(hit.point.y() / res_), 0, ny_ - 1);
    *albedo_value = albedo_value_[Index(ic, jc)];
    *sun_infrared = sun_ir_[Index(ic, jc)];
    return (a + ty * (b - a)) * static_cast<float>(1.0 + fine_texture_[cls] * fine);
  }
  const Primitive& p = primitives_[hit.primitive];
  Eigen::Vector3f a = ObjectAlbedo(p, hit.point, hit.normal);
  if (lighting_.wetness > 0.0) a *= static_cast<float>(1.0 - 0.4 * lighting_.wetness);
  *albedo_value = a.maxCoeff();
  const Eigen::Vector3d l = lighting_.sun_direction.normalized();
  double direct = lighting_.sun * std::max(0.0, hit.normal.dot(l));
  // Foliage and bushes are partly self-shadowed inside.
  if (p.shadow_transmittance > 0.0) direct *= 0.6;
  *sun_infrared = static_cast<float>(direct * lighting_.infrared);
  const double sky = lighting_.ambient * (0.55 + 0.45 * hit.normal.z());
  return (a * static_cast<float>(direct + sky)).cwiseProduct(lighting_.tint);
}

raster::RasterGrid World::TopDown() const {
  raster::RasterGrid g;
  g.origin_x = 0.0;
  g.origin_y = 0.0;
  g.resolution = res_;
  g.classes = class_names_;
  g.Resize(nx_, ny_);
  for (int i = 0; i < ny_; ++i) {
    const int row = ny_ - 1 - i;
    for (int j = 0; j < nx_; ++j) {
      g.heights[static_cast<size_t>(row) * nx_ + j] = height_[Index(i, j)];
      g.class_ids[static_cast<size_t>(row) * nx_ + j] = class_[Index(i, j)];
    }
  }
  for (const Primitive& p : primitives_) {
    const int j0 = std::max(0, static_cast<int>(std::floor(p.box_min.x() / res_)));
    const int j1 = std::min(nx_ - 1, static_cast<int>(std::floor(p.box_max.x() / res_)));
    const int i0 = std::max(0, static_cast<int>(std::floor(p.box_min.y() / res_)));
    const int i1 = std::min(ny_ - 1, static_cast<int>(std::floor(p.box_max.y() / res_)));
    const Eigen::Vector3d down(0, 0, -1);
    for (int i = i0; i <= i1; ++i) {
      const int row = ny_ - 1 - i;
      for (int j = j0; j <= j1; ++j) {
        const Eigen::Vector3d o(CellX(j), CellY(i), p.box_max.z() + 1.0);
        double t;
        Eigen::Vector3d n;
        if (!IntersectPrimitive(p, o, down, 0.0, 1e3, &t, &n)) continue;
        const float z = static_cast<float>(o.z() - t);
        const size_t idx = static_cast<size_t>(row) * nx_ + j;
        if (z > g.heights[idx]) {
          g.heights[idx] = z;
          g.class_ids[idx] = p.class_id;
        }
      }
    }
  }
  return g;
}

}  // namespace sim
}  // namespace terrain
