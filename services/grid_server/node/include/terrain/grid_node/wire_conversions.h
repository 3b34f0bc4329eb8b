#pragma once
// IDL wire types (idl/terrain_grid.idl, terrain_blocks.idl) <-> the node's neutral data
// (wire_data.h). Plain field copies; validation of what comes from outside happens on the
// library side (ColumnStore, ElevationGrid::ApplyTile) with the reason reported. Include
// this only in translation units that do not include the elevation grid headers.
#include <cstdint>

#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_grid.h>

#include "terrain/grid_node/wire_data.h"

namespace terrain {
namespace grid_node {

// header: stamp_ns, frame_id "map", sequence_number.
void ToMessage(const TileData& data, int64_t stamp_ns, uint64_t sequence, msg::grid::GridTile* message);
TileData FromMessage(const msg::grid::GridTile& message);

void ToMessage(const ColumnsData& data, int64_t stamp_ns, uint64_t sequence,
               msg::blocks::VoxelColumns* message);
ColumnsData FromMessage(const msg::blocks::VoxelColumns& message);

void ToMessage(const QueryData& data, msg::grid::GridQueryRequest* message);
QueryData FromMessage(const msg::grid::GridQueryRequest& message);

void ToMessage(const ReplyData& data, int64_t stamp_ns, uint64_t sequence,
               msg::grid::GridQueryReply* message);
ReplyData FromMessage(const msg::grid::GridQueryReply& message);

}  // namespace grid_node
}  // namespace terrain
