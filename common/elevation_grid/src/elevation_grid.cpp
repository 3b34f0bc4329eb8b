#include "terrain/elevation_grid/elevation_grid.h"

#include "terrain/core/hash.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace terrain {
namespace grid {
namespace {

using map_types::FloorDiv;

inline uint64_t CoarseKey(int32_t cx, int32_t cy) {
  return (static_cast<uint64_t>(static_cast<uint32_t>(cx)) << 32) | static_cast<uint32_t>(cy);
}

inline bool SameHeight(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

bool ResolutionMatches(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(a, b); }

void Require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}

constexpr double kMaxRegionCells = 1e8;

}  // namespace

const char* TileApplyStatusName(TileApplyStatus status) {
  switch (status) {
    case TileApplyStatus::kApplied: return "applied";
    case TileApplyStatus::kDuplicate: return "duplicate";
    case TileApplyStatus::kStale: return "stale";
    case TileApplyStatus::kInvalid: return "invalid";
  }
  return "?";
}

GroundHeightFn PlaneGround(const Plane& plane) {
  const Eigen::Vector3d n = plane.normal;
  const double norm = n.norm();
  Require(n.allFinite() && std::isfinite(plane.offset) && norm > 0.0,
          "ground plane: normal and offset must be finite and the normal non-zero");
  Require(n.z() / norm > 0.1, "ground plane: normal (" + std::to_string(n.x()) + ", " +
                                  std::to_string(n.y()) + ", " + std::to_string(n.z()) +
                                  ") does not point up");
  const double nx = n.x() / norm, ny = n.y() / norm, nz = n.z() / norm, d = plane.offset / norm;
  return [nx, ny, nz, d](double x, double y) { return (d - nx * x - ny * y) / nz; };
}

// ---------------------------------------------------------------------------------------
// Construction and index maths

ElevationGrid::ElevationGrid(const ElevationGridOptions& options)
    : options_(options),
      resolution_(options.resolution()),
      tile_size_(options.tile_size()),
      coarse_factor_(options.coarse_factor()),
      max_robot_height_(options.max_robot_height()),
      catalogue_(nullptr) {
  Require(std::isfinite(resolution_) && resolution_ > 0.0,
          "elevation grid: 'resolution' must be positive, got " + std::to_string(resolution_));
  Require(tile_size_ >= 4 && tile_size_ <= 1024,
          "elevation grid: 'tile_size' must be in [4, 1024], got " + std::to_string(tile_size_));
  Require(coarse_factor_ >= 1 && coarse_factor_ <= 64,
          "elevation grid: 'coarse_factor' must be in [1, 64], got " +
              std::to_string(coarse_factor_));
  Require(std::isfinite(max_robot_height_) && max_robot_height_ > 0.0,
          "elevation grid: 'max_robot_height' must be positive, got " +
              std::to_string(max_robot_height_));
  Require(options.max_cached_coarse_cells() >= 1,
          "elevation grid: 'max_cached_coarse_cells' must be at least 1");
  catalogue_ = &classes::Catalogue::ByName(options.catalogue());  // throws invalid_argument
  Require(catalogue_->size() <= static_cast<size_t>(kMaxClasses),
          "elevation grid: catalogue '" + options.catalogue() + "' has more than " +
              std::to_string(kMaxClasses) + " classes");
}

CellIndex ElevationGrid::CellOf(double x, double y) const {
  return CellIndex{static_cast<int32_t>(std::floor(x / resolution_)),
                   static_cast<int32_t>(std::floor(y / resolution_))};
}

TileIndex ElevationGrid::TileOf(const CellIndex& c) const {
  return TileIndex{FloorDiv(c.x, tile_size_), FloorDiv(c.y, tile_size_)};
}

CoarseIndex ElevationGrid::CoarseOf(const CellIndex& c) const {
  return CoarseIndex{FloorDiv(c.x, coarse_factor_), FloorDiv(c.y, coarse_factor_)};
}

uint8_t ElevationGrid::SanitiseLabel(uint8_t label) const {
  return (label == kUnknownLabel || catalogue_->Contains(label)) ? label : kUnknownLabel;
}

// ---------------------------------------------------------------------------------------
// Internal access (mutex_ held)

const ElevationGrid::Tile* ElevationGrid::FindTile(const TileIndex& key) const {
  const auto it = tiles_.find(key);
  return it == tiles_.end() ? nullptr : &it->second;
}

float ElevationGrid::HeightLocked(const CellIndex& c) const {
  const TileIndex k = TileOf(c);
  const Tile* t = FindTile(k);
  if (!t) return kUnknownHeight;
  return t->heights[static_cast<size_t>(c.y - k.y * tile_size_) * tile_size_ +
                    (c.x - k.x * tile_size_)];
}

uint8_t ElevationGrid::LabelLocked(const CellIndex& c) const {
  const TileIndex k = TileOf(c);
  const Tile* t = FindTile(k);
  if (!t) return kUnknownLabel;
  return t->labels[static_cast<size_t>(c.y - k.y * tile_size_) * tile_size_ +
                   (c.x - k.x * tile_size_)];
}

namespace {

// Calls fn(ix, iy, height, label) for every cell of [ix0, ix1] x [iy0, iy1] (inclusive),
// tile by tile; cells of missing tiles are reported unknown.
template <typename FindFn, typename Fn>
void ForEachCell(int32_t ix0, int32_t iy0, int32_t ix1, int32_t iy1, int32_t tile_size,
                 const FindFn& find, const Fn& fn) {
  if (ix1 < ix0 || iy1 < iy0) return;
  const int32_t tx0 = FloorDiv(ix0, tile_size), tx1 = FloorDiv(ix1, tile_size);
  const int32_t ty0 = FloorDiv(iy0, tile_size), ty1 = FloorDiv(iy1, tile_size);
  for (int32_t ty = ty0; ty <= ty1; ++ty) {
    const int32_t cy0 = std::max(iy0, ty * tile_size), cy1 = std::min(iy1, ty * tile_size + tile_size - 1);
    for (int32_t tx = tx0; tx <= tx1; ++tx) {
      const int32_t cx0 = std::max(ix0, tx * tile_size), cx1 = std::min(ix1, tx * tile_size + tile_size - 1);
      const auto* tile = find(TileIndex{tx, ty});
      for (int32_t iy = cy0; iy <= cy1; ++iy) {
        if (!tile) {
          for (int32_t ix = cx0; ix <= cx1; ++ix) fn(ix, iy, kUnknownHeight, kUnknownLabel);
          continue;
        }
        const size_t row = static_cast<size_t>(iy - ty * tile_size) * tile_size;
        const float* h = tile->heights.data() + row;
        const uint8_t* l = tile->labels.data() + row;
        for (int32_t ix = cx0; ix <= cx1; ++ix) {
          const int32_t lx = ix - tx * tile_size;
          fn(ix, iy, h[lx], l[lx]);
        }
      }
    }
  }
}

// Cell index range [i0, i1] whose centres (i + 0.5) * r lie in [lo, hi].
inline void CentreRange(double lo, double hi, double r, int32_t* i0, int32_t* i1) {
  *i0 = static_cast<int32_t>(std::ceil(lo / r - 0.5 - 1e-9));
  *i1 = static_cast<int32_t>(std::floor(hi / r - 0.5 + 1e-9));
}

struct FootprintTest {
  double x, y, c, s, hl, hw;
  explicit FootprintTest(const Footprint& f)
      : x(f.x), y(f.y), c(std::cos(f.yaw)), s(std::sin(f.yaw)), hl(0.5 * f.length + 1e-9),
        hw(0.5 * f.width + 1e-9) {}
  bool Inside(double px, double py) const {
    const double dx = px - x, dy = py - y;
    const double u = c * dx + s * dy, v = -s * dx + c * dy;
    return std::abs(u) <= hl && std::abs(v) <= hw;
  }
  double ExtentX() const { return std::abs(c) * hl + std::abs(s) * hw; }
  double ExtentY() const { return std::abs(s) * hl + std::abs(c) * hw; }
};

void CheckFootprint(const Footprint& f) {
  Require(std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.yaw) &&
              std::isfinite(f.length) && std::isfinite(f.width) && f.length >= 0.0 &&
              f.width >= 0.0,
          "footprint: centre, yaw and non-negative length / width must be finite");
  Require(f.length * f.width < 1e6, "footprint: larger than 1e6 m^2");
}

}  // namespace

