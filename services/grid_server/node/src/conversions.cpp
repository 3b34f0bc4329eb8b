#include "terrain/grid_node/conversions.h"

#include <cmath>
#include <stdexcept>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/grid_files.h"

namespace terrain {
namespace grid_node {

TileData ToData(const grid::TileRaster& t) {
  TileData d;
  d.key_x = t.key.x;
  d.key_y = t.key.y;
  d.version = t.version;
  d.resolution = t.resolution;
  d.origin_x = t.origin_x;
  d.origin_y = t.origin_y;
  d.size_x = t.size_x;
  d.size_y = t.size_y;
  d.heights = t.heights;
  d.labels = t.labels;
  d.catalogue = t.catalogue;
  return d;
}

grid::TileRaster FromData(const TileData& d) {
  grid::TileRaster t;
  t.key = grid::TileIndex{d.key_x, d.key_y};
  t.version = d.version;
  t.resolution = d.resolution;
  t.origin_x = d.origin_x;
  t.origin_y = d.origin_y;
  t.size_x = d.size_x;
  t.size_y = d.size_y;
  t.heights = d.heights;
  t.labels = d.labels;
  t.catalogue = d.catalogue;
  return t;
}

ColumnsData ToData(const grid::VoxelColumns& c) {
  ColumnsData d;
  d.region_x = c.region.x;
  d.region_y = c.region.y;
  d.region_z = c.region.z;
  d.map_version = c.map_version;
  d.resolution = c.resolution;
  d.origin_key_x = c.origin_key_x;
  d.origin_key_y = c.origin_key_y;
  d.size_x = c.size_x;
  d.size_y = c.size_y;
  d.column_start = c.column_start;
  d.z_index = c.z_index;
  d.labels = c.labels;
  d.elevations = c.elevations;
  for (int i = 0; i < 3; ++i) d.normal[i] = c.ground_plane.normal[i];
  d.offset = c.ground_plane.offset;
  return d;
}

grid::VoxelColumns FromData(const ColumnsData& d) {
  grid::VoxelColumns c;
  c.region.x = d.region_x;
  c.region.y = d.region_y;
  c.region.z = d.region_z;
  c.map_version = d.map_version;
  c.resolution = d.resolution;
  c.origin_key_x = d.origin_key_x;
  c.origin_key_y = d.origin_key_y;
  c.size_x = d.size_x;
  c.size_y = d.size_y;
  c.column_start = d.column_start;
  c.z_index = d.z_index;
  c.labels = d.labels;
  c.elevations = d.elevations;
  c.ground_plane.normal = Eigen::Vector3d(d.normal[0], d.normal[1], d.normal[2]);
  c.ground_plane.offset = d.offset;
  return c;
}

ReplyData ToReply(const grid::RegionRaster& r, uint64_t request_id, const std::string& client_id) {
  ReplyData d;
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

grid::RegionRaster FromReply(const ReplyData& d) {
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

// ---- bridge functions of wire_data.h ----
void GridDeleter::operator()(grid::ElevationGrid* grid) const { delete grid; }

GridPtr MakeGrid(const grid::ElevationGridOptions& options) {
  return GridPtr(std::make_unique<grid::ElevationGrid>(options).release());
}

const char* ApplyStatusName(ApplyStatus status) {
  switch (status) {
    case ApplyStatus::kApplied: return "applied";
    case ApplyStatus::kDuplicate: return "duplicate";
    case ApplyStatus::kStale: return "stale";
    case ApplyStatus::kInvalid: return "invalid";
  }
  return "?";
}

ApplyOutcome ApplyTileData(grid::ElevationGrid& grid, const TileData& tile) {
  const grid::TileApplyResult r = grid.ApplyTile(FromData(tile));
  ApplyOutcome out;
  out.message = r.message;
  out.cells_changed = r.cells_changed;
  switch (r.status) {
    case grid::TileApplyStatus::kApplied: out.status = ApplyStatus::kApplied; break;
    case grid::TileApplyStatus::kDuplicate: out.status = ApplyStatus::kDuplicate; break;
    case grid::TileApplyStatus::kStale: out.status = ApplyStatus::kStale; break;
    case grid::TileApplyStatus::kInvalid: out.status = ApplyStatus::kInvalid; break;
  }
  return out;
}

std::vector<TileData> ExportTiles(const grid::ElevationGrid& grid) {
  std::vector<TileData> out;
  const grid::ElevationGrid::View view = grid.Read();
  for (const grid::TileIndex& key : view.TileKeys()) {
    std::optional<grid::TileRaster> t = view.ExportTile(key);
    if (t) out.push_back(ToData(*t));
  }
  return out;
}

size_t KnownCells(const grid::ElevationGrid& grid) { return grid.KnownCellCount(); }

ReplyData ExtractReply(const grid::ElevationGrid& grid, const QueryData& q) {
  const grid::ElevationGrid::View view = grid.Read();
  return ToReply(q.level == Level::kCoarse ? view.ExtractCoarse(q.min_x, q.min_y, q.max_x, q.max_y)
                                           : view.ExtractFine(q.min_x, q.min_y, q.max_x, q.max_y),
                 q.request_id, q.client_id);
}

std::vector<TileData> ReadSnapshotTiles(const std::string& path,
                                        const grid::ElevationGridOptions& options) {
  grid::ElevationGrid grid(options);
  grid_server::RestoreGridSnapshot(grid, path);
  return ExportTiles(grid);
}

}  // namespace grid_node
}  // namespace terrain
