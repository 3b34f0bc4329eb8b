#include "terrain/classifier_node/sharding.h"

#include "terrain/service/replica_watch.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace terrain {
namespace classifier_node {

ShardRange BaseRange(int index, int count, uint32_t shard_count) {
  if (count < 1 || static_cast<uint32_t>(count) > shard_count || index < 0 || index >= count) {
    throw std::invalid_argument("replica index " + std::to_string(index) + " of " +
                                std::to_string(count) + " replicas is invalid (need 0 <= index < "
                                "count <= " + std::to_string(shard_count) + ")");
  }
  const uint64_t s = shard_count;
  ShardRange r;
  r.first = static_cast<uint32_t>(static_cast<uint64_t>(index) * s / static_cast<uint64_t>(count));
  r.last = static_cast<uint32_t>(static_cast<uint64_t>(index + 1) * s / static_cast<uint64_t>(count)) - 1;
  return r;
}

namespace {

std::vector<ShardRange> Merge(std::vector<ShardRange> ranges) {
  std::sort(ranges.begin(), ranges.end(),
            [](const ShardRange& a, const ShardRange& b) { return a.first < b.first; });
  std::vector<ShardRange> out;
  for (const ShardRange& r : ranges) {
    if (!out.empty() && r.first <= out.back().last + 1) {
      out.back().last = std::max(out.back().last, r.last);
    } else {
      out.push_back(r);
    }
  }
  return out;
}

}  // namespace

std::vector<ShardRange> OwnedRanges(int index, int count, const std::vector<bool>& alive,
                                    uint32_t shard_count) {
  if (alive.size() != static_cast<size_t>(count)) {
    throw std::invalid_argument("liveness of " + std::to_string(alive.size()) +
                                " replicas given for " + std::to_string(count) + " replicas");
  }
  std::vector<ShardRange> ranges = {BaseRange(index, count, shard_count)};
  std::vector<bool> live = alive;
  live[static_cast<size_t>(index)] = true;
  for (int j = 0; j < count; ++j) {
    if (j == index || alive[j]) continue;
    // The first live successor of j in ring order takes j's shards; `index` counts as live.
    if (service::LiveSuccessor(j, live) == index) ranges.push_back(BaseRange(j, count, shard_count));
  }
  return Merge(ranges);
}

std::vector<ShardRange> Complement(const std::vector<ShardRange>& ranges, uint32_t shard_count) {
  std::vector<ShardRange> merged = Merge(ranges);
  std::vector<ShardRange> out;
  uint32_t next = 0;
  for (const ShardRange& r : merged) {
    if (r.first > next) out.push_back({next, r.first - 1});
    next = r.last + 1;
  }
  if (next < shard_count) out.push_back({next, shard_count - 1});
  return out;
}

bool Contains(const std::vector<ShardRange>& ranges, uint32_t shard) {
  for (const ShardRange& r : ranges) {
    if (shard >= r.first && shard <= r.last) return true;
  }
  return false;
}

uint32_t ShardCount(const std::vector<ShardRange>& ranges) {
  uint32_t n = 0;
  for (const ShardRange& r : Merge(ranges)) n += r.size();
  return n;
}

std::string ToString(const std::vector<ShardRange>& ranges) {
  std::ostringstream s;
  for (size_t i = 0; i < ranges.size(); ++i) {
    if (i > 0) s << ",";
    s << ranges[i].first << "-" << ranges[i].last;
  }
  return s.str();
}

transport::ContentFilter ShardFilter(const std::vector<ShardRange>& ranges, uint32_t shard_count) {
  if (ranges.empty()) throw std::invalid_argument("shard filter of no shard range");
  const std::vector<ShardRange> merged = Merge(ranges);
  transport::ContentFilter filter;
  if (merged.size() == 1 && merged[0].first == 0 && merged[0].last + 1 >= shard_count) {
    return filter;  // every shard
  }
  std::ostringstream e;
  for (size_t i = 0; i < merged.size(); ++i) {
    if (i > 0) e << " OR ";
    e << "(shard >= %" << 2 * i << " AND shard <= %" << 2 * i + 1 << ")";
    filter.parameters.push_back(std::to_string(merged[i].first));
    filter.parameters.push_back(std::to_string(merged[i].last));
  }
  filter.expression = e.str();
  return filter;
}

}  // namespace classifier_node
}  // namespace terrain