CoarseCell ElevationGrid::ComputeCoarse(const CoarseIndex& c) const {
  CoarseCell cell;
  const int32_t f = coarse_factor_;
  cell.cell_count = static_cast<uint16_t>(f * f);
  cell.class_count = static_cast<uint8_t>(catalogue_->size());
  std::array<uint32_t, kMaxClasses> votes{};
  float max_h = -std::numeric_limits<float>::infinity();
  uint32_t known = 0, labelled = 0;
  ForEachCell(c.x * f, c.y * f, c.x * f + f - 1, c.y * f + f - 1, tile_size_,
              [this](const TileIndex& k) { return FindTile(k); },
              [&](int32_t, int32_t, float h, uint8_t l) {
                if (std::isnan(h)) return;
                ++known;
                max_h = std::max(max_h, h);
                if (l < cell.class_count) {
                  ++labelled;
                  ++votes[l];
                }
              });
  cell.known_count = static_cast<uint16_t>(known);
  cell.labelled_count = static_cast<uint16_t>(labelled);
  if (known > 0) cell.max_height = max_h;
  if (labelled > 0) {
    uint32_t best = 0;
    for (int i = 0; i < cell.class_count; ++i) {
      cell.probabilities[i] = static_cast<float>(static_cast<double>(votes[i]) / labelled);
      if (votes[i] > best) {
        best = votes[i];
        cell.majority_label = static_cast<uint8_t>(i);
      }
    }
  }
  return cell;
}

