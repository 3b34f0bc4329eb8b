#include "terrain/sim/scenes.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>

#include "terrain/classes/catalogue.h"
#include "terrain/sim/noise.h"
#include "parallel.h"

namespace terrain {
namespace sim {
namespace {

namespace out = classes::outdoor;
namespace ind = classes::indoor;
constexpr double kPi = 3.14159265358979323846;

using Vec2 = Eigen::Vector2d;

// ---------------------------------------------------------------------------------------
// Regions painted onto the ground: signed distance (negative inside) [m].

double SegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

struct Polyline {
  std::vector<Vec2> points;
  double Distance(const Vec2& p) const {
    double d = 1e18;
    for (size_t k = 0; k + 1 < points.size(); ++k) d = std::min(d, SegmentDistance(p, points[k], points[k + 1]));
    return d;
  }
  double Length() const {
    double l = 0;
    for (size_t k = 0; k + 1 < points.size(); ++k) l += (points[k + 1] - points[k]).norm();
    return l;
  }
};

Polyline Bezier(const Vec2& p0, const Vec2& p1, const Vec2& p2, int n = 48) {
  Polyline out_line;
  for (int k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) / n;
    out_line.points.push_back((1 - t) * (1 - t) * p0 + 2 * (1 - t) * t * p1 + t * t * p2);
  }
  return out_line;
}

struct Region {
  enum Kind { kBand, kEllipse, kRect } kind = kRect;
  uint8_t class_id = 0;
  Polyline line;        // kBand
  double half_width = 1.0;
  Vec2 centre = Vec2::Zero();  // kEllipse, kRect
  Vec2 radii = Vec2::Ones();   // ellipse radii or rect half sizes
  double yaw = 0.0;
  double edge_noise = 0.0;   // boundary wobble amplitude [m]
  // Scattered regions (leaves): cells are painted with a probability that fades over
  // `fade` [m] across the boundary, and only over the listed classes.
  bool scatter = false;
  double fade = 0.3;
  double density = 1.0;
  std::vector<uint8_t> over;

  double SignedDistance(const Vec2& p) const {
    switch (kind) {
      case kBand: return line.Distance(p) - half_width;
      case kEllipse: {
        const Vec2 q = p - centre;
        const double c = std::cos(-yaw), s = std::sin(-yaw);
        const Vec2 l(c * q.x() - s * q.y(), s * q.x() + c * q.y());
        const double k = std::hypot(l.x() / radii.x(), l.y() / radii.y());
        return (k - 1.0) * std::min(radii.x(), radii.y());
      }
      case kRect: {
        const Vec2 q = p - centre;
        const double c = std::cos(-yaw), s = std::sin(-yaw);
        const Vec2 l(std::abs(c * q.x() - s * q.y()) - radii.x(), std::abs(s * q.x() + c * q.y()) - radii.y());
        const double outside = Vec2(std::max(l.x(), 0.0), std::max(l.y(), 0.0)).norm();
        return outside + std::min(std::max(l.x(), l.y()), 0.0);
      }
    }
    return 1e18;
  }
  // Conservative bounding box for painting.
  void Bounds(double* x0, double* y0, double* x1, double* y1) const {
    const double pad = edge_noise + fade + 0.05;
    if (kind == kBand) {
      *x0 = *y0 = 1e18;
      *x1 = *y1 = -1e18;
      for (const Vec2& p : line.points) {
        *x0 = std::min(*x0, p.x()); *x1 = std::max(*x1, p.x());
        *y0 = std::min(*y0, p.y()); *y1 = std::max(*y1, p.y());
      }
      *x0 -= half_width + pad; *y0 -= half_width + pad; *x1 += half_width + pad; *y1 += half_width + pad;
      return;
    }
    const double r = radii.norm() + pad;
    *x0 = centre.x() - r; *x1 = centre.x() + r; *y0 = centre.y() - r; *y1 = centre.y() + r;
  }
};

// ---------------------------------------------------------------------------------------
// Appearance: per-class colour distributions (drawn per scene from the seed).

struct Look {
  Hsv base;
  double hue_var = 5.0;    // per-patch hue variation [deg]
  double sat_var = 0.1;    // per-patch relative saturation variation
  double val_var = 0.12;   // per-patch relative brightness variation
  double point_var = 0.1;  // per-cell relative brightness variation
};

struct Builder {
  World& w;
  std::mt19937_64 rng;
  uint64_t seed;
  double W, H;
  std::vector<Region> regions;
  std::vector<Look> looks;  // by class id
  std::vector<Vec2> keep_out;  // start, goal
  std::vector<std::pair<Vec2, double>> occupied;  // placed objects (centre, radius)

