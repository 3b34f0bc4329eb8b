#pragma once
// A query of the grid service and its reply, as the library answers it (IDL GridQueryRequest /
// GridQueryReply without header; the converters are in terrain/grid_node/conversions.h).
#include <cstdint>
#include <string>
#include <vector>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/types.h"

namespace terrain {
namespace grid_server {

enum class Level { kFine = 0, kCoarse = 1 };                   // FINE / COARSE
enum class QueryStatus { kOk = 0, kEmpty = 1, kInvalid = 2 };  // QUERY_OK / _EMPTY / _INVALID

struct GridQuery {
  uint64_t request_id = 0;
  std::string client_id;
  Level level = Level::kFine;
  double min_x = 0.0, min_y = 0.0, max_x = 0.0, max_y = 0.0;  // box in the map frame [m]
  bool level_valid = true;  // false when the wire level was none of FINE / COARSE
};

// A query of the box [min_x, max_x] x [min_y, max_y] in the map frame [m] at `level`.
GridQuery BoxQuery(Level level, double min_x, double min_y, double max_x, double max_y);

struct GridReply {
  uint64_t request_id = 0;
  std::string client_id;
  QueryStatus status = QueryStatus::kInvalid;
  std::string message;  // why, for kEmpty / kInvalid
  Level level = Level::kFine;
  double resolution = 0.0;  // [m]
  double origin_x = 0.0;    // lower-left corner of the lower-left cell [m]
  double origin_y = 0.0;    // [m]
  uint32_t size_x = 0;
  uint32_t size_y = 0;
  std::vector<float> heights;   // row = y index, NaN = unknown [m]
  std::vector<uint8_t> labels;  // FINE only, 255 = unknown
  uint32_t class_count = 0;
  std::vector<float> class_probabilities;  // COARSE: size_x * size_y * class_count
};

// A fine or coarse region as a reply (status kOk, or kEmpty when no cell of it is known).
GridReply ToReply(const grid::RegionRaster& region, uint64_t request_id,
                  const std::string& client_id);
// The region of a kOk / kEmpty reply.
grid::RegionRaster FromReply(const GridReply& reply);
// The direct library extraction of a (valid) query's box: View::ExtractFine / ExtractCoarse
// as a reply (kOk / kEmpty). Throws std::invalid_argument for an invalid box.
GridReply ExtractReply(const grid::ElevationGrid& grid, const GridQuery& query);

// Every tile of the grid (sorted by key) at its current version.
std::vector<grid::TileRaster> ExportTiles(const grid::ElevationGrid& grid);
// The tiles of a grid_snapshot.pb (grid_files.h), for comparisons. Throws std::runtime_error
// naming the file.
std::vector<grid::TileRaster> ReadSnapshotTiles(const std::string& path,
                                                const grid::ElevationGridOptions& options);

}  // namespace grid_server
}  // namespace terrain
