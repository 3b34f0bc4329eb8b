#pragma once
// The grid library's types <-> the grid wire types (idl/terrain_grid.idl), in grid_map's
// toMessage / fromMessage style. Plain field copies; what comes from outside is validated by
// the library (ColumnStore, ElevationGrid::ApplyTile, GridCore::Answer) with the reason
// reported. Voxel columns convert through the shared layer
// (terrain/msg_conversions/map_types_conversions.h, included here).
#include <cstdint>

#include <terrain_idl/terrain_grid.h>

#include "terrain/elevation_grid/types.h"
#include "terrain/grid_server/grid_query.h"
#include "terrain/msg_conversions/map_types_conversions.h"

namespace terrain {
namespace grid_node {

using map_types::FromMessage;
using map_types::ToMessage;

// header: stamp_ns, frame_id "map", sequence_number.
void ToMessage(const grid::TileRaster& tile, int64_t stamp_ns, uint64_t sequence,
               msg::grid::GridTile* message);
grid::TileRaster FromMessage(const msg::grid::GridTile& message);

void ToMessage(const grid_server::GridQuery& query, msg::grid::GridQueryRequest* message);
grid_server::GridQuery FromMessage(const msg::grid::GridQueryRequest& message);

void ToMessage(const grid_server::GridReply& reply, int64_t stamp_ns, uint64_t sequence,
               msg::grid::GridQueryReply* message);
grid_server::GridReply FromMessage(const msg::grid::GridQueryReply& message);

}  // namespace grid_node
}  // namespace terrain
