#pragma once
// The grid server's announcement of the map it has published, so that a client can tell the
// whole map from part of it (a planner that starts while the transient-local tiles are still
// arriving must not plan on half of them).
//
// After every publication of tiles, terrain-grid sets two counters of its heartbeat:
//   map_tiles          tiles published so far (distinct keys)
//   map_tile_versions  the sum of their newest published versions
// Tile versions only grow and one reliable writer delivers the tiles in order, so a client
// that holds at least map_tiles tiles whose versions sum to at least map_tile_versions holds
// every tile at least as new as at that heartbeat.
#include <cstdint>
#include <map>
#include <utility>

namespace terrain {
namespace grid_node {

inline constexpr const char* kGridServiceName = "terrain-grid";
inline constexpr const char* kMapTilesCounter = "map_tiles";
inline constexpr const char* kMapTileVersionsCounter = "map_tile_versions";

// The newest version of every tile seen, and their sum.
class TileVersionLedger {
 public:
  // Records version `version` of tile (x, y), keeping the newest; true when it was newer.
  bool Note(int32_t x, int32_t y, uint64_t version);
  uint64_t tiles() const { return versions_.size(); }
  uint64_t version_sum() const { return version_sum_; }

 private:
  std::map<std::pair<int32_t, int32_t>, uint64_t> versions_;
  uint64_t version_sum_ = 0;
};

// How much of the announced map a client holds.
struct MapCompleteness {
  bool announced = false;              // a terrain-grid heartbeat with both counters arrived
  uint64_t announced_tiles = 0;        // from the newest such heartbeat
  uint64_t announced_version_sum = 0;  // from the newest such heartbeat
  uint64_t tiles = 0;                  // held by the client
  uint64_t version_sum = 0;            // of the tiles held by the client

  bool complete() const {
    return announced && tiles >= announced_tiles && version_sum >= announced_version_sum;
  }
};

}  // namespace grid_node
}  // namespace terrain
