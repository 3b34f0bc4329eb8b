#pragma once
// The 2.5-D elevation grid with terrain labels (paper section 3.4) and its coarse virtual
// grid (eq. 4), shared by the grid service and the planner.
//
// Storage: square tiles of tile_size x tile_size fine cells in a hash map keyed by tile index;
// each tile is a contiguous row-major array (row = y index) of heights [m] (NaN = unknown)
// and labels (255 = unknown). Cell access is one hash lookup plus an array index; tiles are
// created when a cell of theirs first becomes known (the grid grows as the robot explores).
// Every change of a tile increments its version (once per update call); ApplyTile never
// stores an older version over a newer one and ignores duplicates. AdvanceVersions sets a
// floor for every version, so that a service restarted from an older snapshot publishes tiles
// that replace whatever its previous run published after that snapshot.
//
// Cell update from voxel columns: the cell height is the height of the highest voxel of its
// column whose height above the local ground is at most max_robot_height; the label is that
// voxel's label. The voxel height is by default the elevation the octree publishes with it
// (MEAN_ELEVATION: the mean of the measured points around it; its centre (k + 0.5) * r when
// the batch has no elevations), VOXEL_CENTRE: its centre, VOXEL_TOP: its top face
// (k + 1) * r. Local ground: the column batch's ground plane, or a given function,
// evaluated at the cell centre, vertical distance. Columns without (admissible) voxels make
// the cell unknown.
//
// Coarse cells are computed on demand and cached; the cache entry of a coarse cell is
// dropped whenever one of its fine cells changes (per-coarse-cell invalidation), so a query
// after an update always sees the new value and unrelated updates keep the cache.
//
// Thread safety: one std::shared_mutex. Writers (UpdateFromColumns, SetCell, ApplyTile,
// WriteRegion, Clear, TakeChangedTiles) take it exclusively; every reader takes it shared
// (the coarse cache has its own mutex, so several reader threads may fill it at once). For
// many queries in a row (a planner iteration), take one View with Read(): it holds the
// shared lock for its lifetime and its queries lock nothing else than the cache. Do not call
// a writer from a thread that holds a View (it would deadlock); keep Views short-lived, since
// they block the updating thread.
#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/elevation_grid/elevation_grid_options.pb.h"
#include "terrain/classes/catalogue.h"
#include "terrain/elevation_grid/types.h"

namespace terrain {
namespace grid {

struct CacheStats {
  uint64_t hits = 0;
  uint64_t misses = 0;
  uint64_t invalidations = 0;  // entries dropped because a fine cell changed
  size_t entries = 0;
};

class ElevationGrid {
 public:
  class View;

  // Throws std::invalid_argument naming the field for options out of range (also when the
  // catalogue is unknown or coarse_factor exceeds tile_size).
  explicit ElevationGrid(const ElevationGridOptions& options = ElevationGridOptions());
  ElevationGrid(const ElevationGrid&) = delete;
  ElevationGrid& operator=(const ElevationGrid&) = delete;

  const ElevationGridOptions& options() const { return options_; }
  double resolution() const { return resolution_; }               // [m]
  int tile_size() const { return tile_size_; }                    // [cells]
  int coarse_factor() const { return coarse_factor_; }            // [cells]
  double coarse_resolution() const { return resolution_ * coarse_factor_; }  // [m]
  double max_robot_height() const { return max_robot_height_; }   // [m]
  const classes::Catalogue& catalogue() const { return *catalogue_; }

  // Index maths (no lock needed).
  CellIndex CellOf(double x, double y) const;   // cell containing (x, y) [m]
  double CellCentreX(int32_t ix) const { return (ix + 0.5) * resolution_; }  // [m]
  double CellCentreY(int32_t iy) const { return (iy + 0.5) * resolution_; }  // [m]
  TileIndex TileOf(const CellIndex& c) const;
  CoarseIndex CoarseOf(const CellIndex& c) const;
  CoarseIndex CoarseOfPoint(double x, double y) const { return CoarseOf(CellOf(x, y)); }
  double CoarseCentreX(int32_t cx) const { return (cx + 0.5) * coarse_resolution(); }  // [m]
  double CoarseCentreY(int32_t cy) const { return (cy + 0.5) * coarse_resolution(); }  // [m]

  // ---- writers (exclusive lock) ----
  // Updates the cells of the batch's columns; the local ground is columns.ground_plane.
  // Throws std::invalid_argument (grid unchanged) for a malformed batch: resolution other
  // than the grid's, inconsistent offsets / sizes, z not strictly ascending, a ground plane
  // whose normal does not point up.
  ColumnUpdateStats UpdateFromColumns(const VoxelColumns& columns);
  // As above with the local ground height given by `ground` (x, y [m] -> z [m]).
  ColumnUpdateStats UpdateFromColumns(const VoxelColumns& columns, const GroundHeightFn& ground);
  // Sets one cell (NaN height = unknown; a label outside the catalogue becomes 255).
  // Returns whether it changed.
  bool SetCell(const CellIndex& c, float height, uint8_t label);
  // Writes a fine RegionRaster (as from ExtractFine) into the grid, unknown cells included.
  // Throws std::invalid_argument for another resolution, an origin not on the cell lattice
  // or inconsistent sizes. Returns the number of changed cells.
  size_t WriteRegion(const RegionRaster& region);
  // Stores a tile from the wire unless it is older than or as old as the stored one.
  TileApplyResult ApplyTile(const TileRaster& tile);
  void Clear();
  // Raises every tile's version to at least `minimum` (those raised count as changed, to be
  // published again) and makes tiles created from now on start there. Never lowers a version.
  void AdvanceVersions(uint64_t minimum);
  // Keys of the tiles changed since the previous call (sorted), e.g. to publish them.
  std::vector<TileIndex> TakeChangedTiles();