CoarseCell ElevationGrid::CoarseLocked(const CoarseIndex& c) const {
  const uint64_t key = CoarseKey(c.x, c.y);
  {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    const auto it = cache_.find(key);
    if (it != cache_.end()) {
      ++cache_stats_.hits;
      return it->second;
    }
    ++cache_stats_.misses;
  }
  // Computed outside the cache lock (the grid itself cannot change: mutex_ is held shared).
  const CoarseCell cell = ComputeCoarse(c);
  std::lock_guard<std::mutex> lock(cache_mutex_);
  if (cache_.size() >= static_cast<size_t>(options_.max_cached_coarse_cells())) cache_.clear();
  cache_.emplace(key, cell);
  return cell;
}

FootprintHeight ElevationGrid::MaxHeightLocked(const Footprint& f) const {
  CheckFootprint(f);
  const FootprintTest test(f);
  int32_t ix0, ix1, iy0, iy1;
  CentreRange(f.x - test.ExtentX(), f.x + test.ExtentX(), resolution_, &ix0, &ix1);
  CentreRange(f.y - test.ExtentY(), f.y + test.ExtentY(), resolution_, &iy0, &iy1);
  FootprintHeight out;
  float max_h = -std::numeric_limits<float>::infinity();
  ForEachCell(ix0, iy0, ix1, iy1, tile_size_, [this](const TileIndex& k) { return FindTile(k); },
              [&](int32_t ix, int32_t iy, float h, uint8_t) {
                if (!test.Inside(CellCentreX(ix), CellCentreY(iy))) return;
                ++out.total_cells;
                if (std::isnan(h)) return;
                ++out.known_cells;
                max_h = std::max(max_h, h);
              });
  if (out.known_cells > 0) out.max_height = max_h;
  return out;
}

SphericalVarianceResult ElevationGrid::SphericalVarianceLocked(const Footprint& f) const {
  CheckFootprint(f);
  const FootprintTest test(f);
  int32_t ix0, ix1, iy0, iy1;
  CentreRange(f.x - test.ExtentX(), f.x + test.ExtentX(), resolution_, &ix0, &ix1);
  CentreRange(f.y - test.ExtentY(), f.y + test.ExtentY(), resolution_, &iy0, &iy1);
  SphericalVarianceResult out;
  if (ix1 <= ix0 || iy1 <= iy0) return out;
  const int32_t nx = ix1 - ix0 + 1, ny = iy1 - iy0 + 1;
  // Heights of the cells inside the patch (NaN: unknown), and whether the cell is inside.
  thread_local std::vector<float> heights;
  thread_local std::vector<uint8_t> inside;
  heights.assign(static_cast<size_t>(nx) * ny, kUnknownHeight);
  inside.assign(static_cast<size_t>(nx) * ny, 0);
  ForEachCell(ix0, iy0, ix1, iy1, tile_size_, [this](const TileIndex& k) { return FindTile(k); },
              [&](int32_t ix, int32_t iy, float h, uint8_t) {
                if (!test.Inside(CellCentreX(ix), CellCentreY(iy))) return;
                const size_t i = static_cast<size_t>(iy - iy0) * nx + (ix - ix0);
                heights[i] = h;
                inside[i] = 1;
              });
  const double r = resolution_;
  double sx = 0.0, sy = 0.0, sz = 0.0;
  int n = 0, possible = 0;
  for (int32_t j = 0; j + 1 < ny; ++j) {
    const float* row0 = heights.data() + static_cast<size_t>(j) * nx;
    const float* row1 = row0 + nx;
    const uint8_t* in0 = inside.data() + static_cast<size_t>(j) * nx;
    const uint8_t* in1 = in0 + nx;
    for (int32_t i = 0; i + 1 < nx; ++i) {
      if (!(in0[i] && in0[i + 1] && in1[i] && in1[i + 1])) continue;
      possible += 2;
      const float h00 = row0[i], h10 = row0[i + 1], h01 = row1[i], h11 = row1[i + 1];
      if (std::isnan(h00) || std::isnan(h10) || std::isnan(h01) || std::isnan(h11)) continue;
      // Triangle (p00, p10, p11): normal (-(h10 - h00), h10 - h11, r) (cross product / r).
      {
        const double ax = -(double(h10) - h00), ay = double(h10) - h11;
        const double inv = 1.0 / std::sqrt(ax * ax + ay * ay + r * r);
        sx += ax * inv;
        sy += ay * inv;
        sz += r * inv;
      }
      // Triangle (p00, p11, p01): normal (h01 - h11, -(h01 - h00), r).
      {
        const double ax = double(h01) - h11, ay = -(double(h01) - h00);
        const double inv = 1.0 / std::sqrt(ax * ax + ay * ay + r * r);
        sx += ax * inv;
        sy += ay * inv;
        sz += r * inv;
      }
      n += 2;
    }
  }
  out.possible_triangles = possible;
  out.triangle_count = n;
  if (n > 0) {
    const double omega = 1.0 - std::sqrt(sx * sx + sy * sy + sz * sz) / n;
    out.omega = std::min(1.0, std::max(0.0, omega));
  }
  return out;
}

