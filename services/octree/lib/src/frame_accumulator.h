#pragma once
// Per-frame scratch of SemanticMap (private header): points aggregated per voxel key in an
// open-addressing hash map, free cells of the rays in a hash set, label votes run-length
// encoded. Reused between frames, so a frame allocates nothing once capacities settle.
#include <cstdint>
#include <cstring>
#include <vector>

#include <octomap/OcTreeKey.h>

#include "terrain/octree/types.h"

namespace terrain {
namespace octree {

inline uint64_t PackKey(const octomap::OcTreeKey& k) {
  return static_cast<uint64_t>(k[0]) | (static_cast<uint64_t>(k[1]) << 16) |
         (static_cast<uint64_t>(k[2]) << 32);
}
inline octomap::OcTreeKey UnpackKey(uint64_t p) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(p & 0xffff),
                            static_cast<octomap::key_type>((p >> 16) & 0xffff),
                            static_cast<octomap::key_type>((p >> 32) & 0xffff));
}

// Open-addressing hash table from packed keys to a dense index; linear probing.
class KeyIndex {
 public:
  static constexpr uint64_t kEmpty = ~0ull;
  explicit KeyIndex(size_t initial_log2 = 16) { Resize(initial_log2); }

  // Index of `key`, inserting it with index `next` if absent; *inserted says which.
  uint32_t FindOrInsert(uint64_t key, uint32_t next, bool* inserted) {
    if ((size_ + 1) * 2 > keys_.size()) Grow();
    size_t slot = Hash(key);
    while (true) {
      const uint64_t k = keys_[slot];
      if (k == key) {
        *inserted = false;
        return values_[slot];
      }
      if (k == kEmpty) {
        keys_[slot] = key;
        values_[slot] = next;
        used_.push_back(static_cast<uint32_t>(slot));
        ++size_;
        *inserted = true;
        return next;
      }
      slot = (slot + 1) & mask_;
    }
  }
  bool Contains(uint64_t key) const {
    size_t slot = Hash(key);
    while (true) {
      const uint64_t k = keys_[slot];
      if (k == key) return true;
      if (k == kEmpty) return false;
      slot = (slot + 1) & mask_;
    }
  }
  void Clear() {
    for (uint32_t s : used_) keys_[s] = kEmpty;
    used_.clear();
    size_ = 0;
  }
  size_t size() const { return size_; }

 private:
  size_t Hash(uint64_t key) const {
    return static_cast<size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
  }
  void Resize(size_t log2) {
    keys_.assign(size_t{1} << log2, kEmpty);
    values_.assign(size_t{1} << log2, 0);
    mask_ = (size_t{1} << log2) - 1;
    shift_ = 64 - static_cast<unsigned>(log2);
    log2_ = log2;
    used_.clear();
    size_ = 0;
  }
  void Grow() {
    std::vector<uint64_t> old_keys;
    std::vector<uint32_t> old_values;
    std::vector<uint32_t> old_used;
    old_keys.swap(keys_);
    old_values.swap(values_);
    old_used.swap(used_);
    Resize(log2_ + 1);
    for (uint32_t s : old_used) {
      bool inserted = false;
      FindOrInsert(old_keys[s], old_values[s], &inserted);
    }
  }

  std::vector<uint64_t> keys_;
  std::vector<uint32_t> values_;
  std::vector<uint32_t> used_;
  size_t mask_ = 0;
  unsigned shift_ = 48;
  size_t log2_ = 16;
  size_t size_ = 0;
};

struct VoxelSums {
  uint64_t key = 0;  // packed OcTreeKey
  uint32_t count = 0;
  uint32_t sum_r = 0, sum_g = 0, sum_b = 0;  // exact integer colour sums
  double sum_z = 0;                          // [m]
};

struct LabelRun {
  BlockKey block;
  uint8_t label = 255;
  uint32_t count = 0;
};

class FrameAccumulator {
 public:
  void Clear() {
    occupied_index.Clear();
    voxels.clear();
    free_index.Clear();
    free_keys.clear();
    free_seen_through.clear();
    label_runs.clear();
    last_key = KeyIndex::kEmpty;
    last_slot = 0;
  }
  // Adds one point of voxel `key` with colour and elevation z [m].
  void AddPoint(uint64_t key, uint8_t r, uint8_t g, uint8_t b, double z) {
    if (key != last_key) {
      bool inserted = false;
      last_slot = occupied_index.FindOrInsert(key, static_cast<uint32_t>(voxels.size()), &inserted);
      if (inserted) {
        VoxelSums v;
        v.key = key;
        voxels.push_back(v);
      }
      last_key = key;
    }
    VoxelSums& v = voxels[last_slot];
    ++v.count;
    v.sum_r += r;
    v.sum_g += g;
    v.sum_b += b;
    v.sum_z += z;
  }
  // A free-space observation of voxel `key`: on a ray (ray casting) or, `seen_through`, by the
  // projection test (free_space.prob_miss); a voxel with both gets the projection's update.
  void AddFree(uint64_t key, bool seen_through = false) {
    bool inserted = false;
    const uint32_t slot = free_index.FindOrInsert(key, static_cast<uint32_t>(free_keys.size()), &inserted);
    if (inserted) {
      free_keys.push_back(key);
      free_seen_through.push_back(seen_through ? 1 : 0);
    } else if (seen_through) {
      free_seen_through[slot] = 1;
    }
  }
  void AddLabel(const BlockKey& block, uint8_t label) {
    if (!label_runs.empty() && label_runs.back().label == label && label_runs.back().block == block) {
      ++label_runs.back().count;
      return;
    }
    label_runs.push_back(LabelRun{block, label, 1});
  }

  KeyIndex occupied_index{16};
  std::vector<VoxelSums> voxels;
  KeyIndex free_index{16};
  std::vector<uint64_t> free_keys;
  std::vector<uint8_t> free_seen_through;  // per free_keys entry: 1 = by the projection test
  std::vector<LabelRun> label_runs;
  uint64_t last_key = KeyIndex::kEmpty;
  uint32_t last_slot = 0;
};

}  // namespace octree
}  // namespace terrain