  double U(double a, double b) { return Uniform(rng, a, b); }
  Hsv Jitter(double h, double dh, double s, double ds, double v, double dv) {
    return Hsv{h + U(-dh, dh), std::clamp(s + U(-ds, ds), 0.0, 1.0), std::clamp(v + U(-dv, dv), 0.0, 1.0)};
  }
};

// Base terrain undulation [m].
double BaseHeight(uint64_t seed, double x, double y, double amplitude) {
  if (amplitude <= 0.0) return 0.0;
  return amplitude * (Fbm2(Hash(seed, 11), x, y, 7.0, 3));
}

void PaintClasses(Builder& b, uint8_t base_class) {
  World& w = b.w;
  for (int i = 0; i < w.ny(); ++i)
    for (int j = 0; j < w.nx(); ++j) w.ClassCell(i, j) = base_class;
  for (size_t r = 0; r < b.regions.size(); ++r) {
    const Region& reg = b.regions[r];
    double x0, y0, x1, y1;
    reg.Bounds(&x0, &y0, &x1, &y1);
    const double res = w.resolution();
    const int j0 = std::max(0, static_cast<int>(x0 / res)), j1 = std::min(w.nx() - 1, static_cast<int>(x1 / res));
    const int i0 = std::max(0, static_cast<int>(y0 / res)), i1 = std::min(w.ny() - 1, static_cast<int>(y1 / res));
    const uint64_t rs = Hash(b.seed, 1000 + r);
    ParallelRows(i1 - i0 + 1, DefaultThreads(), [&](int row) {
      const int i = i0 + row;
      for (int j = j0; j <= j1; ++j) {
        const Vec2 p(w.CellX(j), w.CellY(i));
        double sd = reg.SignedDistance(p);
        if (reg.edge_noise > 0) sd += reg.edge_noise * Fbm2(rs, p.x(), p.y(), 0.8, 3);
        uint8_t& c = w.ClassCell(i, j);
        if (!reg.scatter) {
          if (sd <= 0) c = reg.class_id;
          continue;
        }
        if (!reg.over.empty() && std::find(reg.over.begin(), reg.over.end(), c) == reg.over.end()) continue;
        // Leaves: fade across the boundary, clumped (4 cm leaves), denser inside.
        double prob = reg.density * std::clamp(0.5 - sd / reg.fade, 0.0, 1.0);
        prob *= 0.75 + 0.5 * ValueNoise2(Hash(rs, 3), p.x() / 0.06, p.y() / 0.06);
        const double u = ToUnit(Hash(rs, static_cast<uint64_t>(i), static_cast<uint64_t>(j)));
        if (u < prob) c = reg.class_id;
      }
    });
  }
}

// Fills heights and albedos of all cells from their classes.
void FinishGround(Builder& b, bool indoor, double undulation, double tile_w, double tile_h,
                  double green_tiles, const std::function<double(double, double)>& rough) {
  World& w = b.w;
  const uint64_t s = b.seed;
  ParallelRows(w.ny(), DefaultThreads(), [&](int i) {
    for (int j = 0; j < w.nx(); ++j) {
      const double x = w.CellX(j), y = w.CellY(i);
      const uint8_t c = w.ClassCell(i, j);
      const double u = 2.0 * ToUnit(Hash(s, 7, static_cast<uint64_t>(i), static_cast<uint64_t>(j))) - 1.0;
      const double u2 = 2.0 * ToUnit(Hash(s, 8, static_cast<uint64_t>(i), static_cast<uint64_t>(j))) - 1.0;
      const Look& look = b.looks[c];
      Hsv hsv = look.base;
      const double patch_v = Fbm2(Hash(s, 20 + c), x, y, 1.2, 3);
      const double patch_h = Fbm2(Hash(s, 40 + c), x, y, 2.5, 2);
      const double patch_s = Fbm2(Hash(s, 60 + c), x, y, 1.8, 2);
      hsv.h += look.hue_var * patch_h;
      hsv.s *= 1.0 + look.sat_var * patch_s;
      hsv.v *= 1.0 + look.val_var * patch_v + look.point_var * u;
      double h = BaseHeight(s, x, y, undulation);
      if (!indoor) {
        switch (c) {
          case out::kGrass: {
            h += 0.012 + 0.010 * Fbm2(Hash(s, 100), x, y, 0.06, 2) + 0.004 * u2;
            // Blade tips brighter and yellower, gaps darker; dry patches.
            hsv.v *= 1.0 + 0.18 * u2;
            hsv.h += 6.0 * u2;
            const double dry = Fbm2(Hash(s, 101), x, y, 3.0, 2);
            if (dry > 0.3) {
              const double k = std::min(1.0, (dry - 0.3) * 4.0);
              hsv.h -= 22.0 * k;
              hsv.s -= 0.12 * k;
              hsv.v *= 1.0 + 0.15 * k;
            }
            break;
          }
          case out::kLeaves: {
            h += 0.018 + 0.012 * Fbm2(Hash(s, 102), x, y, 0.08, 2) + 0.004 * u2;
            // One of a few leaf colours per ~4 cm leaf.
            const double pick = ToUnit(Hash(s, 103, static_cast<uint64_t>(std::floor(x / 0.04)),
                                            static_cast<uint64_t>(std::floor(y / 0.04))));
            if (pick < 0.35) { hsv.h = look.base.h - 8; hsv.s = 0.62; hsv.v = 0.33; }        // brown
            else if (pick < 0.6) { hsv.h = look.base.h + 2; hsv.s = 0.8; hsv.v = 0.55; }     // orange
            else if (pick < 0.78) { hsv.h = look.base.h + 16; hsv.s = 0.75; hsv.v = 0.6; }   // yellow
            else if (pick < 0.9) { hsv.h = look.base.h + 40; hsv.s = 0.5; hsv.v = 0.38; }    // still green
            else { hsv.h = look.base.h - 12; hsv.s = 0.45; hsv.v = 0.2; }                    // wet, dark
            hsv.v *= 1.0 + 0.15 * u + 0.1 * patch_v;
            hsv.h += look.hue_var * patch_h;
            break;
          }
          case out::kPavement: {
            // Running-bond tiles with seams, per-tile colour, some tiles greenish with age.
            const double row_f = std::floor(y / tile_h);
            const double off = std::fmod(std::abs(row_f), 2.0) * 0.5 * tile_w;
            const double col_f = std::floor((x + off) / tile_w);
            const double fx = (x + off) - col_f * tile_w, fy = y - row_f * tile_h;
            const uint64_t tile = Hash(s, 104, static_cast<uint64_t>(static_cast<int64_t>(col_f)),
                                       static_cast<uint64_t>(static_cast<int64_t>(row_f)));
            const double tu = 2.0 * ToUnit(tile) - 1.0;
            const double seam_w = 0.5 * w.resolution() + 0.001;
            const bool seam = fx < seam_w || fy < seam_w || tile_w - fx < 0.25 * seam_w ||
                              tile_h - fy < 0.25 * seam_w;
            h += 0.0015 * tu;
            hsv.v *= 1.0 + 0.1 * tu;
            hsv.h += 4.0 * tu;
            if (ToUnit(Hash(tile, 1)) < green_tiles) {
              hsv.h = 65.0 + 30.0 * ToUnit(Hash(tile, 2));
              hsv.s = std::min(1.0, hsv.s + 0.08 + 0.12 * ToUnit(Hash(tile, 3)));
              hsv.v *= 0.9;
            }
            if (seam) {
              h -= 0.005;
              hsv.v *= 0.55;
              if (u2 > 0.4) { hsv.h = 85.0; hsv.s = 0.35; }  // moss in the joints
            }
            break;
          }
          case out::kAsphalt: {
            h += 0.0012 * u2;
            hsv.v *= 1.0 + 0.2 * u2;  // aggregate grain
            const double repair = Fbm2(Hash(s, 105), x, y, 2.0, 2);
            if (repair > 0.45) hsv.v *= 0.8;
            break;
          }
          default:
            h += 0.003 * u2;
            break;
        }
      } else {
        switch (c) {
          case ind::kFloor:
            h += 0.0005 * u2;
            break;
          case ind::kGrass:  // artificial grass mat
            h += 0.02 + 0.006 * Fbm2(Hash(s, 110), x, y, 0.05, 2) + 0.003 * u2;
            hsv.v *= 1.0 + 0.2 * u2;
            hsv.h += 5.0 * u2;
            break;
          case ind::kAsphalt:
            h += 0.012 + 0.001 * u2;
            hsv.v *= 1.0 + 0.22 * u2;
            break;
          case ind::kWood: {
            h += 0.018;
            const double grain = std::sin((y + 0.01 * ValueNoise2(Hash(s, 111), x / 0.3, y / 0.05)) *
                                          2 * kPi / 0.012);
            hsv.v *= 1.0 + 0.07 * grain;
            const double plank = std::floor(y / 0.14);
            hsv.v *= 1.0 + 0.06 * (2.0 * ToUnit(Hash(s, 112, static_cast<uint64_t>(static_cast<int64_t>(plank)))) - 1.0);
            if (std::fmod(y, 0.14) < 0.004) hsv.v *= 0.6;
            break;
          }
          case ind::kSandstone:
            h += 0.01 + 0.004 * Fbm2(Hash(s, 113), x, y, 0.1, 2);
            hsv.v *= 1.0 + 0.12 * u2;
            break;
          default:
            break;
        }
      }
      if (rough) h += rough(x, y);
      w.HeightCell(i, j) = static_cast<float>(h);
      w.AlbedoCell(i, j) = HsvToRgb(hsv);
    }
  });
}

// ---------------------------------------------------------------------------------------
// Objects.

Material MaterialOf(Builder& b, const Look& look, Pattern pattern, double point_var) {
  Material m;
  m.base = Hsv{look.base.h + b.U(-look.hue_var, look.hue_var), look.base.s * (1.0 + b.U(-look.sat_var, look.sat_var)),
               look.base.v * (1.0 + b.U(-look.val_var, look.val_var))};
  m.hue_variation = look.hue_var;
  m.patch_variation = look.val_var;
  m.point_variation = point_var;
  m.pattern = pattern;
  m.seed = b.rng();
  return m;
}

bool Free(const Builder& b, const Vec2& c, double radius, double keep_out_radius) {
  if (c.x() - radius < 0.2 || c.y() - radius < 0.2 || c.x() + radius > b.W - 0.2 || c.y() + radius > b.H - 0.2) return false;
  for (const Vec2& k : b.keep_out)
    if ((k - c).norm() < radius + keep_out_radius) return false;
  for (const auto& o : b.occupied)
    if ((o.first - c).norm() < radius + o.second) return false;
  return true;
}

// True if the ground under a disc is all of the allowed classes.
bool GroundIs(const World& w, const Vec2& c, double radius, const std::vector<uint8_t>& allowed) {
  for (int k = 0; k < 13; ++k) {
    const double a = k * 2 * kPi / 12, r = k == 12 ? 0.0 : radius;
    const uint8_t cls = w.GroundClass(c.x() + r * std::cos(a), c.y() + r * std::sin(a));
    if (std::find(allowed.begin(), allowed.end(), cls) == allowed.end()) return false;
  }
  return true;
}

void AddTree(Builder& b, const Vec2& c, const Look& trunk_look, const Look& canopy_look) {
  World& w = b.w;
  const double g = w.GroundHeight(c.x(), c.y());
  const double r = b.U(0.1, 0.22);
  const double trunk_h = b.U(1.9, 2.8);
  Primitive trunk;
  trunk.shape = Shape::kCylinder;
  trunk.centre = Eigen::Vector3d(c.x(), c.y(), g - 0.05 + 0.5 * (trunk_h + 0.4));
  trunk.half = Eigen::Vector3d(r, r, 0.5 * (trunk_h + 0.4));
  trunk.class_id = out::kTrees;
  trunk.material = MaterialOf(b, trunk_look, Pattern::kBark, 0.08);
  w.AddPrimitive(trunk);
  const int lobes = UniformInt(b.rng, 1, 3);
  const double cr = b.U(1.0, 1.8);
  for (int k = 0; k < lobes; ++k) {
    Primitive canopy;
    canopy.shape = Shape::kEllipsoid;
    const double a = b.U(0, 2 * kPi), d = k == 0 ? 0.0 : b.U(0.3, 0.7) * cr;
    const double rz = b.U(0.7, 1.2) * (k == 0 ? 1.0 : 0.8);
    canopy.centre = Eigen::Vector3d(c.x() + d * std::cos(a), c.y() + d * std::sin(a), g + trunk_h + 0.6 * rz);
    const double rr = cr * (k == 0 ? 1.0 : b.U(0.55, 0.8));
    canopy.half = Eigen::Vector3d(rr * b.U(0.85, 1.15), rr * b.U(0.85, 1.15), rz);
    canopy.class_id = out::kTrees;
    canopy.material = MaterialOf(b, canopy_look, Pattern::kFoliage, 0.12);
    canopy.shadow_transmittance = b.U(0.15, 0.35);
    w.AddPrimitive(canopy);
  }
  b.occupied.push_back({c, r + 0.3});
}

void AddBush(Builder& b, const Vec2& c, double size, const Look& look) {
  World& w = b.w;
  const int blobs = UniformInt(b.rng, 2, 4);
  const double height = b.U(0.3, 1.0);
  for (int k = 0; k < blobs; ++k) {
    const double a = b.U(0, 2 * kPi), d = k == 0 ? 0.0 : b.U(0.2, 0.6) * size;
    const Vec2 p = c + d * Vec2(std::cos(a), std::sin(a));
    const double rz = 0.5 * height * (k == 0 ? 1.0 : b.U(0.6, 0.9));
    const double rxy = size * (k == 0 ? 1.0 : b.U(0.5, 0.8));
    Primitive blob;
    blob.shape = Shape::kEllipsoid;
    blob.centre = Eigen::Vector3d(p.x(), p.y(), w.GroundHeight(p.x(), p.y()) + 0.85 * rz);
    blob.half = Eigen::Vector3d(rxy * b.U(0.8, 1.2), rxy * b.U(0.8, 1.2), rz);
    blob.class_id = out::kBushes;
    blob.material = MaterialOf(b, look, Pattern::kFoliage, 0.15);
    blob.shadow_transmittance = 0.08;
    w.AddPrimitive(blob);
  }
  b.occupied.push_back({c, size * 1.5});
}

// A yawed box standing on the ground: top `height` above the lowest ground under it.
void AddBox(Builder& b, const Vec2& c, double len, double wid, double height, double yaw, uint8_t cls,
            const Material& m, double sink = 0.03) {
  World& w = b.w;
  double gmin = 1e9;
  for (int k = 0; k < 9; ++k) {
    const double sx = (k % 3 - 1) * 0.5 * len, sy = (k / 3 - 1) * 0.5 * wid;
    const Vec2 p = c + Vec2(std::cos(yaw) * sx - std::sin(yaw) * sy, std::sin(yaw) * sx + std::cos(yaw) * sy);
    gmin = std::min(gmin, w.GroundHeight(p.x(), p.y()));
  }
  Primitive box;
  box.shape = Shape::kBox;
  const double bottom = gmin - sink, top = gmin + height;
  box.centre = Eigen::Vector3d(c.x(), c.y(), 0.5 * (bottom + top));
  box.half = Eigen::Vector3d(0.5 * len, 0.5 * wid, 0.5 * (top - bottom));
  box.yaw = yaw;
  box.class_id = cls;
  box.material = m;
  w.AddPrimitive(box);
  b.occupied.push_back({c, 0.5 * std::hypot(len, wid)});
}

void AddManhole(Builder& b, const Vec2& c, double r, double height, const Material& m) {
  World& w = b.w;
  const double g = w.GroundHeight(c.x(), c.y());
  Primitive cyl;
  cyl.shape = Shape::kCylinder;
  cyl.centre = Eigen::Vector3d(c.x(), c.y(), g + 0.5 * (height - 0.03));
  cyl.half = Eigen::Vector3d(r, r, 0.5 * (height + 0.03));
  cyl.class_id = out::kConcrete;
  cyl.material = m;
  w.AddPrimitive(cyl);
  b.occupied.push_back({c, r});
}

// Places `count` items by rejection sampling in a rectangle; `place` returns false to reject.
void Scatter(Builder& b, int count, double x0, double y0, double x1, double y1,
             const std::function<bool(const Vec2&)>& place) {
  int placed = 0;
  for (int attempt = 0; attempt < count * 60 && placed < count; ++attempt) {
    const Vec2 c(b.U(x0, x1), b.U(y0, y1));
    if (place(c)) ++placed;
  }
}

// ---------------------------------------------------------------------------------------

std::vector<Look> OutdoorLooks(Builder& b) {
  std::vector<Look> l(8);
  l[out::kGrass] = {b.Jitter(92, 10, 0.58, 0.1, 0.42, 0.08), 8, 0.15, 0.18, 0.12};
  l[out::kBushes] = {b.Jitter(108, 12, 0.62, 0.1, 0.26, 0.05), 8, 0.12, 0.15, 0.15};
  l[out::kTrees] = {b.Jitter(28, 6, 0.35, 0.08, 0.3, 0.06), 5, 0.15, 0.15, 0.1};  // trunks
  l[out::kLeaves] = {b.Jitter(28, 5, 0.7, 0.1, 0.45, 0.08), 6, 0.1, 0.12, 0.15};
  l[out::kWall] = {b.Jitter(38, 10, 0.1, 0.04, 0.62, 0.08), 5, 0.2, 0.1, 0.06};
  l[out::kConcrete] = {b.Jitter(38, 10, 0.08, 0.04, 0.58, 0.08), 5, 0.2, 0.1, 0.08};
  // Asphalt close to (worn, dark) pavement; concrete close to walls (told apart by elevation).
  l[out::kPavement] = {b.Jitter(32, 10, 0.11, 0.05, 0.49, 0.07), 6, 0.25, 0.1, 0.08};
  l[out::kAsphalt] = {b.Jitter(215, 20, 0.06, 0.03, 0.39, 0.05), 10, 0.3, 0.08, 0.12};
  return l;
}

Look CanopyLook(Builder& b) { return {b.Jitter(100, 14, 0.6, 0.12, 0.32, 0.06), 10, 0.12, 0.2, 0.12}; }

Lighting OutdoorLighting(Builder& b) {
  Lighting L;
  const bool overcast = b.U(0, 1) < 0.3;
  const double elevation = b.U(25, 65) * kPi / 180, azimuth = b.U(0, 2 * kPi);
  L.sun_direction = Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                    std::sin(elevation));
  L.sun = overcast ? b.U(0.2, 0.35) : b.U(0.6, 0.85);
  L.ambient = overcast ? b.U(0.6, 0.75) : b.U(0.32, 0.45);
  L.tint = Eigen::Vector3f(static_cast<float>(1.0 + b.U(-0.05, 0.06)), 1.0f, static_cast<float>(1.0 + b.U(-0.06, 0.05)));
  L.sky_colour = overcast ? Eigen::Vector3f(0.78f, 0.8f, 0.83f) : Eigen::Vector3f(0.6f, 0.73f, 0.9f);
  return L;
}

// The preset's changes of the seed's light, then the explicitly set fields (LightingOptions).
// Its draws come from a stream of its own: the layout and the colours do not change.
void ApplyLightingOptions(const LightingOptions& o, uint64_t seed, World& world, Lighting* L) {
  constexpr double kDeg = kPi / 180.0;
  const std::string& preset = o.preset();
  HashRng rng(Hash(seed, 0x11947));
  double elevation = std::asin(std::clamp(L->sun_direction.normalized().z(), -1.0, 1.0));
  double azimuth = std::atan2(L->sun_direction.y(), L->sun_direction.x());
  bool direction_changed = false;
  double wetness = 0.0, autumn = 0.0;
  if (preset == "evening") {
    elevation = rng.Uniform(8, 14) * kDeg;
    direction_changed = true;
    L->sun = rng.Uniform(0.55, 0.7);
    L->ambient = rng.Uniform(0.26, 0.34);
    L->tint = Eigen::Vector3f(static_cast<float>(rng.Uniform(1.12, 1.2)), 0.96f, static_cast<float>(rng.Uniform(0.72, 0.8)));
    L->sky_colour = Eigen::Vector3f(0.86f, 0.66f, 0.5f);
  } else if (preset == "overcast") {
    L->sun = 0.0;
    L->ambient = rng.Uniform(0.8, 0.95);
    L->tint = Eigen::Vector3f(0.97f, 1.0f, static_cast<float>(rng.Uniform(1.02, 1.06)));
    L->sky_colour = Eigen::Vector3f(0.78f, 0.8f, 0.83f);
  } else if (preset == "wet") {
    wetness = 1.0;
  } else if (preset == "autumn") {
    autumn = 1.0;
  }
  if (o.sun_elevation_deg() >= 0) {
    elevation = o.sun_elevation_deg() * kDeg;
    direction_changed = true;
  }
  if (o.sun_azimuth_deg() >= 0) {
    azimuth = o.sun_azimuth_deg() * kDeg;
    direction_changed = true;
  }
  if (direction_changed) {
    L->sun_direction = Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                       std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  }
  if (o.sun_intensity() >= 0) L->sun = o.sun_intensity();
  if (o.ambient_intensity() >= 0) L->ambient = o.ambient_intensity();
  if (o.wetness() >= 0) wetness = o.wetness();
  if (o.autumn() >= 0) autumn = o.autumn();
  L->wetness = wetness;
  if (autumn > 0.0) {
    world.ShiftVegetationHue({out::kGrass, out::kBushes, out::kTrees}, 42.0, 55.0 * autumn, 1.0 - 0.15 * autumn);
  }
}

double Yaw(const Vec2& from, const Vec2& to) { return std::atan2(to.y() - from.y(), to.x() - from.x()); }

Rect AreaAround(const std::vector<Vec2>& pts, double margin, double W, double H) {
  Rect r{1e18, 1e18, -1e18, -1e18};
  for (const Vec2& p : pts) {
    r.min_x = std::min(r.min_x, p.x()); r.max_x = std::max(r.max_x, p.x());
    r.min_y = std::min(r.min_y, p.y()); r.max_y = std::max(r.max_y, p.y());
  }
  r.min_x = std::max(0.0, r.min_x - margin); r.min_y = std::max(0.0, r.min_y - margin);
  r.max_x = std::min(W, r.max_x + margin); r.max_y = std::min(H, r.max_y + margin);
  return r;
}

void Campus(Builder& b, Scene* scene) {
  const double W = b.W, H = b.H;
  b.looks = OutdoorLooks(b);
  const Look canopy = CanopyLook(b);
  const double yline = H * b.U(0.58, 0.66);
  const Vec2 start(W * b.U(0.1, 0.14), yline), goal(W * b.U(0.86, 0.9), yline + H * b.U(-0.03, 0.03));
  const double sag = H * b.U(0.16, 0.24);
  const Vec2 ctrl(0.5 * (start.x() + goal.x()) + W * b.U(-0.06, 0.06), yline - 2 * sag);
  Region path;
  path.kind = Region::kBand;
  path.class_id = out::kPavement;
  path.line = Bezier(start, ctrl, goal);
  path.line.points.insert(path.line.points.begin(), Vec2(0.0, start.y()));
  path.line.points.push_back(Vec2(W, goal.y()));
  path.half_width = b.U(0.8, 1.1);
  b.regions.push_back(path);
  // Fallen leaves along the path's edges and under trees (over grass, a little on the path).
  for (int k = 0; k < 5; ++k) {
    const double t = b.U(0.05, 0.95);
    const size_t idx = static_cast<size_t>(t * (path.line.points.size() - 1));
    const Vec2 p = path.line.points[idx];
    Region leaves;
    leaves.kind = Region::kEllipse;
    leaves.class_id = out::kLeaves;
    leaves.centre = p + Vec2(b.U(-0.5, 0.5), (k % 2 ? 1 : -1) * (path.half_width + b.U(0.2, 0.7)));
    leaves.radii = Vec2(b.U(0.8, 2.0), b.U(0.5, 1.0));
    leaves.yaw = b.U(0, kPi);
    leaves.scatter = true;
    leaves.fade = 0.5;
    leaves.density = b.U(0.8, 1.0);
    leaves.edge_noise = 0.25;
    leaves.over = {out::kGrass, out::kPavement};
    b.regions.push_back(leaves);
  }
  b.keep_out = {start, goal};
  // Trees on the lawn and south of the path, with fallen leaves under them.
  std::vector<Vec2> trees;
  Scatter(b, UniformInt(b.rng, 3, 5), 1.0, 1.0, W - 1.0, H - 1.0, [&](const Vec2& c) {
    if (!Free(b, c, 1.0, 2.5) || path.line.Distance(c) < path.half_width + 1.2) return false;
    for (const Vec2& t : trees) if ((t - c).norm() < 4.0) return false;
    trees.push_back(c);
    Region leaves;
    leaves.kind = Region::kEllipse;
    leaves.class_id = out::kLeaves;
    leaves.centre = c + Vec2(b.U(-0.4, 0.4), b.U(-0.4, 0.4));
    leaves.radii = Vec2(b.U(1.2, 2.2), b.U(1.2, 2.2));
    leaves.scatter = true;
    leaves.fade = 0.8;
    leaves.density = b.U(0.7, 1.0);
    leaves.edge_noise = 0.4;
    leaves.over = {out::kGrass, out::kPavement};
    b.regions.push_back(leaves);
    return true;
  });
  PaintClasses(b, out::kGrass);
  FinishGround(b, false, 0.08, b.U(0.25, 0.35), b.U(0.15, 0.25), b.U(0.12, 0.3), {});
  for (const Vec2& t : trees) b.occupied.push_back({t, 0.5});
  // Bushes at the lawn's edges: along the outer side of the path and the northern border.
  Scatter(b, UniformInt(b.rng, 6, 9), 0.8, 0.8, W - 0.8, H - 0.8, [&](const Vec2& c) {
    const double d = path.line.Distance(c);
    const bool path_edge = d > path.half_width + 0.6 && d < path.half_width + 1.6 && c.y() < yline - 0.5 * sag;
    const bool north_edge = c.y() > H - 2.5;
    if (!(path_edge || north_edge) || !Free(b, c, 0.7, 1.5)) return false;
    AddBush(b, c, b.U(0.3, 0.6), b.looks[out::kBushes]);
    return true;
  });
  for (const Vec2& t : trees) AddTree(b, t, b.looks[out::kTrees], canopy);
  scene->start = {start.x(), start.y(), Yaw(start, goal)};
  scene->goal = {goal.x(), goal.y(), Yaw(start, goal)};
  std::vector<Vec2> pts = {start, goal};
  for (size_t k = 1; k + 1 < path.line.points.size(); ++k) pts.push_back(path.line.points[k]);
  pts.erase(std::remove_if(pts.begin(), pts.end(), [&](const Vec2& p) { return p.x() < start.x() || p.x() > goal.x(); }),
            pts.end());
  scene->planning_area = AreaAround(pts, 0.0, W, H);
}

void Park(Builder& b, Scene* scene) {
  const double W = b.W, H = b.H;
  b.looks = OutdoorLooks(b);
  const Look canopy = CanopyLook(b);
  const double road_y = H * b.U(0.16, 0.22), road_half = b.U(1.5, 2.0);
  Region road;
  road.kind = Region::kBand;
  road.class_id = out::kAsphalt;
  const double road_dy = H * b.U(-0.04, 0.04);
  road.line.points = {Vec2(0, road_y), Vec2(W, road_y + road_dy)};
  road.half_width = road_half;
  b.regions.push_back(road);
  const Vec2 start(W * 0.08, road_y + 0.08 * road_dy);
  const Vec2 goal(W * b.U(0.8, 0.88), H * b.U(0.8, 0.88));
  const double jx = b.U(0.35, 0.5);
  const Vec2 junction(W * jx, road_y + jx * road_dy);
  Region path;
  path.kind = Region::kBand;
  path.class_id = out::kPavement;
  path.line = Bezier(junction, Vec2(junction.x() + W * b.U(0.0, 0.1), goal.y() - H * b.U(0.05, 0.15)), goal);
  path.line.points.push_back(goal + Vec2(0.0, 1.5));
  path.half_width = b.U(0.75, 1.0);
  b.regions.push_back(path);
  // Leaves under the trees of the north-west and along the path.
  std::vector<Vec2> trees;
  for (int k = 0; k < 6; ++k) {
    const Vec2 c(W * b.U(0.08, 0.45), H * b.U(0.45, 0.92));
    bool ok = true;
    for (const Vec2& t : trees) ok = ok && (t - c).norm() > 3.5;
    if (!ok || path.line.Distance(c) < path.half_width + 1.2) continue;
    trees.push_back(c);
    Region leaves;
    leaves.kind = Region::kEllipse;
    leaves.class_id = out::kLeaves;
    leaves.centre = c;
    leaves.radii = Vec2(b.U(1.5, 2.5), b.U(1.5, 2.5));
    leaves.scatter = true;
    leaves.fade = 0.8;
    leaves.density = b.U(0.75, 1.0);
    leaves.edge_noise = 0.4;
    leaves.over = {out::kGrass, out::kPavement};
    b.regions.push_back(leaves);
  }
  b.keep_out = {start, goal};
  PaintClasses(b, out::kGrass);
  FinishGround(b, false, 0.08, b.U(0.2, 0.3), b.U(0.2, 0.3), b.U(0.1, 0.25), {});
  for (const Vec2& t : trees) {
    if (Free(b, t, 0.5, 2.0)) AddTree(b, t, b.looks[out::kTrees], canopy);
  }
  // The concrete construction: a raised slab with blocks, on the grass east of the path.
  Scatter(b, 1, W * 0.55, H * 0.35, W * 0.9, H * 0.7, [&](const Vec2& c) {
    const double len = b.U(2.0, 3.0), wid = b.U(1.2, 2.0);
    if (!Free(b, c, 0.5 * std::hypot(len, wid), 1.5) || path.line.Distance(c) < 0.5 * std::hypot(len, wid) + path.half_width + 0.3)
      return false;
    const double yaw = b.U(-0.4, 0.4);
    AddBox(b, c, len, wid, b.U(0.1, 0.2), yaw, out::kConcrete,
           MaterialOf(b, b.looks[out::kConcrete], Pattern::kConcrete, 0.06));
    for (int k = 0; k < 3; ++k) {
      const Vec2 q = c + Vec2(std::cos(yaw + k * 2.1), std::sin(yaw + k * 2.1)) * (0.5 * std::hypot(len, wid) + b.U(0.6, 1.0));
      if (path.line.Distance(q) < path.half_width + 0.5 || !Free(b, q, 0.3, 1.2)) continue;
      AddBox(b, q, b.U(0.4, 0.6), b.U(0.4, 0.6), b.U(0.05, 0.2), b.U(0, kPi), out::kConcrete,
             MaterialOf(b, b.looks[out::kConcrete], Pattern::kConcrete, 0.06));
    }
    return true;
  });
  // Bushes along the road's north edge.
  Scatter(b, UniformInt(b.rng, 4, 7), 0.8, road_y + road_half + 0.8, W - 0.8, road_y + road_half + 2.0, [&](const Vec2& c) {
    if (!Free(b, c, 0.7, 1.5) || path.line.Distance(c) < path.half_width + 1.0 ||
        !GroundIs(b.w, c, 0.5, {out::kGrass, out::kLeaves}))
      return false;
    AddBush(b, c, b.U(0.3, 0.55), b.looks[out::kBushes]);
    return true;
  });
  scene->start = {start.x(), start.y(), 0.0};
  scene->goal = {goal.x(), goal.y(), kPi / 2};
  std::vector<Vec2> pts = {start, goal, junction};
  for (const Vec2& p : path.line.points) pts.push_back(p);
  scene->planning_area = AreaAround(pts, 0.0, W, H);
}

void Plaza(Builder& b, Scene* scene) {
  const double W = b.W, H = b.H;
  b.looks = OutdoorLooks(b);
  const Look canopy = CanopyLook(b);
  const Vec2 start(W * 0.1, H * 0.1), goal(W * 0.9, H * 0.9);
  b.keep_out = {start, goal};
  // Grass beds.
  std::vector<Region> beds;
  for (int k = 0; k < 8 && beds.size() < 4; ++k) {
    Region bed;
    bed.kind = Region::kRect;
    bed.class_id = out::kGrass;
    bed.centre = Vec2(W * b.U(0.2, 0.8), H * b.U(0.2, 0.8));
    bed.radii = Vec2(b.U(1.2, 2.5), b.U(0.8, 1.5));
    bed.yaw = UniformInt(b.rng, 0, 1) * kPi / 2;
    bool ok = (bed.centre - start).norm() > 3.5 && (bed.centre - goal).norm() > 3.5;
    for (const Region& o : beds) ok = ok && (o.centre - bed.centre).norm() > 4.5;
    if (!ok) continue;
    beds.push_back(bed);
    b.regions.push_back(bed);
    Region leaves = bed;
    leaves.kind = Region::kEllipse;
    leaves.class_id = out::kLeaves;
    leaves.centre = bed.centre + Vec2(b.U(-1, 1), b.U(-0.6, 0.6));
    leaves.radii = Vec2(b.U(0.6, 1.2), b.U(0.5, 1.0));
    leaves.scatter = true;
    leaves.fade = 0.5;
    leaves.density = b.U(0.6, 0.9);
    leaves.edge_noise = 0.2;
    leaves.over = {out::kGrass, out::kPavement};
    b.regions.push_back(leaves);
  }
  PaintClasses(b, out::kPavement);
  FinishGround(b, false, 0.04, b.U(0.3, 0.4), b.U(0.3, 0.4), b.U(0.15, 0.3), {});
  // Walls: an L along the north-west and a free-standing segment.
  const Material wall_m = MaterialOf(b, b.looks[out::kWall], Pattern::kPanels, 0.05);
  AddBox(b, Vec2(W * b.U(0.25, 0.4), H - 1.0), W * b.U(0.3, 0.4), b.U(0.2, 0.3), b.U(1.2, 2.0), 0.0, out::kWall, wall_m, 0.05);
  AddBox(b, Vec2(1.0, H * b.U(0.55, 0.7)), b.U(0.2, 0.3), H * b.U(0.25, 0.35), b.U(1.0, 1.8), 0.0, out::kWall, wall_m, 0.05);
  Scatter(b, 1, W * 0.4, H * 0.3, W * 0.7, H * 0.6, [&](const Vec2& c) {
    const double len = b.U(2.5, 4.0);
    if (!Free(b, c, 0.5 * len, 2.0)) return false;
    AddBox(b, c, len, b.U(0.2, 0.3), b.U(1.0, 2.0), b.U(-0.5, 0.5) + kPi / 4, out::kWall,
           MaterialOf(b, b.looks[out::kWall], Pattern::kPanels, 0.05), 0.05);
    return true;
  });
  // Raised concrete: manholes and slabs on the pavement.
  const Material concrete_m = MaterialOf(b, b.looks[out::kConcrete], Pattern::kConcrete, 0.06);
  Scatter(b, UniformInt(b.rng, 4, 6), 1.0, 1.0, W - 1.0, H - 1.0, [&](const Vec2& c) {
    const double r = b.U(0.3, 0.45);
    if (!Free(b, c, r + 0.3, 1.2) || !GroundIs(b.w, c, r + 0.1, {out::kPavement})) return false;
    AddManhole(b, c, r, b.U(0.05, 0.12), concrete_m);
    return true;
  });
  Scatter(b, UniformInt(b.rng, 2, 4), 1.0, 1.0, W - 1.0, H - 1.0, [&](const Vec2& c) {
    const double len = b.U(1.0, 2.0), wid = b.U(0.5, 1.0);
    if (!Free(b, c, 0.5 * std::hypot(len, wid) + 0.3, 1.2) || !GroundIs(b.w, c, 0.5 * std::hypot(len, wid), {out::kPavement}))
      return false;
    AddBox(b, c, len, wid, b.U(0.05, 0.2), b.U(0, kPi), out::kConcrete, MaterialOf(b, b.looks[out::kConcrete], Pattern::kConcrete, 0.06));
    return true;
  });
  // A tree and bushes in the grass beds.
  for (const Region& bed : beds) {
    if (b.U(0, 1) < 0.5 && Free(b, bed.centre, 0.5, 2.0)) {
      AddTree(b, bed.centre, b.looks[out::kTrees], canopy);
    } else {
      Scatter(b, 2, bed.centre.x() - bed.radii.x() * 0.7, bed.centre.y() - bed.radii.y() * 0.7,
              bed.centre.x() + bed.radii.x() * 0.7, bed.centre.y() + bed.radii.y() * 0.7, [&](const Vec2& c) {
                if (!Free(b, c, 0.5, 1.5) || !GroundIs(b.w, c, 0.3, {out::kGrass, out::kLeaves})) return false;
                AddBush(b, c, b.U(0.3, 0.5), b.looks[out::kBushes]);
                return true;
              });
    }
  }
  scene->start = {start.x(), start.y(), Yaw(start, goal)};
  scene->goal = {goal.x(), goal.y(), Yaw(start, goal)};
  scene->planning_area = AreaAround({start, goal}, 0.0, W, H);
}

// A pavement yard split across its whole width by a wall (class wall, 0.45 m high: far above the
// robot's step, below the camera's lowest height) with one gap, kPassageGap wide, in the middle:
// the only way from start to goal. Its centre is the scene's passage (MovingObjectsOptions
// blocker_until puts a person there).
constexpr double kPassageGap = 1.2;         // [m]
constexpr double kPassageWallHeight = 0.45;  // [m]
constexpr double kPassageWallThickness = 0.3;  // [m]

void Passage(Builder& b, Scene* scene) {
  const double W = b.W, H = b.H;
  b.looks = OutdoorLooks(b);
  const Vec2 start(1.0, 0.5 * H), goal(W - 1.0, 0.5 * H);
  b.keep_out = {start, goal};
  PaintClasses(b, out::kPavement);
  FinishGround(b, false, 0.01, b.U(0.3, 0.4), b.U(0.3, 0.4), b.U(0.15, 0.3), {});
  const Material wall_m = MaterialOf(b, b.looks[out::kWall], Pattern::kPanels, 0.05);
  // Both segments reach 2 m beyond the world's edges: no way around through the apron.
  const double gap0 = 0.5 * (H - kPassageGap), gap1 = 0.5 * (H + kPassageGap), beyond = 2.0;
  AddBox(b, Vec2(0.5 * W, 0.5 * (gap0 - beyond)), kPassageWallThickness, gap0 + beyond, kPassageWallHeight, 0.0,
         out::kWall, wall_m, 0.05);
  AddBox(b, Vec2(0.5 * W, 0.5 * (gap1 + H + beyond)), kPassageWallThickness, H + beyond - gap1,
         kPassageWallHeight, 0.0, out::kWall, wall_m, 0.05);
  scene->start = {start.x(), start.y(), 0.0};
  scene->goal = {goal.x(), goal.y(), 0.0};
  // Lanes of the default sweep 0.7 m either side of the gap's centre, none through it.
  scene->planning_area = AreaAround({start, goal}, 2.0, W, H);
  scene->passage = Eigen::Vector2d(0.5 * W, 0.5 * H);
  scene->passage_width = kPassageGap;
  scene->passage_heading = 0.0;  // through the gap along +x
}

void Lab(Builder& b, Scene* scene) {
  const double W = b.W, H = b.H;
  std::vector<Look> l(5);
  l[ind::kFloor] = {b.Jitter(35, 8, 0.08, 0.03, 0.7, 0.06), 4, 0.2, 0.05, 0.04};
  l[ind::kGrass] = {b.Jitter(105, 8, 0.68, 0.08, 0.45, 0.06), 5, 0.08, 0.08, 0.1};
  l[ind::kAsphalt] = {b.Jitter(220, 20, 0.05, 0.03, 0.28, 0.04), 10, 0.3, 0.06, 0.12};
  l[ind::kWood] = {b.Jitter(30, 4, 0.5, 0.08, 0.62, 0.06), 3, 0.08, 0.06, 0.04};
  l[ind::kSandstone] = {b.Jitter(36, 4, 0.38, 0.06, 0.72, 0.06), 3, 0.1, 0.06, 0.08};
  b.looks = l;
  const Vec2 start(W * 0.08, H * 0.5), goal(W * 0.92, H * 0.5);
  auto rect = [&](uint8_t cls, double x0, double y0, double x1, double y1) {
    Region r;
    r.kind = Region::kRect;
    r.class_id = cls;
    r.centre = Vec2(0.5 * (x0 + x1) * W, 0.5 * (y0 + y1) * H);
    r.radii = Vec2(0.5 * (x1 - x0) * W, 0.5 * (y1 - y0) * H);
    b.regions.push_back(r);
  };
  rect(ind::kAsphalt, 0.1, b.U(0.68, 0.72), 0.9, b.U(0.9, 0.94));
  rect(ind::kGrass, b.U(0.2, 0.24), b.U(0.3, 0.34), b.U(0.42, 0.46), b.U(0.62, 0.66));
  rect(ind::kWood, 0.18, 0.05, b.U(0.45, 0.5), 0.24);
  rect(ind::kSandstone, 0.58, 0.06, b.U(0.82, 0.88), 0.26);
  // The rough-terrain mock-up (sand-rock), bumps up to ~10 cm.
  const double rx0 = W * b.U(0.64, 0.67), rx1 = W * b.U(0.79, 0.82), ry0 = H * 0.36, ry1 = H * 0.64;
  rect(ind::kSandstone, rx0 / W, ry0 / H, rx1 / W, ry1 / H);
  struct Rock { Vec2 c; double r, h; };
  std::vector<Rock> rocks;
  for (int k = 0; k < 14; ++k) rocks.push_back({Vec2(b.U(rx0, rx1), b.U(ry0, ry1)), b.U(0.04, 0.1), b.U(0.02, 0.09)});
  auto rough = [=](double x, double y) {
    if (x < rx0 || x > rx1 || y < ry0 || y > ry1) return 0.0;
    double h = 0.01;
    for (const Rock& r : rocks) {
      const double d2 = (Vec2(x, y) - r.c).squaredNorm();
      h = std::max(h, r.h * std::exp(-d2 / (2 * r.r * r.r)));
    }
    return h;
  };
  PaintClasses(b, ind::kFloor);
  FinishGround(b, true, 0.0, 0.3, 0.3, 0.0, rough);
  // The wooden box between start and goal.
  Material wood = MaterialOf(b, l[ind::kWood], Pattern::kWoodGrain, 0.03);
  AddBox(b, Vec2(W * b.U(0.5, 0.54), H * b.U(0.47, 0.53)), b.U(0.4, 0.5), b.U(0.6, 0.8), b.U(0.25, 0.35),
         b.U(-0.1, 0.1), ind::kWood, wood, 0.0);
  scene->start = {start.x(), start.y(), 0.0};
  scene->goal = {goal.x(), goal.y(), 0.0};
  scene->planning_area = Rect{0.0, 0.0, W, H};
}

// FNV-1a: a scene's stream of random numbers must not depend on the standard library.
uint64_t NameHash(const std::string& name) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ULL;
  return h;
}

}  // namespace

