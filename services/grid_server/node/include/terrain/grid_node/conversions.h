#pragma once
// Library structs (terrain/elevation_grid/types.h) <-> the node's neutral wire data
// (wire_data.h; wire_conversions.h continues to the IDL types). Plain field copies. Include
// this only in translation units that do not include DDS / IDL headers (see wire_data.h).
#include "terrain/elevation_grid/types.h"
#include "terrain/grid_node/wire_data.h"

namespace terrain {
namespace grid_node {

TileData ToData(const grid::TileRaster& tile);
grid::TileRaster FromData(const TileData& data);

ColumnsData ToData(const grid::VoxelColumns& columns);
grid::VoxelColumns FromData(const ColumnsData& data);

// A fine or coarse region as a reply (status kOk, or kEmpty when no cell of it is known).
ReplyData ToReply(const grid::RegionRaster& region, uint64_t request_id, const std::string& client_id);
// The region of a kOk / kEmpty reply.
grid::RegionRaster FromReply(const ReplyData& reply);

}  // namespace grid_node
}  // namespace terrain