TileRaster ElevationGrid::ExportTileLocked(const TileIndex& key, const Tile& tile) const {
  TileRaster t;
  t.key = key;
  t.version = tile.version;
  t.resolution = resolution_;
  t.origin_x = static_cast<double>(key.x) * tile_size_ * resolution_;
  t.origin_y = static_cast<double>(key.y) * tile_size_ * resolution_;
  t.size_x = static_cast<uint32_t>(tile_size_);
  t.size_y = static_cast<uint32_t>(tile_size_);
  t.heights = tile.heights;
  t.labels = tile.labels;
  t.catalogue = catalogue_->name();
  return t;
}

// ---------------------------------------------------------------------------------------
// Writers (mutex_ exclusive)

ElevationGrid::Tile& ElevationGrid::TileFor(const TileIndex& key) {
  auto it = tiles_.find(key);
  if (it != tiles_.end()) return it->second;
  Tile& t = tiles_[key];
  t.version = version_floor_;
  const size_t n = static_cast<size_t>(tile_size_) * tile_size_;
  t.heights.assign(n, kUnknownHeight);
  t.labels.assign(n, kUnknownLabel);
  return t;
}

bool ElevationGrid::WriteCell(Tile& tile, const CellIndex& c, size_t index, float height,
                              uint8_t label) {
  if (SameHeight(tile.heights[index], height) && tile.labels[index] == label) return false;
  tile.heights[index] = height;
  tile.labels[index] = label;
  const CoarseIndex ci = CoarseOf(c);
  const uint64_t key = CoarseKey(ci.x, ci.y);
  if (pending_invalidations_.empty() || pending_invalidations_.back() != key) {
    pending_invalidations_.push_back(key);
  }
  return true;
}

void ElevationGrid::InvalidatePending() {
  if (pending_invalidations_.empty()) return;
  std::lock_guard<std::mutex> lock(cache_mutex_);
  if (!cache_.empty()) {
    for (const uint64_t key : pending_invalidations_) cache_stats_.invalidations += cache_.erase(key);
  }
  pending_invalidations_.clear();
}

void ElevationGrid::FinishWrite(const std::unordered_set<TileIndex, TileIndexHash>& touched) {
  for (const TileIndex& k : touched) {
    ++tiles_.at(k).version;
    changed_tiles_.insert(k);
  }
  InvalidatePending();
}

ColumnUpdateStats ElevationGrid::UpdateFromColumns(const VoxelColumns& columns) {
  return UpdateFromColumns(columns, PlaneGround(columns.ground_plane));
}

ColumnUpdateStats ElevationGrid::UpdateFromColumns(const VoxelColumns& cols,
                                                   const GroundHeightFn& ground) {
  // Validate the whole batch before touching the grid.
  Require(static_cast<bool>(ground), "voxel columns: no ground height function");
  Require(ResolutionMatches(cols.resolution, resolution_),
          "voxel columns: resolution " + std::to_string(cols.resolution) +
              " m differs from the grid resolution " + std::to_string(resolution_) + " m");
  Require(cols.size_x <= 65536 && cols.size_y <= 65536,
          "voxel columns: size " + std::to_string(cols.size_x) + "x" +
              std::to_string(cols.size_y) + " exceeds 65536 columns a side");
  const size_t n_cols = static_cast<size_t>(cols.size_x) * cols.size_y;
  Require(cols.column_start.size() == n_cols + 1,
          "voxel columns: column_start has " + std::to_string(cols.column_start.size()) +
              " entries, expected size_x*size_y+1 = " + std::to_string(n_cols + 1));
  Require(cols.z_index.size() == cols.labels.size(),
          "voxel columns: " + std::to_string(cols.z_index.size()) + " z indices but " +
              std::to_string(cols.labels.size()) + " labels");
  Require(cols.elevations.empty() || cols.elevations.size() == cols.z_index.size(),
          "voxel columns: " + std::to_string(cols.elevations.size()) + " elevations for " +
              std::to_string(cols.z_index.size()) + " voxels (give one per voxel or none)");
  for (const float e : cols.elevations) {
    Require(std::isfinite(e), "voxel columns: elevations must be finite");
  }
  Require(cols.column_start.front() == 0 && cols.column_start.back() == cols.z_index.size(),
          "voxel columns: column_start must run from 0 to the number of voxels");
  Require(static_cast<int64_t>(cols.origin_key_x) + cols.size_x <= INT32_MAX &&
              static_cast<int64_t>(cols.origin_key_y) + cols.size_y <= INT32_MAX,
          "voxel columns: origin key out of range");
  for (size_t i = 0; i < n_cols; ++i) {
    const uint32_t b = cols.column_start[i], e = cols.column_start[i + 1];
    Require(b <= e, "voxel columns: column_start decreases at column " + std::to_string(i));
    for (uint32_t k = b + 1; k < e; ++k) {
      Require(cols.z_index[k - 1] < cols.z_index[k],
              "voxel columns: z indices of column " + std::to_string(i) +
                  " are not strictly ascending");
    }
  }

  ColumnUpdateStats stats;
  stats.columns = n_cols;
  const double z_offset =
      options_.height_reference() == ElevationGridOptions::VOXEL_TOP ? 1.0 : 0.5;
  const bool use_elevations = options_.height_reference() == ElevationGridOptions::MEAN_ELEVATION &&
                              !cols.elevations.empty();
  std::unique_lock<std::shared_mutex> lock(mutex_);
  std::unordered_set<TileIndex, TileIndexHash> touched;
  Tile* tile = nullptr;
  TileIndex tile_key{INT32_MIN, INT32_MIN};
  for (uint32_t cy = 0; cy < cols.size_y; ++cy) {
    for (uint32_t cx = 0; cx < cols.size_x; ++cx) {
      const size_t col = static_cast<size_t>(cy) * cols.size_x + cx;
      const CellIndex c{cols.origin_key_x + static_cast<int32_t>(cx),
                        cols.origin_key_y + static_cast<int32_t>(cy)};
      float height = kUnknownHeight;
      uint8_t label = kUnknownLabel;
      const uint32_t b = cols.column_start[col], e = cols.column_start[col + 1];
      if (e > b) {
        const double limit = ground(CellCentreX(c.x), CellCentreY(c.y)) + max_robot_height_;
        for (uint32_t k = e; k-- > b;) {
          const double z = use_elevations ? static_cast<double>(cols.elevations[k])
                                          : (cols.z_index[k] + z_offset) * resolution_;
          if (z > limit || !std::isfinite(limit)) {
            ++stats.voxels_above_robot;
            continue;
          }
          height = static_cast<float>(z);
          label = SanitiseLabel(cols.labels[k]);
          if (label != cols.labels[k]) ++stats.unknown_class_labels;
          break;
        }
      }
      std::isnan(height) ? ++stats.cells_unknown : ++stats.cells_known;
      const TileIndex k = TileOf(c);
      if (!tile || k != tile_key) {
        tile_key = k;
        auto it = tiles_.find(k);
        tile = it == tiles_.end() ? nullptr : &it->second;
      }
      if (!tile) {
        if (std::isnan(height)) continue;  // unknown stays unknown: no tile needed
        tile = &TileFor(k);
      }
      const size_t index = static_cast<size_t>(c.y - k.y * tile_size_) * tile_size_ +
                           (c.x - k.x * tile_size_);
      if (WriteCell(*tile, c, index, height, label)) {
        ++stats.cells_changed;
        touched.insert(k);
      }
    }
  }
  stats.tiles_touched = touched.size();
  FinishWrite(touched);
  return stats;
}

