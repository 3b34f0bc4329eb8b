#pragma once
// Plain data types of the elevation grid model. TileRaster mirrors the wire type GridTile of
// idl/terrain_grid.idl field by field (without the header); the plane and the voxel columns
// it rasterises are the shared domain types of common/map_types. No DDS code here.
//
// Indices: fine cell (ix, iy) covers [ix * r, (ix + 1) * r) x [iy * r, (iy + 1) * r) [m] with
// r the resolution, i.e. fine cell indices are the octree's fine voxel indices (OctoMap key
// minus 32768). Tile (tx, ty) holds the cells [tx * T, (tx + 1) * T) x [ty * T, (ty + 1) * T),
// T the tile size; coarse cell (cx, cy) holds [cx * f, (cx + 1) * f) x ..., f the coarse
// factor. All divisions are floor divisions (negative indices work).
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "terrain/map_types/plane.h"
#include "terrain/map_types/voxel_columns.h"

namespace terrain {
namespace grid {

constexpr uint8_t kUnknownLabel = 255;
// Largest catalogue the coarse cells hold probabilities for.
constexpr int kMaxClasses = 16;
constexpr float kUnknownHeight = std::numeric_limits<float>::quiet_NaN();

struct CellIndex {
  int32_t x = 0;
  int32_t y = 0;
  bool operator==(const CellIndex& o) const { return x == o.x && y == o.y; }
  bool operator!=(const CellIndex& o) const { return !(*this == o); }
};

struct TileIndex {
  int32_t x = 0;
  int32_t y = 0;
  bool operator==(const TileIndex& o) const { return x == o.x && y == o.y; }
  bool operator!=(const TileIndex& o) const { return !(*this == o); }
  bool operator<(const TileIndex& o) const { return x != o.x ? x < o.x : y < o.y; }
};

struct CoarseIndex {
  int32_t x = 0;
  int32_t y = 0;
  bool operator==(const CoarseIndex& o) const { return x == o.x && y == o.y; }
};

struct TileIndexHash {
  size_t operator()(const TileIndex& k) const {
    uint64_t h = (static_cast<uint64_t>(static_cast<uint32_t>(k.x)) << 32) |
                 static_cast<uint32_t>(k.y);
    h *= 0x9E3779B97F4A7C15ull;
    return static_cast<size_t>(h ^ (h >> 31));
  }
};

using Plane = map_types::Plane;

// Height of the local ground below (x, y): (x [m], y [m]) -> z [m].
using GroundHeightFn = std::function<double(double, double)>;

// Occupied fine voxels of one region per (x, y) column; resolution must equal the grid's.
using VoxelColumns = map_types::VoxelColumns;

// One tile of the fine grid (IDL terrain::msg::grid::GridTile without header). Named apart from
// the IDL types (TileRaster / TileIndex vs GridTile / TileKey): a program links both, and
// classes of one fully qualified name in both would break the one-definition rule.
struct TileRaster {
  TileIndex key;
  uint64_t version = 0;     // increases with every change of the tile
  double resolution = 0.0;  // [m]
  double origin_x = 0.0;    // lower-left corner of the tile [m] (= key.x * size_x * resolution)
  double origin_y = 0.0;    // [m]
  uint32_t size_x = 0;      // cells along x (= tile size)
  uint32_t size_y = 0;      // cells along y (= tile size)
  std::vector<float> heights;   // row-major from the origin (row = y index), NaN = unknown [m]
  std::vector<uint8_t> labels;  // class id per cell, 255 = unknown
  std::string catalogue;        // "outdoor" or "indoor"
};

enum class TileApplyStatus {
  kApplied = 0,  // newer than what the grid held (or a new tile): stored
  kDuplicate,    // same version as stored: ignored (idempotent)
  kStale,        // older than stored: ignored
  kInvalid,      // malformed (sizes, resolution, origin, catalogue, labels): ignored
};
const char* TileApplyStatusName(TileApplyStatus status);

struct TileApplyResult {
  TileApplyStatus status = TileApplyStatus::kInvalid;
  std::string message;       // why, for kInvalid / kStale
  size_t cells_changed = 0;  // cells whose height or label differs from before
};

struct ColumnUpdateStats {
  size_t columns = 0;             // columns in the batch
  size_t cells_known = 0;         // columns that gave a height
  size_t cells_unknown = 0;       // columns without voxels or with all voxels above the robot
  size_t cells_changed = 0;       // cells whose height or label changed
  size_t voxels_above_robot = 0;  // voxels ignored by the max-robot-height rule
  size_t unknown_class_labels = 0;  // top voxels whose label is outside the catalogue
  size_t tiles_touched = 0;       // tiles whose version was incremented
};

// A coarse virtual cell (paper: 9 cm = 6 x 6 fine cells).
struct CoarseCell {
  float max_height = kUnknownHeight;  // max of the known fine heights [m], NaN if none
  uint16_t cell_count = 0;       // fine cells in the coarse cell (coarse_factor^2)
  uint16_t known_count = 0;      // fine cells with a known height
  uint16_t labelled_count = 0;   // known fine cells with a label of the catalogue
  uint8_t class_count = 0;       // size of the catalogue
  uint8_t majority_label = kUnknownLabel;  // most frequent label (lowest id on ties), 255 if none
  // Eq. 4 by voting: P(c) = (labelled fine cells with label c) / labelled_count. The
  // denominator is the number of LABELLED cells, so the probabilities sum to 1
  // whenever labelled_count > 0 and are all 0 otherwise. The paper divides by all cells
  // (i_max * j_max): see PaperProbability.
  std::array<float, kMaxClasses> probabilities{};

