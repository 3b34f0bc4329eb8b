#include "terrain/grid_node/map_announcement.h"

namespace terrain {
namespace grid_node {

bool TileVersionLedger::Note(int32_t x, int32_t y, uint64_t version) {
  const auto [it, inserted] = versions_.emplace(std::make_pair(x, y), version);
  if (inserted) {
    version_sum_ += version;
    return true;
  }
  if (version <= it->second) return false;
  version_sum_ += version - it->second;
  it->second = version;
  return true;
}

}  // namespace grid_node
}  // namespace terrain
