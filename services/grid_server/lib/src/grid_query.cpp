#include "terrain/grid_server/grid_query.h"

#include <cmath>
#include <optional>

#include "terrain/grid_server/grid_files.h"

namespace terrain {
namespace grid_server {

GridQuery BoxQuery(Level level, double min_x, double min_y, double max_x, double max_y) {
  GridQuery q;
  q.level = level;
  q.min_x = min_x;
  q.min_y = min_y;
  q.max_x = max_x;
  q.max_y = max_y;
  return q;
}

GridReply ToReply(const grid::RegionRaster& r, uint64_t request_id, const std::string& client_id) {
  GridReply d;
  d.request_id = request_id;
  d.client_id = client_id;
  d.level = r.coarse ? Level::kCoarse : Level::kFine;
  d.resolution = r.resolution;
  d.origin_x = r.origin_x;
  d.origin_y = r.origin_y;
  d.size_x = r.size_x;
  d.size_y = r.size_y;
  d.heights = r.heights;
  if (!r.coarse) d.labels = r.labels;
  d.class_count = r.coarse ? r.class_count : 0;
  if (r.coarse) d.class_probabilities = r.class_probabilities;
  bool any = false;
  for (float h : r.heights) any = any || !std::isnan(h);
  d.status = any ? QueryStatus::kOk : QueryStatus::kEmpty;
  if (!any) d.message = "the region holds no known cell";
  return d;
}

grid::RegionRaster FromReply(const GridReply& d) {
  grid::RegionRaster r;
  r.coarse = d.level == Level::kCoarse;
  r.resolution = d.resolution;
  r.origin_x = d.origin_x;
  r.origin_y = d.origin_y;
  r.size_x = d.size_x;
  r.size_y = d.size_y;
  r.heights = d.heights;
  r.labels = d.labels;
  r.class_count = d.class_count;
  r.class_probabilities = d.class_probabilities;
  return r;
}

GridReply ExtractReply(const grid::ElevationGrid& grid, const GridQuery& q) {
  const grid::ElevationGrid::View view = grid.Read();
  return ToReply(q.level == Level::kCoarse ? view.ExtractCoarse(q.min_x, q.min_y, q.max_x, q.max_y)
                                           : view.ExtractFine(q.min_x, q.min_y, q.max_x, q.max_y),
                 q.request_id, q.client_id);
}

std::vector<grid::TileRaster> ExportTiles(const grid::ElevationGrid& grid) {
  std::vector<grid::TileRaster> out;
  const grid::ElevationGrid::View view = grid.Read();
  for (const grid::TileIndex& key : view.TileKeys()) {
    std::optional<grid::TileRaster> t = view.ExportTile(key);
    if (t) out.push_back(std::move(*t));
  }
  return out;
}

std::vector<grid::TileRaster> ReadSnapshotTiles(const std::string& path,
                                                const grid::ElevationGridOptions& options) {
  grid::ElevationGrid grid(options);
  RestoreGridSnapshot(grid, path);
  return ExportTiles(grid);
}

}  // namespace grid_server
}  // namespace terrain