  bool known() const { return known_count > 0; }
  float known_fraction() const { return cell_count ? float(known_count) / cell_count : 0.f; }
  float labelled_fraction() const { return cell_count ? float(labelled_count) / cell_count : 0.f; }
  // Eq. 4 with the paper's denominator i_max * j_max (all fine cells of the coarse cell).
  float PaperProbability(int c) const { return probabilities[c] * labelled_fraction(); }
};

// A rectangle on the map: a robot body footprint or a patch. Cells whose centres lie
// inside (boundary included) belong to it.
struct Footprint {
  double x = 0.0;       // centre [m]
  double y = 0.0;       // centre [m]
  double yaw = 0.0;     // [rad], rotation of the length axis from the map x axis (CCW)
  double length = 0.0;  // extent along the rotated x axis [m]
  double width = 0.0;   // extent along the rotated y axis [m]
};

struct FootprintHeight {
  float max_height = kUnknownHeight;  // [m], NaN if no known cell under the footprint
  int known_cells = 0;
  int total_cells = 0;  // cells whose centres are inside the footprint
  float known_fraction() const { return total_cells ? float(known_cells) / total_cells : 0.f; }
};

// Spherical variance omega = 1 - |sum n_i| / N over the N unit normals of the surface
// triangles of a patch: two triangles per 2 x 2 block of fine cell centres whose four cells
// are inside the patch and known. Every triangle counts once (all have the same horizontal
// area); omega in [0, 1]: 0 for a plane of any tilt, growing with roughness.
struct SphericalVarianceResult {
  double omega = std::numeric_limits<double>::quiet_NaN();  // NaN when N = 0
  int triangle_count = 0;     // N
  int possible_triangles = 0; // 2 x the 2 x 2 blocks inside the patch, known or not
  bool valid() const { return triangle_count > 0; }
  double coverage() const {
    return possible_triangles ? double(triangle_count) / possible_triangles : 0.0;
  }
};

// A rectangular window of the grid at one level. Row-major from the origin with row = y
// index (the wire layout of TileRaster / GridQueryReply; NOT the picture order of the raster
// exchange format, which has row 0 at the largest y).
struct RegionRaster {
  bool coarse = false;
  double resolution = 0.0;  // [m]
  double origin_x = 0.0;    // lower-left corner of the lower-left cell [m]
  double origin_y = 0.0;    // [m]
  uint32_t size_x = 0;
  uint32_t size_y = 0;
  // Fine: cell heights; coarse: max heights; spherical-variance maps: omega. NaN = unknown.
  std::vector<float> heights;
  // Fine: labels; coarse: majority labels. 255 = unknown.
  std::vector<uint8_t> labels;
  uint32_t class_count = 0;                // coarse: probabilities per cell
  std::vector<float> class_probabilities;  // coarse: size_x * size_y * class_count (eq. 4)
  std::vector<float> known_fraction;       // coarse (ExtractCoarse): known fine cells / all
  size_t Index(uint32_t col, uint32_t row) const { return size_t(row) * size_x + col; }
};

}  // namespace grid
}  // namespace terrain