std::vector<std::string> SceneNames() { return {"campus", "park", "plaza", "lab", "passage"}; }

std::vector<std::string> LightingPresetNames() { return {"noon", "evening", "overcast", "wet", "autumn"}; }

Scene BuildScene(const WorldOptions& options) {
  const std::string& name = options.scene();
  const auto names = SceneNames();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    throw std::invalid_argument("unknown scene '" + name + "' (valid: campus, park, plaza, lab, passage)");
  }
  const bool indoor = name == "lab";
  const bool passage = name == "passage";
  const double W = options.size_x() > 0 ? options.size_x() : (indoor ? 4.0 : passage ? 8.0 : 20.0);
  const double H = options.size_y() > 0 ? options.size_y() : (indoor ? 3.0 : passage ? 6.0 : 20.0);
  const double min_size = indoor ? 1.5 : 6.0;
  if (W < min_size || H < min_size) {
    throw std::invalid_argument("scene '" + name + "' needs at least " + std::to_string(min_size) +
                                " m a side, got " + std::to_string(W) + " x " + std::to_string(H) + " m");
  }
  const double res = options.resolution();
  const int nx = static_cast<int>(std::lround(W / res)), ny = static_cast<int>(std::lround(H / res));
  const auto& catalogue = indoor ? classes::Catalogue::Indoor() : classes::Catalogue::Outdoor();
  Scene scene;
  scene.name = name;
  scene.catalogue = catalogue.name();
  scene.world = std::make_unique<World>(nx, ny, res, catalogue.Names());
  scene.lane_spacing = indoor ? 0.9 : 1.5;
  Builder b{*scene.world, std::mt19937_64(Hash(options.seed(), NameHash(name))),
            Hash(options.seed(), 0x51), nx * res, ny * res, {}, {}, {}, {}};
  const std::string& preset = options.lighting().preset();
  const auto presets = LightingPresetNames();
  if (std::find(presets.begin(), presets.end(), preset) == presets.end()) {
    throw std::invalid_argument("unknown lighting preset '" + preset +
                                "' (valid: noon, evening, overcast, wet, autumn)");
  }
  const LightingOptions& lo = options.lighting();
  const bool overrides = lo.sun_elevation_deg() >= 0 || lo.sun_azimuth_deg() >= 0 || lo.sun_intensity() >= 0 ||
                         lo.ambient_intensity() >= 0 || lo.wetness() >= 0 || lo.autumn() >= 0;
  if (indoor && (preset != "noon" || overrides)) {
    throw std::invalid_argument("lighting options apply to outdoor scenes only (scene '" + name + "' has lamps)");
  }
  if (name == "campus") Campus(b, &scene);
  else if (name == "park") Park(b, &scene);
  else if (name == "plaza") Plaza(b, &scene);
  else if (passage) Passage(b, &scene);
  else Lab(b, &scene);
  for (uint8_t c = 0; c < catalogue.size(); ++c) {
    const bool textured = indoor ? (c == ind::kGrass || c == ind::kAsphalt || c == ind::kSandstone)
                                 : (c == out::kGrass || c == out::kLeaves || c == out::kAsphalt);
    scene.world->set_fine_texture(c, textured ? 0.16f : 0.05f);
  }
  scene.world->set_apron_colour(indoor ? Eigen::Vector3f(0.45f, 0.45f, 0.47f) : Eigen::Vector3f(0.33f, 0.3f, 0.24f));
  if (indoor) {
    Lighting L;
    const double az = b.U(0, 2 * kPi), el = b.U(70, 85) * kPi / 180;
    L.sun_direction = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    L.sun = b.U(0.3, 0.45);
    L.ambient = b.U(0.6, 0.7);
    L.tint = Eigen::Vector3f(1.05f, 1.0f, static_cast<float>(b.U(0.88, 0.95)));
    L.sky_colour = Eigen::Vector3f(0.35f, 0.33f, 0.3f);  // the lab's far walls
    L.infrared = 0.0;                                     // lamps, no sunlight
    scene.world->set_lighting(L);
  } else {
    Lighting L = OutdoorLighting(b);
    ApplyLightingOptions(options.lighting(), options.seed(), *scene.world, &L);
    scene.world->set_lighting(L);
  }
  scene.world->Finalize();
  return scene;
}

}  // namespace sim
}  // namespace terrain
