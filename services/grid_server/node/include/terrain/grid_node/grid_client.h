#pragma once
// Client side of the grid service, for the planner and tools:
//   GridClient       subscribes terrain/grid_tiles (transient local: a client that starts late
//                    receives every tile at its latest version) and reconstructs the grid
//                    with ElevationGrid::ApplyTile, so out-of-order, duplicated and older
//                    tiles never overwrite newer ones (counted per outcome).
//                    It also follows terrain-grid's heartbeat announcement of the map
//                    (map_announcement.h): Completeness() tells whether the client holds all
//                    of it.
//   GridQueryClient  sends a GridQueryRequest and waits for the reply with its client_id and
//                    request_id (other clients' replies are ignored).
// The header includes no DDS header.
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/types.h"
#include "terrain/grid_node/map_announcement.h"
#include "terrain/grid_server/grid_query.h"

namespace terrain {
namespace transport {
class Bus;
}  // namespace transport

namespace grid_node {

struct GridClientStats {
  uint64_t received = 0;
  uint64_t applied = 0;
  uint64_t duplicate = 0;
  uint64_t stale = 0;
  uint64_t invalid = 0;
};

class GridClient {
 public:
  // Called on the DDS listener thread after every tile sample (keep it short).
  using TileCallback =
      std::function<void(const grid::TileRaster& tile, const grid::TileApplyResult& outcome)>;
  // `options`: the service's grid options (resolution, tile size, catalogue must match the
  // tiles; tiles that do not match are counted invalid). Throws std::invalid_argument for bad
  // options, transport::TransportError when the reader cannot be created.
  GridClient(transport::Bus& bus, const grid::ElevationGridOptions& options,
             TileCallback callback = {});
  ~GridClient();
  GridClient(const GridClient&) = delete;
  GridClient& operator=(const GridClient&) = delete;

  // The reconstructed grid (thread-safe reads; it changes while tiles arrive).
  const grid::ElevationGrid& grid() const { return *grid_; }
  // Applies one tile as if it came from the wire (also what the reader callback does).
  grid::TileApplyResult Apply(const grid::TileRaster& tile);
  GridClientStats stats() const;
  // The tiles held against the newest announcement of terrain-grid (any instance).
  MapCompleteness Completeness() const;
  // Waits until `predicate` (evaluated after every tile and every 50 ms) holds; false on timeout.
  bool WaitUntil(const std::function<bool()>& predicate, std::chrono::milliseconds timeout) const;
  size_t MatchedPublishers() const;

 private:
  struct Impl;
  std::unique_ptr<grid::ElevationGrid> grid_;
  TileCallback callback_;
  std::unique_ptr<Impl> impl_;
};

class GridQueryClient {
 public:
  // `client_id` empty: "<host>-<pid>-<counter>".
  GridQueryClient(transport::Bus& bus, std::string client_id = "");
  ~GridQueryClient();
  GridQueryClient(const GridQueryClient&) = delete;
  GridQueryClient& operator=(const GridQueryClient&) = delete;

  // Waits for the service (request reader and reply writer matched); false on timeout.
  bool WaitForService(std::chrono::milliseconds timeout) const;
  // Sends the query (request_id and client_id are filled in) and waits for its reply;
  // nullopt on timeout.
  std::optional<grid_server::GridReply> Query(grid_server::GridQuery query,
                                              std::chrono::milliseconds timeout);
  std::optional<grid_server::GridReply> Query(grid_server::Level level, double min_x,
                                              double min_y, double max_x, double max_y,
                                              std::chrono::milliseconds timeout);
  const std::string& client_id() const { return client_id_; }
  uint64_t foreign_replies() const;  // replies for other clients, ignored

 private:
  struct Impl;
  std::string client_id_;
  uint64_t next_request_ = 1;
  std::unique_ptr<Impl> impl_;
};

}  // namespace grid_node
}  // namespace terrain
