#pragma once
// A local snapshot of the fine elevation grid for one planning run: a contiguous height and
// label window (ElevationGrid::View::ExtractFine), fast height / max-height lookups, cached
// foothold features per cell, and an FCL triangle mesh (BVHModel<OBBRSS>) of the window for
// clearance queries (DESIGN.md: no FCL octree).
//
// Mesh: one vertex per known cell at its centre (x_c, y_c, h); two triangles per 2 x 2 block
// of cell centres whose four cells are known, one for blocks with three. Unknown cells carry
// no geometry (feet are never placed on them; see FootFeatures). The mesh is split into square
// tiles built on first use and reused by every later query of the run.
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "terrain/elevation_grid/elevation_grid.h"

namespace fcl {
template <typename BV> class BVHModel;
template <typename S> class OBBRSS;
}  // namespace fcl

namespace terrain {
namespace rrt {

// Foothold features of one cell (the foot centred on the cell centre).
struct FootFeatures {
  bool valid = false;     // every cell under the foot disc known and inside the window
  float centre_z = 0;     // z of the foot sphere centre resting on the cells [m]
  float roughness = 0;    // max - min height under the foot disc [m]
  float slope = 0;        // inclination of the plane fitted to the disc [rad]
  float edge = 0;         // largest |height - cell height| in the edge ring [m] (unknown: 0.1)
  uint8_t label = grid::kUnknownLabel;
};

struct TerrainQueryStats {
  uint64_t fcl_box_queries = 0;
  uint64_t fcl_capsule_queries = 0;
  uint64_t prechecks_passed = 0;
  uint64_t foot_features_computed = 0;
};

class TerrainModel {
 public:
  // Window [min_x, max_x) x [min_y, max_y) [m] of the grid. foot_radius, edge_radius [m] for
  // FootFeatures. Without `with_labels` the model holds no class labels (Label() and
  // FootFeatures::label are unknown everywhere): geometry-only planning (method B) cannot read
  // a class. Throws std::invalid_argument for an empty window.
  TerrainModel(const grid::ElevationGrid& grid, double min_x, double min_y, double max_x,
               double max_y, double foot_radius, double edge_radius, bool with_labels = true);
  ~TerrainModel();
  TerrainModel(const TerrainModel&) = delete;
  TerrainModel& operator=(const TerrainModel&) = delete;

  double resolution() const { return raster_.resolution; }  // [m]
  double min_x() const { return raster_.origin_x; }          // [m]
  double min_y() const { return raster_.origin_y; }          // [m]
  double max_x() const { return raster_.origin_x + raster_.size_x * raster_.resolution; }
  double max_y() const { return raster_.origin_y + raster_.size_y * raster_.resolution; }
  int size_x() const { return static_cast<int>(raster_.size_x); }
  int size_y() const { return static_cast<int>(raster_.size_y); }

  // Cell of (x, y) [m]; false outside the window.
  bool CellOf(double x, double y, int* col, int* row) const;
  double CellCentreX(int col) const { return raster_.origin_x + (col + 0.5) * raster_.resolution; }
  double CellCentreY(int row) const { return raster_.origin_y + (row + 0.5) * raster_.resolution; }
  // NaN outside the window or unknown [m].
  float HeightAt(int col, int row) const {
    if (col < 0 || row < 0 || col >= size_x() || row >= size_y()) return kNaN;
    return raster_.heights[static_cast<size_t>(row) * raster_.size_x + static_cast<size_t>(col)];
  }
  float Height(double x, double y) const;
  uint8_t Label(double x, double y) const;
  // Max known height of the cells intersecting the box [m]; -inf if none is known.
  float MaxHeightInBox(double x0, double y0, double x1, double y1) const;

  // Cached per cell (computed on first use). col/row must be inside the window.
  const FootFeatures& Foot(int col, int row) const;

  // Distances from the mesh [m] (<= 0 in contact). Box: full extents `size` [m] centred at
  // `pose`. Capsule: segment a-b [m] swept by `radius` [m]. Only mesh tiles within
  // kQueryRange of the shape are consulted: farther terrain gives a larger value or +inf.
  static constexpr double kQueryRange = 0.1;  // [m]
  double BoxDistance(const Eigen::Isometry3d& pose, const Eigen::Vector3d& size) const;
  double CapsuleDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) const;
  size_t triangle_count() const;  // triangles of the tiles built so far

  TerrainQueryStats& stats() const { return stats_; }

 private:
  struct Mesh;
  static constexpr float kNaN = grid::kUnknownHeight;
  FootFeatures ComputeFoot(int col, int row) const;
  const fcl::BVHModel<fcl::OBBRSS<double>>* Tile(int tx, int ty) const;
  template <typename Fn>
  double ForTiles(double x0, double y0, double x1, double y1, Fn&& fn) const;
  void BuildMaxPyramid();

  grid::RegionRaster raster_;
  double foot_radius_;  // [m]
  double edge_radius_;  // [m]
  // Max of 4 x 4 blocks of cells (NaN-free, -inf for unknown), for fast MaxHeightInBox.
  int block_ = 4;
  int blocks_x_ = 0, blocks_y_ = 0;
  std::vector<float> block_max_;
  mutable std::vector<FootFeatures> foot_cache_;
  mutable std::vector<uint8_t> foot_cached_;
  std::unique_ptr<Mesh> mesh_;
  mutable TerrainQueryStats stats_;
};

}  // namespace rrt
}  // namespace terrain