  // ---- readers (shared lock per call; see View for batches) ----
  View Read() const;
  float Height(const CellIndex& c) const;   // [m], NaN = unknown
  uint8_t Label(const CellIndex& c) const;  // 255 = unknown
  CoarseCell Coarse(const CoarseIndex& c) const;
  FootprintHeight MaxHeightUnder(const Footprint& footprint) const;
  SphericalVarianceResult SphericalVariance(const Footprint& patch) const;
  std::optional<TileRaster> ExportTile(const TileIndex& key) const;
  std::vector<TileIndex> TileKeys() const;          // sorted
  uint64_t TileVersion(const TileIndex& key) const;  // 0 if the grid holds no such tile
  size_t KnownCellCount() const;
  CacheStats cache_stats() const;
  // FNV-1a 64 of the content: every tile in key order (key, heights by bit pattern, labels).
  // Not the tile versions: they count updates, and how updates were batched depends on timing,
  // so two runs that build the same grid may differ in versions but not in this digest.
  uint64_t ContentDigest() const;

  // Read access under one shared lock. Movable, not copyable.
  class View {
   public:
    float Height(const CellIndex& c) const;
    uint8_t Label(const CellIndex& c) const;
    bool Known(const CellIndex& c) const { return !std::isnan(Height(c)); }
    CoarseCell Coarse(const CoarseIndex& c) const;
    FootprintHeight MaxHeightUnder(const Footprint& footprint) const;
    SphericalVarianceResult SphericalVariance(const Footprint& patch) const;
    // Bounding box of the known cells (inclusive); false if the grid holds none.
    bool KnownBounds(CellIndex* min, CellIndex* max) const;
    // Windows covering [min_x, max_x) x [min_y, max_y) [m] (every cell that intersects it).
    // Throws std::invalid_argument for an empty or non-finite box or more than 1e8 cells.
    RegionRaster ExtractFine(double min_x, double min_y, double max_x, double max_y) const;
    RegionRaster ExtractCoarse(double min_x, double min_y, double max_x, double max_y) const;
    // Spherical variance at every coarse cell of the box, each over a patch of
    // patch_length x patch_width [m] (axis-aligned) centred on the coarse cell; stored in
    // `heights` (NaN where the patch holds no triangle). Labels are left empty.
    RegionRaster SphericalVarianceMap(double min_x, double min_y, double max_x, double max_y,
                                      double patch_length, double patch_width) const;
    std::optional<TileRaster> ExportTile(const TileIndex& key) const;
    std::vector<TileIndex> TileKeys() const;
    uint64_t TileVersion(const TileIndex& key) const;
    size_t KnownCellCount() const;

   private:
    friend class ElevationGrid;
    explicit View(const ElevationGrid& grid);
    const ElevationGrid* grid_;
    std::shared_lock<std::shared_mutex> lock_;
  };

 private:
  struct Tile {
    uint64_t version = 0;
    std::vector<float> heights;   // tile_size^2, row-major, row = y index
    std::vector<uint8_t> labels;  // tile_size^2
  };
  using TileMap = std::unordered_map<TileIndex, Tile, TileIndexHash>;

  // Callers hold mutex_ (shared or exclusive).
  const Tile* FindTile(const TileIndex& key) const;
  float HeightLocked(const CellIndex& c) const;
  uint8_t LabelLocked(const CellIndex& c) const;
  CoarseCell CoarseLocked(const CoarseIndex& c) const;
  CoarseCell ComputeCoarse(const CoarseIndex& c) const;
  FootprintHeight MaxHeightLocked(const Footprint& footprint) const;
  SphericalVarianceResult SphericalVarianceLocked(const Footprint& patch) const;
  TileRaster ExportTileLocked(const TileIndex& key, const Tile& tile) const;
  // Callers hold mutex_ exclusively. Writes one cell of `tile` (index within the tile);
  // returns whether it changed and records the coarse cell to invalidate.
  bool WriteCell(Tile& tile, const CellIndex& c, size_t index, float height, uint8_t label);
  Tile& TileFor(const TileIndex& key);
  void FinishWrite(const std::unordered_set<TileIndex, TileIndexHash>& touched);
  void InvalidatePending();
  uint8_t SanitiseLabel(uint8_t label) const;

  ElevationGridOptions options_;
  double resolution_;        // [m]
  int tile_size_;            // [cells]
  int coarse_factor_;        // [cells]
  double max_robot_height_;  // [m]
  const classes::Catalogue* catalogue_;

  mutable std::shared_mutex mutex_;
  TileMap tiles_;
  uint64_t version_floor_ = 0;  // version of a new tile before its first change
  std::unordered_set<TileIndex, TileIndexHash> changed_tiles_;
  std::vector<uint64_t> pending_invalidations_;  // coarse keys, exclusive lock held

  mutable std::mutex cache_mutex_;
  mutable std::unordered_map<uint64_t, CoarseCell> cache_;
  mutable CacheStats cache_stats_;
};

// Ground height function of a plane; throws std::invalid_argument unless the normal is
// finite and points up (normal.z > 0.1 after normalisation).
GroundHeightFn PlaneGround(const Plane& plane);

}  // namespace grid
}  // namespace terrain