bool ElevationGrid::SetCell(const CellIndex& c, float height, uint8_t label) {
  if (!std::isnan(height) && !std::isfinite(height)) {
    throw std::invalid_argument("SetCell: height must be finite or NaN (unknown)");
  }
  label = SanitiseLabel(label);
  std::unique_lock<std::shared_mutex> lock(mutex_);
  const TileIndex k = TileOf(c);
  auto it = tiles_.find(k);
  if (it == tiles_.end() && std::isnan(height)) return false;
  Tile& tile = it == tiles_.end() ? TileFor(k) : it->second;
  const size_t index =
      static_cast<size_t>(c.y - k.y * tile_size_) * tile_size_ + (c.x - k.x * tile_size_);
  if (!WriteCell(tile, c, index, height, label)) return false;
  FinishWrite({k});
  return true;
}

size_t ElevationGrid::WriteRegion(const RegionRaster& region) {
  Require(!region.coarse, "WriteRegion: only fine regions can be written");
  Require(ResolutionMatches(region.resolution, resolution_),
          "WriteRegion: resolution " + std::to_string(region.resolution) +
              " m differs from the grid resolution " + std::to_string(resolution_) + " m");
  const size_t n = static_cast<size_t>(region.size_x) * region.size_y;
  Require(region.heights.size() == n && region.labels.size() == n,
          "WriteRegion: " + std::to_string(region.heights.size()) + " heights and " +
              std::to_string(region.labels.size()) + " labels for " +
              std::to_string(region.size_x) + "x" + std::to_string(region.size_y) + " cells");
  const double fx = region.origin_x / resolution_, fy = region.origin_y / resolution_;
  Require(std::isfinite(fx) && std::isfinite(fy) && std::abs(fx) < 2e9 && std::abs(fy) < 2e9,
          "WriteRegion: origin out of range");
  const int64_t ix0 = std::llround(fx), iy0 = std::llround(fy);
  Require(std::abs(fx - ix0) < 1e-6 && std::abs(fy - iy0) < 1e-6,
          "WriteRegion: origin (" + std::to_string(region.origin_x) + ", " +
              std::to_string(region.origin_y) + ") is not on the cell lattice of resolution " +
              std::to_string(resolution_) + " m");
  for (const float h : region.heights) {
    Require(std::isnan(h) || std::isfinite(h), "WriteRegion: heights must be finite or NaN");
  }
  std::unique_lock<std::shared_mutex> lock(mutex_);
  std::unordered_set<TileIndex, TileIndexHash> touched;
  size_t changed = 0;
  for (uint32_t row = 0; row < region.size_y; ++row) {
    for (uint32_t col = 0; col < region.size_x; ++col) {
      const size_t i = region.Index(col, row);
      const CellIndex c{static_cast<int32_t>(ix0 + col), static_cast<int32_t>(iy0 + row)};
      const float h = region.heights[i];
      const TileIndex k = TileOf(c);
      auto it = tiles_.find(k);
      if (it == tiles_.end() && std::isnan(h)) continue;
      Tile& tile = it == tiles_.end() ? TileFor(k) : it->second;
      const size_t index =
          static_cast<size_t>(c.y - k.y * tile_size_) * tile_size_ + (c.x - k.x * tile_size_);
      if (WriteCell(tile, c, index, h, SanitiseLabel(region.labels[i]))) {
        ++changed;
        touched.insert(k);
      }
    }
  }
  FinishWrite(touched);
  return changed;
}

