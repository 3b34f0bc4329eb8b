#include "terrain/map_types/shard.h"

#include <utility>

namespace terrain {
namespace map_types {

uint32_t ShardOf(const RegionKey& region) {
  // Tile of 2 x 2 region columns (z is ignored), wrapped onto the 8 x 8 torus: floor(v / 2)
  // (in 64 bits, so INT32_MIN does not overflow) modulo 8.
  auto tile = [](int32_t v) {
    const int64_t w = static_cast<int64_t>(v);
    return static_cast<uint32_t>(static_cast<uint64_t>((w - (w < 0 ? 1 : 0)) / 2) & 7u);
  };
  uint32_t tx = tile(region.x), ty = tile(region.y);
  // Index of the tile along the order-3 Hilbert curve over the 8 x 8 tiles.
  uint32_t d = 0;
  for (uint32_t s = 4; s > 0; s >>= 1) {
    const uint32_t rx = (tx & s) ? 1u : 0u;
    const uint32_t ry = (ty & s) ? 1u : 0u;
    d += s * s * ((3u * rx) ^ ry);
    if (ry == 0) {  // rotate the quadrant
      if (rx == 1) {
        tx = 7u - tx;
        ty = 7u - ty;
      }
      std::swap(tx, ty);
    }
  }
  return d;  // 0 .. kShardCount - 1
}

}  // namespace map_types
}  // namespace terrain
