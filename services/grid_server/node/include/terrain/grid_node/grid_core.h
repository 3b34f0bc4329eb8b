#pragma once
// The grid side of terrain-grid, behind a DDS-free, library-free interface (wire_data.h
// explains why): the ColumnStore + ElevationGrid, query answers, snapshots and pictures.
// Thread safety: ApplyColumns / TakeChangedTiles / RestoreSnapshot / WriteSnapshot (it saves
// the column store) from one thread (the node's processing thread); Answer, AllTiles,
// WritePictures from any thread (the grid's own locks).
#include <memory>
#include <string>
#include <vector>

#include "services/grid_server/grid_service_options.pb.h"
#include "terrain/grid_node/wire_data.h"

namespace terrain {
namespace grid_server {
class ColumnStore;
}  // namespace grid_server

namespace grid_node {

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

  // One VoxelColumns sample (ColumnStore version policy), applied to the grid.
  ColumnsOutcome ApplyColumns(const ColumnsData& columns);
  // The tiles changed since the previous call, at their current version (sorted by key).
  std::vector<TileData> TakeChangedTiles();
  std::vector<TileData> AllTiles() const;
  // Answers a query: QUERY_INVALID (with the reason) for an unknown level, non-finite or
  // empty / inverted boxes and boxes of more than query.max_cells cells; QUERY_EMPTY when no
  // cell of the region is known; else the fine / coarse extraction of the grid.
  ReplyData Answer(const QueryData& query) const;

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
  GridPtr grid_;
  std::unique_ptr<grid_server::ColumnStore> store_;
};

}  // namespace grid_node
}  // namespace terrain