TileApplyResult ElevationGrid::ApplyTile(const TileRaster& t) {
  TileApplyResult result;
  const auto invalid = [&](const std::string& why) {
    result.status = TileApplyStatus::kInvalid;
    result.message = "tile (" + std::to_string(t.key.x) + ", " + std::to_string(t.key.y) +
                     ") version " + std::to_string(t.version) + ": " + why;
    return result;
  };
  if (!ResolutionMatches(t.resolution, resolution_)) {
    return invalid("resolution " + std::to_string(t.resolution) + " m, grid has " +
                   std::to_string(resolution_) + " m");
  }
  if (t.size_x != static_cast<uint32_t>(tile_size_) || t.size_y != static_cast<uint32_t>(tile_size_)) {
    return invalid("size " + std::to_string(t.size_x) + "x" + std::to_string(t.size_y) +
                   ", grid tiles are " + std::to_string(tile_size_) + "x" +
                   std::to_string(tile_size_));
  }
  const size_t n = static_cast<size_t>(tile_size_) * tile_size_;
  if (t.heights.size() != n || t.labels.size() != n) {
    return invalid(std::to_string(t.heights.size()) + " heights and " +
                   std::to_string(t.labels.size()) + " labels, expected " + std::to_string(n));
  }
  const double ox = static_cast<double>(t.key.x) * tile_size_ * resolution_;
  const double oy = static_cast<double>(t.key.y) * tile_size_ * resolution_;
  if (std::abs(t.origin_x - ox) > 1e-3 * resolution_ || std::abs(t.origin_y - oy) > 1e-3 * resolution_) {
    return invalid("origin (" + std::to_string(t.origin_x) + ", " + std::to_string(t.origin_y) +
                   ") does not match the key (expected (" + std::to_string(ox) + ", " +
                   std::to_string(oy) + "))");
  }
  if (!t.catalogue.empty() && t.catalogue != catalogue_->name()) {
    return invalid("catalogue '" + t.catalogue + "', grid uses '" + catalogue_->name() + "'");
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isnan(t.heights[i]) && !std::isfinite(t.heights[i])) {
      return invalid("non-finite height at cell " + std::to_string(i));
    }
    if (SanitiseLabel(t.labels[i]) != t.labels[i]) {
      return invalid("label " + std::to_string(t.labels[i]) + " at cell " + std::to_string(i) +
                     " is not in the " + catalogue_->name() + " catalogue");
    }
  }
  std::unique_lock<std::shared_mutex> lock(mutex_);
  auto it = tiles_.find(t.key);
  if (it != tiles_.end()) {
    if (t.version < it->second.version) {
      result.status = TileApplyStatus::kStale;
      result.message = "tile version " + std::to_string(t.version) + " older than stored " +
                       std::to_string(it->second.version);
      return result;
    }
    if (t.version == it->second.version) {
      result.status = TileApplyStatus::kDuplicate;
      return result;
    }
  }
  Tile& tile = TileFor(t.key);
  for (int32_t ly = 0; ly < tile_size_; ++ly) {
    for (int32_t lx = 0; lx < tile_size_; ++lx) {
      const size_t i = static_cast<size_t>(ly) * tile_size_ + lx;
      const CellIndex c{t.key.x * tile_size_ + lx, t.key.y * tile_size_ + ly};
      if (WriteCell(tile, c, i, t.heights[i], t.labels[i])) ++result.cells_changed;
    }
  }
  tile.version = t.version;
  changed_tiles_.insert(t.key);
  InvalidatePending();
  result.status = TileApplyStatus::kApplied;
  return result;
}

void ElevationGrid::Clear() {
  std::unique_lock<std::shared_mutex> lock(mutex_);
  tiles_.clear();
  changed_tiles_.clear();
  pending_invalidations_.clear();
  std::lock_guard<std::mutex> cache_lock(cache_mutex_);
  cache_stats_.invalidations += cache_.size();
  cache_.clear();
}

void ElevationGrid::AdvanceVersions(uint64_t minimum) {
  std::unique_lock<std::shared_mutex> lock(mutex_);
  version_floor_ = std::max(version_floor_, minimum);
  for (auto& [key, tile] : tiles_) {
    if (tile.version >= version_floor_) continue;
    tile.version = version_floor_;
    changed_tiles_.insert(key);
  }
}

std::vector<TileIndex> ElevationGrid::TakeChangedTiles() {
  std::unique_lock<std::shared_mutex> lock(mutex_);
  std::vector<TileIndex> keys(changed_tiles_.begin(), changed_tiles_.end());
  changed_tiles_.clear();
  std::sort(keys.begin(), keys.end());
  return keys;
}

