#pragma once
// How N classifier replicas share the SHARD_COUNT (64) virtual shards of the map regions, and
// who takes over the shards of a dead replica. Pure arithmetic, no DDS. The shard of a region
// is map_types::ShardOf (terrain/map_types/shard.h).
//
// Base assignment: replica i of N owns the contiguous range
//   [floor(i * S / N), floor((i + 1) * S / N) - 1]            (S = 64 shards)
// Take-over: the shards of a dead replica go to the first live replica after it in ring
// order (i + 1, i + 2, ... mod N), so every shard has exactly one owner while one replica lives
// and the assignment depends only on the set of live replicas (all replicas agree on it).
// A replica's owned shards can then be several ranges; its reader's content filter is their
// OR: "(shard >= %0 AND shard <= %1) OR (shard >= %2 AND shard <= %3) ...".
#include <cstdint>
#include <string>
#include <vector>

#include "terrain/transport/subscriber.h"

namespace terrain {
namespace classifier_node {

// Shards [first, last], inclusive.
struct ShardRange {
  uint32_t first = 0;
  uint32_t last = 0;
  bool operator==(const ShardRange& o) const { return first == o.first && last == o.last; }
  bool operator!=(const ShardRange& o) const { return !(*this == o); }
  uint32_t size() const { return last - first + 1; }
};

// Base range of replica `index` of `count`; throws std::invalid_argument unless
// 0 <= index < count <= shard_count.
ShardRange BaseRange(int index, int count, uint32_t shard_count = 64);

// Shards owned by replica `index` when alive[j] says which replicas live (alive[index] is
// taken as true): its base range plus the base ranges of the dead replicas it succeeds,
// merged and sorted. Throws std::invalid_argument for alive.size() != count.
std::vector<ShardRange> OwnedRanges(int index, int count, const std::vector<bool>& alive,
                                    uint32_t shard_count = 64);

// Shards in [0, shard_count) not in `ranges` (sorted, merged).
std::vector<ShardRange> Complement(const std::vector<ShardRange>& ranges,
                                   uint32_t shard_count = 64);

bool Contains(const std::vector<ShardRange>& ranges, uint32_t shard);
uint32_t ShardCount(const std::vector<ShardRange>& ranges);  // number of shards covered
std::string ToString(const std::vector<ShardRange>& ranges);  // "0-31,48-63"

// Content filter selecting exactly the shards of `ranges` (empty expression when `ranges`
// covers every shard: no filter needed). Throws std::invalid_argument for empty `ranges`.
transport::ContentFilter ShardFilter(const std::vector<ShardRange>& ranges,
                                     uint32_t shard_count = 64);

}  // namespace classifier_node
}  // namespace terrain
