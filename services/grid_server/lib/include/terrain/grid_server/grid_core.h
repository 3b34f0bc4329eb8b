#pragma once
// The algorithm side of terrain-grid, free of DDS: the ColumnStore + ElevationGrid, query
// answers, snapshots and pictures. The node (terrain/grid_node/grid_node.h) only converts
// wire samples and publishes what this returns.
// Thread safety: ApplyColumns / TakeChangedTiles / RestoreSnapshot / WriteSnapshot (it saves
// the column store) from one thread (the node's processing thread); Answer, AllTiles,
// WritePictures from any thread (the grid's own locks).
#include <memory>
#include <string>
#include <vector>

#include "services/grid_server/grid_service_options.pb.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/types.h"
#include "terrain/grid_server/grid_query.h"
#include "terrain/map_types/voxel_columns.h"

namespace terrain {
namespace grid_server {

class ColumnStore;

// The grid options of a service configuration: options.grid() with max_robot_height taken
// from the robot description's limits.max_height unless it is set explicitly (a relative
// description path is resolved against deploy/robots). Throws std::runtime_error naming
// the description file when it cannot be loaded.
grid::ElevationGridOptions ResolveGridOptions(const grid::GridServiceOptions& options,
                                              double* patch_length = nullptr,
                                              double* patch_width = nullptr);

struct ColumnsOutcome {
  enum class Status { kApplied = 0, kDuplicate, kStale, kInvalid } status = Status::kInvalid;
  std::string message;
  size_t cells_changed = 0;
  size_t cells_known = 0;
  size_t cells_unknown = 0;
  size_t voxels_above_robot = 0;
  size_t unknown_class_labels = 0;
};

class GridCore {
 public:
  // Throws std::invalid_argument / std::runtime_error for bad options or robot description.
  explicit GridCore(const grid::GridServiceOptions& options);
  ~GridCore();
  GridCore(const GridCore&) = delete;
  GridCore& operator=(const GridCore&) = delete;

  // One VoxelColumns sample of region columns.region (ColumnStore version policy), applied
  // to the grid.
  ColumnsOutcome ApplyColumns(const map_types::VoxelColumns& columns);
  // The tiles changed since the previous call, at their current version (sorted by key).
  std::vector<grid::TileRaster> TakeChangedTiles();
  std::vector<grid::TileRaster> AllTiles() const;
  // Answers a query: QUERY_INVALID (with the reason) for an unknown level, non-finite or
  // empty / inverted boxes and boxes of more than query.max_cells cells; QUERY_EMPTY when no
  // cell of the region is known; else the fine / coarse extraction of the grid.
  GridReply Answer(const GridQuery& query) const;

  // snapshot.directory / grid_snapshot.pb (tiles and column store); RestoreSnapshot returns
  // the tiles restored (0 when there is no snapshot file) and throws std::runtime_error on a
  // corrupt one.
  bool snapshots_enabled() const { return !options_.snapshot().directory().empty(); }
  std::string snapshot_path() const;
  size_t RestoreSnapshot();
  void WriteSnapshot() const;
  // Writes the pictures selected in options.pictures() into `dir`; returns the files (none
  // while the grid is empty).
  std::vector<std::string> WritePictures(const std::string& dir) const;

  grid::ElevationGrid& grid() { return *grid_; }
  const grid::ElevationGrid& grid() const { return *grid_; }
  const grid::ElevationGridOptions& grid_options() const { return grid_options_; }
  size_t known_cells() const;
  size_t tile_count() const;

 private:
  grid::GridServiceOptions options_;
  grid::ElevationGridOptions grid_options_;
  double patch_length_ = 0.299;  // [m]
  double patch_width_ = 0.205;   // [m]
  std::unique_ptr<grid::ElevationGrid> grid_;
  std::unique_ptr<ColumnStore> store_;
};

}  // namespace grid_server
}  // namespace terrain
