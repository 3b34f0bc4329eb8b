#pragma once
// The spatial shard of a map region: the unit by which classifier replicas share the map.
//
// Tiles of 2 x 2 region columns (floor(x / 2), floor(y / 2); z ignored) wrapped onto an 8 x 8
// torus, numbered along the order-3 Hilbert curve (0..63). Consecutive shards are adjacent
// tiles, so a contiguous shard range is a compact area and a replica's CRF halo is only the
// border of that area. The octree stamps every publication with it; the classifier filters on
// it.
#include <cstdint>

#include "terrain/map_types/keys.h"

namespace terrain {
namespace map_types {

constexpr uint32_t kShardCount = 64;  // SHARD_COUNT of idl/terrain_blocks.idl

// Shard of `region`, 0 .. kShardCount - 1.
uint32_t ShardOf(const RegionKey& region);

}  // namespace map_types
}  // namespace terrain
