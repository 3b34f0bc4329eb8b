#include "terrain/rrt/terrain_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/distance.h>

namespace terrain {
namespace rrt {

namespace {
constexpr float kNegInf = -std::numeric_limits<float>::infinity();
}  // namespace

// FCL meshes of square tiles of the window, built on first use (most clearance checks are
// settled by the height pre-checks, so most tiles are never built). Tile (tx, ty) holds the
// triangles of the 2 x 2 centre blocks whose lower-left cell is in the tile, so the tiles
// together hold every triangle exactly once.
struct TerrainModel::Mesh {
  static constexpr int kTile = 24;  // [cells]
  int tiles_x = 0, tiles_y = 0;
  std::vector<std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>>> tiles;
  std::vector<uint8_t> built;
  size_t triangles = 0;
};

TerrainModel::TerrainModel(const grid::ElevationGrid& grid, double min_x, double min_y,
                           double max_x, double max_y, double foot_radius, double edge_radius,
                           bool with_labels)
    : foot_radius_(foot_radius), edge_radius_(edge_radius), mesh_(std::make_unique<Mesh>()) {
  if (!(max_x > min_x) || !(max_y > min_y)) {
    throw std::invalid_argument("TerrainModel: empty window");
  }
  {
    const grid::ElevationGrid::View view = grid.Read();
    raster_ = view.ExtractFine(min_x, min_y, max_x, max_y);
  }
  if (!with_labels) raster_.labels.clear();
  const size_t cells = static_cast<size_t>(raster_.size_x) * raster_.size_y;
  foot_cache_.resize(cells);
  foot_cached_.assign(cells, 0);
  BuildMaxPyramid();
  mesh_->tiles_x = (size_x() + Mesh::kTile - 1) / Mesh::kTile;
  mesh_->tiles_y = (size_y() + Mesh::kTile - 1) / Mesh::kTile;
  mesh_->tiles.resize(static_cast<size_t>(mesh_->tiles_x) * mesh_->tiles_y);
  mesh_->built.assign(mesh_->tiles.size(), 0);
}

const fcl::BVHModel<fcl::OBBRSSd>* TerrainModel::Tile(int tx, int ty) const {
  const size_t index = static_cast<size_t>(ty) * mesh_->tiles_x + tx;
  if (mesh_->built[index]) return mesh_->tiles[index].get();
  mesh_->built[index] = 1;
  const int c0 = tx * Mesh::kTile, r0 = ty * Mesh::kTile;
  const int c1 = std::min(c0 + Mesh::kTile, size_x() - 1), r1 = std::min(r0 + Mesh::kTile, size_y() - 1);
  const int w = c1 - c0 + 1;
  std::vector<int> vertex_of(static_cast<size_t>(w) * (r1 - r0 + 1), -1);
  std::vector<fcl::Vector3d> vertices;
  std::vector<fcl::Triangle> triangles;
  for (int row = r0; row <= r1; ++row) {
    for (int col = c0; col <= c1; ++col) {
      const float h = HeightAt(col, row);
      if (std::isnan(h)) continue;
      vertex_of[static_cast<size_t>(row - r0) * w + (col - c0)] = static_cast<int>(vertices.size());
      vertices.emplace_back(CellCentreX(col), CellCentreY(row), h);
    }
  }
  auto v = [&](int col, int row) { return vertex_of[static_cast<size_t>(row - r0) * w + (col - c0)]; };
  for (int row = r0; row < r1; ++row) {
    for (int col = c0; col < c1; ++col) {
      const int a = v(col, row), b = v(col + 1, row), c = v(col + 1, row + 1), d = v(col, row + 1);
      const int known = (a >= 0) + (b >= 0) + (c >= 0) + (d >= 0);
      if (known == 4) {
        triangles.emplace_back(a, b, c);
        triangles.emplace_back(a, c, d);
      } else if (known == 3) {
        int t[3], k = 0;
        for (int x : {a, b, c, d}) if (x >= 0) t[k++] = x;
        triangles.emplace_back(t[0], t[1], t[2]);
      }
    }
  }
  if (triangles.empty()) return nullptr;
  auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  model->beginModel(static_cast<int>(triangles.size()), static_cast<int>(vertices.size()));
  model->addSubModel(vertices, triangles);
  model->endModel();
  mesh_->triangles += triangles.size();
  mesh_->tiles[index] = model;
  return model.get();
}

template <typename Fn>
double TerrainModel::ForTiles(double x0, double y0, double x1, double y1, Fn&& fn) const {
  const double pad = kQueryRange;
  const double r = raster_.resolution * Mesh::kTile;
  const int tx0 = std::max(0, static_cast<int>(std::floor((x0 - pad - raster_.origin_x - raster_.resolution) / r)));
  const int ty0 = std::max(0, static_cast<int>(std::floor((y0 - pad - raster_.origin_y - raster_.resolution) / r)));
  const int tx1 = std::min(mesh_->tiles_x - 1, static_cast<int>(std::floor((x1 + pad - raster_.origin_x) / r)));
  const int ty1 = std::min(mesh_->tiles_y - 1, static_cast<int>(std::floor((y1 + pad - raster_.origin_y) / r)));
  double best = std::numeric_limits<double>::infinity();
  for (int ty = ty0; ty <= ty1; ++ty) {
    for (int tx = tx0; tx <= tx1; ++tx) {
      if (const auto* model = Tile(tx, ty)) best = std::min(best, fn(model));
    }
  }
  return best;
}

TerrainModel::~TerrainModel() = default;

size_t TerrainModel::triangle_count() const { return mesh_->triangles; }

void TerrainModel::BuildMaxPyramid() {
  blocks_x_ = (size_x() + block_ - 1) / block_;
  blocks_y_ = (size_y() + block_ - 1) / block_;
  block_max_.assign(static_cast<size_t>(blocks_x_) * blocks_y_, kNegInf);
  for (int row = 0; row < size_y(); ++row) {
    for (int col = 0; col < size_x(); ++col) {
      const float h = HeightAt(col, row);
      if (std::isnan(h)) continue;
      float& m = block_max_[static_cast<size_t>(row / block_) * blocks_x_ + col / block_];
      m = std::max(m, h);
    }
  }
}

bool TerrainModel::CellOf(double x, double y, int* col, int* row) const {
  const double fx = std::floor((x - raster_.origin_x) / raster_.resolution);
  const double fy = std::floor((y - raster_.origin_y) / raster_.resolution);
  if (!(fx >= 0 && fy >= 0 && fx < size_x() && fy < size_y())) return false;
  *col = static_cast<int>(fx);
  *row = static_cast<int>(fy);
  return true;
}

float TerrainModel::Height(double x, double y) const {
  int col, row;
  if (!CellOf(x, y, &col, &row)) return kNaN;
  return HeightAt(col, row);
}

uint8_t TerrainModel::Label(double x, double y) const {
  int col, row;
  if (!CellOf(x, y, &col, &row) || raster_.labels.empty()) return grid::kUnknownLabel;
  return raster_.labels[raster_.Index(static_cast<uint32_t>(col), static_cast<uint32_t>(row))];
}

float TerrainModel::MaxHeightInBox(double x0, double y0, double x1, double y1) const {
  const double r = raster_.resolution;
  int c0 = static_cast<int>(std::floor((x0 - raster_.origin_x) / r));
  int r0 = static_cast<int>(std::floor((y0 - raster_.origin_y) / r));
  int c1 = static_cast<int>(std::floor((x1 - raster_.origin_x) / r));
  int r1 = static_cast<int>(std::floor((y1 - raster_.origin_y) / r));
  c0 = std::max(c0, 0);
  r0 = std::max(r0, 0);
  c1 = std::min(c1, size_x() - 1);
  r1 = std::min(r1, size_y() - 1);
  float m = kNegInf;
  if (c0 > c1 || r0 > r1) return m;
  // Whole blocks inside the box from the block maxima, the fringe cell by cell.
  for (int row = r0; row <= r1;) {
    const int brow = row / block_;
    const int row_end = std::min(r1, (brow + 1) * block_ - 1);
    const bool full_rows = row == brow * block_ && row_end == (brow + 1) * block_ - 1;
    for (int col = c0; col <= c1;) {
      const int bcol = col / block_;
      const int col_end = std::min(c1, (bcol + 1) * block_ - 1);
      if (full_rows && col == bcol * block_ && col_end == (bcol + 1) * block_ - 1) {
        m = std::max(m, block_max_[static_cast<size_t>(brow) * blocks_x_ + bcol]);
      } else {
        for (int rr = row; rr <= row_end; ++rr) {
          for (int cc = col; cc <= col_end; ++cc) {
            const float h = HeightAt(cc, rr);
            if (h > m) m = h;  // false for NaN
          }
        }
      }
      col = col_end + 1;
    }
    row = row_end + 1;
  }
  return m;
}

const FootFeatures& TerrainModel::Foot(int col, int row) const {
  const size_t index = static_cast<size_t>(row) * raster_.size_x + static_cast<size_t>(col);
  if (!foot_cached_[index]) {
    foot_cache_[index] = ComputeFoot(col, row);
    foot_cached_[index] = 1;
    ++stats_.foot_features_computed;
  }
  return foot_cache_[index];
}

FootFeatures TerrainModel::ComputeFoot(int col, int row) const {
  FootFeatures f;
  const double r = raster_.resolution;
  const float hc = HeightAt(col, row);
  if (std::isnan(hc)) return f;
  if (!raster_.labels.empty()) {
    f.label = raster_.labels[raster_.Index(static_cast<uint32_t>(col), static_cast<uint32_t>(row))];
  }
  const int disc = static_cast<int>(std::ceil(foot_radius_ / r));
  const int ring = std::max(disc, static_cast<int>(std::ceil(edge_radius_ / r)));
  double hmin = hc, hmax = hc, centre = hc + foot_radius_;
  // Plane fit z = a dx + b dy + c over the disc (normal equations).
  double sxx = 0, sxy = 0, syy = 0, sx = 0, sy = 0, sz = 0, sxz = 0, syz = 0, n = 0;
  double edge = 0;
  for (int dr = -ring; dr <= ring; ++dr) {
    for (int dc = -ring; dc <= ring; ++dc) {
      const double dx = dc * r, dy = dr * r;
      const double d2 = dx * dx + dy * dy;
      const bool in_disc = d2 <= (foot_radius_ + 1e-9) * (foot_radius_ + 1e-9) ||
                           (dc == 0 && dr == 0);
      const bool in_ring = d2 <= (edge_radius_ + 1e-9) * (edge_radius_ + 1e-9);
      if (!in_disc && !in_ring) continue;
      const float h = HeightAt(col + dc, row + dr);
      if (in_disc) {
        if (std::isnan(h)) return f;  // unknown under the foot: rejected
        hmin = std::min<double>(hmin, h);
        hmax = std::max<double>(hmax, h);
        centre = std::max(centre, h + std::sqrt(std::max(0.0, foot_radius_ * foot_radius_ - d2)));
        sxx += dx * dx; sxy += dx * dy; syy += dy * dy; sx += dx; sy += dy; sz += h;
        sxz += dx * h; syz += dy * h; n += 1;
      } else {
        edge = std::max(edge, std::isnan(h) ? 0.1 : std::abs(static_cast<double>(h) - hc));
      }
    }
  }
  double slope = 0;
  if (n >= 3) {
    Eigen::Matrix3d A;
    A << sxx, sxy, sx, sxy, syy, sy, sx, sy, n;
    const Eigen::Vector3d b(sxz, syz, sz);
    const Eigen::Vector3d p = A.ldlt().solve(b);
    if (p.allFinite()) slope = std::atan(std::hypot(p.x(), p.y()));
  }
  f.valid = true;
  f.centre_z = static_cast<float>(centre);
  f.roughness = static_cast<float>(hmax - hmin);
  f.slope = static_cast<float>(slope);
  f.edge = static_cast<float>(edge);
  return f;
}

double TerrainModel::BoxDistance(const Eigen::Isometry3d& pose, const Eigen::Vector3d& size) const {
  ++stats_.fcl_box_queries;
  const fcl::Boxd box(size.x(), size.y(), size.z());
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = pose.linear();
  tf.translation() = pose.translation();
  const double reach = 0.5 * size.norm();
  const Eigen::Vector3d c = pose.translation();
  return ForTiles(c.x() - reach, c.y() - reach, c.x() + reach, c.y() + reach,
                  [&](const fcl::BVHModel<fcl::OBBRSSd>* model) {
                    fcl::DistanceRequestd request(false);
                    fcl::DistanceResultd result;
                    fcl::distance(model, fcl::Transform3d::Identity(), &box, tf, request, result);
                    return result.min_distance;
                  });
}

double TerrainModel::CapsuleDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                     double radius) const {
  ++stats_.fcl_capsule_queries;
  const Eigen::Vector3d axis = b - a;
  const double length = axis.norm();
  const fcl::Capsuled capsule(radius, length);
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  if (length > 1e-9) {
    tf.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / length)
                      .toRotationMatrix();
  }
  tf.translation() = 0.5 * (a + b);
  return ForTiles(std::min(a.x(), b.x()) - radius, std::min(a.y(), b.y()) - radius,
                  std::max(a.x(), b.x()) + radius, std::max(a.y(), b.y()) + radius,
                  [&](const fcl::BVHModel<fcl::OBBRSSd>* model) {
                    fcl::DistanceRequestd request(false);
                    fcl::DistanceResultd result;
                    fcl::distance(model, fcl::Transform3d::Identity(), &capsule, tf, request, result);
                    return result.min_distance;
                  });
}

}  // namespace rrt
}  // namespace terrain
