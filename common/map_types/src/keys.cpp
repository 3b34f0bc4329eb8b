#include "terrain/map_types/keys.h"

namespace terrain {
namespace map_types {
namespace {

std::string Triple(int32_t x, int32_t y, int32_t z) {
  return "(" + std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(z) + ")";
}

}  // namespace

std::string ToString(const BlockKey& key) { return Triple(key.x, key.y, key.z); }
std::string ToString(const RegionKey& key) { return Triple(key.x, key.y, key.z); }

}  // namespace map_types
}  // namespace terrain