// ---------------------------------------------------------------------------------------
// Readers

ElevationGrid::View ElevationGrid::Read() const { return View(*this); }
float ElevationGrid::Height(const CellIndex& c) const { return Read().Height(c); }
uint8_t ElevationGrid::Label(const CellIndex& c) const { return Read().Label(c); }
CoarseCell ElevationGrid::Coarse(const CoarseIndex& c) const { return Read().Coarse(c); }
FootprintHeight ElevationGrid::MaxHeightUnder(const Footprint& f) const {
  return Read().MaxHeightUnder(f);
}
SphericalVarianceResult ElevationGrid::SphericalVariance(const Footprint& p) const {
  return Read().SphericalVariance(p);
}
std::optional<TileRaster> ElevationGrid::ExportTile(const TileIndex& key) const {
  return Read().ExportTile(key);
}
std::vector<TileIndex> ElevationGrid::TileKeys() const { return Read().TileKeys(); }
uint64_t ElevationGrid::TileVersion(const TileIndex& key) const { return Read().TileVersion(key); }
size_t ElevationGrid::KnownCellCount() const { return Read().KnownCellCount(); }

uint64_t ElevationGrid::ContentDigest() const {
  const View view = Read();
  Fnv1a64Hasher h;
  h.Add(resolution_);
  h.Add(tile_size_);
  for (const TileIndex& key : view.TileKeys()) {
    const Tile& t = tiles_.at(key);
    h.Add(key.x);
    h.Add(key.y);
    h.AddBytes(t.heights.data(), t.heights.size() * sizeof(float));
    h.AddBytes(t.labels.data(), t.labels.size());
  }
  return h.value();
}

CacheStats ElevationGrid::cache_stats() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  CacheStats s = cache_stats_;
  s.entries = cache_.size();
  return s;
}

ElevationGrid::View::View(const ElevationGrid& grid) : grid_(&grid), lock_(grid.mutex_) {}

float ElevationGrid::View::Height(const CellIndex& c) const { return grid_->HeightLocked(c); }
uint8_t ElevationGrid::View::Label(const CellIndex& c) const { return grid_->LabelLocked(c); }
CoarseCell ElevationGrid::View::Coarse(const CoarseIndex& c) const { return grid_->CoarseLocked(c); }
FootprintHeight ElevationGrid::View::MaxHeightUnder(const Footprint& f) const {
  return grid_->MaxHeightLocked(f);
}
SphericalVarianceResult ElevationGrid::View::SphericalVariance(const Footprint& p) const {
  return grid_->SphericalVarianceLocked(p);
}

std::optional<TileRaster> ElevationGrid::View::ExportTile(const TileIndex& key) const {
  const Tile* t = grid_->FindTile(key);
  if (!t) return std::nullopt;
  return grid_->ExportTileLocked(key, *t);
}

std::vector<TileIndex> ElevationGrid::View::TileKeys() const {
  std::vector<TileIndex> keys;
  keys.reserve(grid_->tiles_.size());
  for (const auto& kv : grid_->tiles_) keys.push_back(kv.first);
  std::sort(keys.begin(), keys.end());
  return keys;
}

uint64_t ElevationGrid::View::TileVersion(const TileIndex& key) const {
  const Tile* t = grid_->FindTile(key);
  return t ? t->version : 0;
}

size_t ElevationGrid::View::KnownCellCount() const {
  size_t n = 0;
  for (const auto& kv : grid_->tiles_) {
    for (const float h : kv.second.heights) n += std::isnan(h) ? 0 : 1;
  }
  return n;
}

bool ElevationGrid::View::KnownBounds(CellIndex* min, CellIndex* max) const {
  bool any = false;
  const int32_t ts = grid_->tile_size_;
  for (const auto& kv : grid_->tiles_) {
    const Tile& t = kv.second;
    for (int32_t ly = 0; ly < ts; ++ly) {
      for (int32_t lx = 0; lx < ts; ++lx) {
        if (std::isnan(t.heights[static_cast<size_t>(ly) * ts + lx])) continue;
        const CellIndex c{kv.first.x * ts + lx, kv.first.y * ts + ly};
        if (!any) {
          *min = c;
          *max = c;
          any = true;
        } else {
          min->x = std::min(min->x, c.x);
          min->y = std::min(min->y, c.y);
          max->x = std::max(max->x, c.x);
          max->y = std::max(max->y, c.y);
        }
      }
    }
  }
  return any;
}

namespace {

// Index range [i0, i1] of cells of edge r that intersect [lo, hi).
void IntersectRange(double lo, double hi, double r, int32_t* i0, int32_t* i1, const char* what) {
  Require(std::isfinite(lo) && std::isfinite(hi) && hi > lo,
          std::string(what) + ": the box must be finite and non-empty (min < max)");
  // A bound within 1e-9 cells of a cell edge is taken as on it (0.27 / 0.09 = 3.0000000000000004).
  const double a = std::floor(lo / r + 1e-9), b = std::ceil(hi / r - 1e-9) - 1.0;
  Require(std::abs(a) < 2e9 && std::abs(b) < 2e9, std::string(what) + ": box out of range");
  *i0 = static_cast<int32_t>(a);
  *i1 = std::max(*i0, static_cast<int32_t>(b));
}

void CheckRegionSize(int32_t i0, int32_t i1, int32_t j0, int32_t j1, const char* what) {
  Require(double(i1 - i0 + 1) * double(j1 - j0 + 1) <= kMaxRegionCells,
          std::string(what) + ": the box covers more than 1e8 cells");
}

}  // namespace

