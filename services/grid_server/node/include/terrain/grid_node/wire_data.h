#pragma once
// Neutral copies of the grid wire types, and the bridge functions between the two halves of
// the node.
//
// The node keeps DDS and the grid library in separate translation units: TUs that touch DDS
// (wire_conversions.cpp, grid_node.cpp, grid_client.cpp) see only the IDL types and these
// structs; TUs that touch the grid (conversions.cpp, grid_core.cpp) see only the library types
// and these structs. (The library's tile types are named TileRaster / TileIndex, apart from
// the IDL's GridTile / TileKey, so both may also meet in one program or TU.) This header
// includes neither; ElevationGrid is forward declared.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/elevation_grid/elevation_grid_options.pb.h"

namespace terrain {
namespace grid {
class ElevationGrid;
}  // namespace grid

namespace grid_node {

// GridTile (IDL and library) without header.
struct TileData {
  int32_t key_x = 0;
  int32_t key_y = 0;
  uint64_t version = 0;
  double resolution = 0.0;  // [m]
  double origin_x = 0.0;    // lower-left corner of the tile [m]
  double origin_y = 0.0;    // [m]
  uint32_t size_x = 0;
  uint32_t size_y = 0;
  std::vector<float> heights;   // row = y index, NaN = unknown [m]
  std::vector<uint8_t> labels;  // 255 = unknown
  std::string catalogue;
};

// VoxelColumns (IDL msg::blocks::VoxelColumns and library grid::VoxelColumns) without header.
struct ColumnsData {
  int64_t stamp_ns = 0;  // header stamp: publication time of the newest frame in the region [ns]
  int32_t region_x = 0;
  int32_t region_y = 0;
  int32_t region_z = 0;
  uint64_t map_version = 0;
  double resolution = 0.0;  // [m]
  int32_t origin_key_x = 0;
  int32_t origin_key_y = 0;
  uint32_t size_x = 0;
  uint32_t size_y = 0;
  std::vector<uint32_t> column_start;
  std::vector<int32_t> z_index;
  std::vector<uint8_t> labels;
  std::vector<float> elevations;  // [m] per voxel, empty = voxel centres
  double normal[3] = {0.0, 0.0, 1.0};  // ground plane n . p = offset
  double offset = 0.0;                 // [m]
};

enum class Level { kFine = 0, kCoarse = 1 };
enum class QueryStatus { kOk = 0, kEmpty = 1, kInvalid = 2 };  // QUERY_OK / _EMPTY / _INVALID

struct QueryData {
  uint64_t request_id = 0;
  std::string client_id;
  Level level = Level::kFine;
  double min_x = 0.0, min_y = 0.0, max_x = 0.0, max_y = 0.0;  // [m]
  bool level_valid = true;  // false when the wire level was none of FINE / COARSE
};

// GridQueryReply without header.
struct ReplyData {
  uint64_t request_id = 0;
  std::string client_id;
  QueryStatus status = QueryStatus::kInvalid;
  std::string message;
  Level level = Level::kFine;
  double resolution = 0.0;  // [m]
  double origin_x = 0.0;    // [m]
  double origin_y = 0.0;    // [m]
  uint32_t size_x = 0;
  uint32_t size_y = 0;
  std::vector<float> heights;  // row = y index, NaN = unknown [m]
  std::vector<uint8_t> labels;  // FINE only
  uint32_t class_count = 0;
  std::vector<float> class_probabilities;  // COARSE: size_x * size_y * class_count
};

// ---- bridge functions (defined on the library side, conversions.cpp) ----
struct GridDeleter {
  void operator()(grid::ElevationGrid* grid) const;
};
using GridPtr = std::unique_ptr<grid::ElevationGrid, GridDeleter>;
// Throws std::invalid_argument for bad options (ElevationGrid's constructor).
GridPtr MakeGrid(const grid::ElevationGridOptions& options);

enum class ApplyStatus { kApplied = 0, kDuplicate, kStale, kInvalid };  // TileApplyStatus
const char* ApplyStatusName(ApplyStatus status);
struct ApplyOutcome {
  ApplyStatus status = ApplyStatus::kInvalid;
  std::string message;
  size_t cells_changed = 0;
};
// grid.ApplyTile of the tile (versions respected).
ApplyOutcome ApplyTileData(grid::ElevationGrid& grid, const TileData& tile);
// Every tile of the grid (sorted by key) with its version.
std::vector<TileData> ExportTiles(const grid::ElevationGrid& grid);
size_t KnownCells(const grid::ElevationGrid& grid);
// The direct library extraction of a (valid) query's region: View::ExtractFine / ExtractCoarse
// as a reply (kOk / kEmpty). Throws std::invalid_argument for an invalid region.
ReplyData ExtractReply(const grid::ElevationGrid& grid, const QueryData& query);
// Tiles of a grid_snapshot.pb (grid_files.h) as TileData, for comparisons. Throws
// std::runtime_error naming the file.
std::vector<TileData> ReadSnapshotTiles(const std::string& path,
                                        const grid::ElevationGridOptions& options);

}  // namespace grid_node
}  // namespace terrain
