#pragma once
// Integer keys of the map's classification blocks and regions.
//
// Indices: a fine voxel index i is the OctoMap key minus 32768 (voxel i covers
// [i * resolution, (i + 1) * resolution) [m]); a block index is floor(i / block_size_voxels);
// a region index is floor(block / region_size_blocks), per axis.
#include <cstddef>
#include <cstdint>
#include <string>

namespace terrain {
namespace map_types {

// Index of an 18 cm classification block (block indices, not metres). operator< orders x
// first, then y, then z (the order of the octree's files and publications).
struct BlockKey {
  int32_t x = 0;
  int32_t y = 0;
  int32_t z = 0;
  bool operator==(const BlockKey& o) const { return x == o.x && y == o.y && z == o.z; }
  bool operator!=(const BlockKey& o) const { return !(*this == o); }
  bool operator<(const BlockKey& o) const {
    return x != o.x ? x < o.x : (y != o.y ? y < o.y : z < o.z);
  }
};

// Index of a region of region_size_blocks^3 blocks, the unit of publication and of the shard.
struct RegionKey {
  int32_t x = 0;
  int32_t y = 0;
  int32_t z = 0;
  bool operator==(const RegionKey& o) const { return x == o.x && y == o.y && z == o.z; }
  bool operator!=(const RegionKey& o) const { return !(*this == o); }
  bool operator<(const RegionKey& o) const {
    return x != o.x ? x < o.x : (y != o.y ? y < o.y : z < o.z);
  }
};

// floor(a / b) for b > 0 and any a: the index of the cell of b units that holds index a
// (a voxel's block, a block's region, a cell's tile).
inline int32_t FloorDiv(int32_t a, int32_t b) {
  const int32_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

// The region of block b, with region_size_blocks (> 0) blocks per region edge.
inline RegionKey RegionOfBlock(const BlockKey& b, int32_t region_size_blocks) {
  return RegionKey{FloorDiv(b.x, region_size_blocks), FloorDiv(b.y, region_size_blocks),
                   FloorDiv(b.z, region_size_blocks)};
}

// Order z first, then y, then x (row-major by layer); the classifier's order of blocks.
struct ZMajorLess {
  template <typename Key>
  bool operator()(const Key& a, const Key& b) const {
    if (a.z != b.z) return a.z < b.z;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  }
};

// Hash of a BlockKey or RegionKey for unordered containers.
struct KeyHash {
  template <typename Key>
  size_t operator()(const Key& k) const {
    uint64_t h = static_cast<uint32_t>(k.x);
    h = h * 0x9E3779B97F4A7C15ull ^ static_cast<uint32_t>(k.y);
    h = h * 0x9E3779B97F4A7C15ull ^ static_cast<uint32_t>(k.z);
    return static_cast<size_t>(h ^ (h >> 29));
  }
};

std::string ToString(const BlockKey& key);   // "(x, y, z)"
std::string ToString(const RegionKey& key);  // "(x, y, z)"

}  // namespace map_types
}  // namespace terrain