namespace {

// The window of cells of size r covering [min_x, max_x) x [min_y, max_y), as an empty
// RegionRaster with its origin and size; `ix0`, `iy0` receive the first cell's indices.
RegionRaster RegionWindow(double min_x, double min_y, double max_x, double max_y, double r,
                          bool coarse, const char* what, int32_t* ix0, int32_t* iy0) {
  int32_t ix1, iy1;
  IntersectRange(min_x, max_x, r, ix0, &ix1, what);
  IntersectRange(min_y, max_y, r, iy0, &iy1, what);
  CheckRegionSize(*ix0, ix1, *iy0, iy1, what);
  RegionRaster out;
  out.coarse = coarse;
  out.resolution = r;
  out.origin_x = *ix0 * r;
  out.origin_y = *iy0 * r;
  out.size_x = static_cast<uint32_t>(ix1 - *ix0 + 1);
  out.size_y = static_cast<uint32_t>(iy1 - *iy0 + 1);
  return out;
}

}  // namespace

RegionRaster ElevationGrid::View::ExtractFine(double min_x, double min_y, double max_x,
                                              double max_y) const {
  int32_t ix0, iy0;
  RegionRaster out = RegionWindow(min_x, min_y, max_x, max_y, grid_->resolution_, false, "ExtractFine", &ix0, &iy0);
  const int32_t ix1 = ix0 + static_cast<int32_t>(out.size_x) - 1, iy1 = iy0 + static_cast<int32_t>(out.size_y) - 1;
  out.heights.assign(static_cast<size_t>(out.size_x) * out.size_y, kUnknownHeight);
  out.labels.assign(out.heights.size(), kUnknownLabel);
  ForEachCell(ix0, iy0, ix1, iy1, grid_->tile_size_,
              [this](const TileIndex& k) { return grid_->FindTile(k); },
              [&](int32_t ix, int32_t iy, float h, uint8_t l) {
                const size_t i = out.Index(static_cast<uint32_t>(ix - ix0), static_cast<uint32_t>(iy - iy0));
                out.heights[i] = h;
                out.labels[i] = l;
              });
  return out;
}

RegionRaster ElevationGrid::View::ExtractCoarse(double min_x, double min_y, double max_x,
                                                double max_y) const {
  int32_t ix0, iy0;
  RegionRaster out = RegionWindow(min_x, min_y, max_x, max_y, grid_->coarse_resolution(), true, "ExtractCoarse", &ix0, &iy0);
  out.class_count = static_cast<uint32_t>(grid_->catalogue_->size());
  const size_t n = static_cast<size_t>(out.size_x) * out.size_y;
  out.heights.assign(n, kUnknownHeight);
  out.labels.assign(n, kUnknownLabel);
  out.class_probabilities.assign(n * out.class_count, 0.f);
  out.known_fraction.assign(n, 0.f);
  for (uint32_t row = 0; row < out.size_y; ++row) {
    for (uint32_t col = 0; col < out.size_x; ++col) {
      const CoarseCell c = grid_->CoarseLocked(
          CoarseIndex{ix0 + static_cast<int32_t>(col), iy0 + static_cast<int32_t>(row)});
      const size_t i = out.Index(col, row);
      out.heights[i] = c.max_height;
      out.labels[i] = c.majority_label;
      out.known_fraction[i] = c.known_fraction();
      std::copy(c.probabilities.begin(), c.probabilities.begin() + out.class_count,
                out.class_probabilities.begin() + i * out.class_count);
    }
  }
  return out;
}

RegionRaster ElevationGrid::View::SphericalVarianceMap(double min_x, double min_y, double max_x,
                                                       double max_y, double patch_length,
                                                       double patch_width) const {
  int32_t ix0, iy0;
  RegionRaster out = RegionWindow(min_x, min_y, max_x, max_y, grid_->coarse_resolution(), true,
                                  "SphericalVarianceMap", &ix0, &iy0);
  out.heights.assign(static_cast<size_t>(out.size_x) * out.size_y, kUnknownHeight);
  for (uint32_t row = 0; row < out.size_y; ++row) {
    for (uint32_t col = 0; col < out.size_x; ++col) {
      const Footprint patch{grid_->CoarseCentreX(ix0 + static_cast<int32_t>(col)),
                            grid_->CoarseCentreY(iy0 + static_cast<int32_t>(row)), 0.0,
                            patch_length, patch_width};
      const SphericalVarianceResult sv = grid_->SphericalVarianceLocked(patch);
      if (sv.valid()) out.heights[out.Index(col, row)] = static_cast<float>(sv.omega);
    }
  }
  return out;
}

}  // namespace grid
}  // namespace terrain
