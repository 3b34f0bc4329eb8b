#pragma once
// The terrain-grid node: terrain/voxel_columns -> elevation grid -> changed tiles on
// terrain/grid_tiles (keyed, reliable, transient-local: a late joiner gets every tile at its
// latest version), answers on terrain/grid_query_reply for terrain/grid_query_request,
// snapshots and pictures. DDS callbacks only queue samples; all grid work happens in
// Process() / Shutdown() on the caller's thread (queries included, so a reply always reflects
// every sample processed before it).
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <utility>
#include <mutex>

#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_grid.h>

#include "services/grid_server/grid_service_options.pb.h"
#include "terrain/grid_server/grid_core.h"
#include "terrain/grid_node/map_announcement.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace grid_node {

// One terrain/voxel_columns sample as queued: the columns and the header stamp (the
// publication time of the newest frame in the region [ns]).
struct ColumnsSample {
  int64_t stamp_ns = 0;  // [ns]
  map_types::VoxelColumns columns;
};

class GridNode {
 public:
  // Restores the snapshot of options.snapshot().directory when there is one (a corrupt one
  // is reported, the grid starts empty) and publishes the restored tiles.
  GridNode(transport::Bus& bus, const grid::GridServiceOptions& options,
           service::ServiceStatus& status);
  ~GridNode();
  GridNode(const GridNode&) = delete;
  GridNode& operator=(const GridNode&) = delete;

  // Applies queued columns, answers queued queries, publishes tiles / writes snapshots and
  // pictures when due. Returns the samples handled.
  size_t Process();
  // Blocks until a sample is queued or `timeout` passes.
  void WaitForWork(std::chrono::milliseconds timeout);
  // Final publication, snapshot and pictures (idempotent).
  void Shutdown();

  grid_server::GridCore& core() { return core_; }
  uint64_t columns_applied() const { return columns_applied_; }
  uint64_t tiles_published() const { return tiles_published_; }
  uint64_t queries_answered() const { return queries_answered_; }

 private:
  void PublishTiles();
  void NoteSourceStamp(const ColumnsSample& sample);
  void WriteSnapshot(const char* why);
  void WritePictures(const char* why);

  grid::GridServiceOptions options_;
  service::ServiceStatus& status_;
  grid_server::GridCore core_;
  transport::Publisher<msg::grid::GridTile> tiles_pub_;
  transport::Publisher<msg::grid::GridQueryReply> reply_pub_;
  std::unique_ptr<transport::Subscriber<msg::blocks::VoxelColumns>> columns_sub_;
  std::unique_ptr<transport::Subscriber<msg::grid::GridQueryRequest>> query_sub_;

  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<ColumnsSample> columns_queue_;
  std::deque<grid_server::GridQuery> query_queue_;

  // Per tile to publish: the newest source stamp of the columns that changed it [ns] - the
  // octree's stamp, the publication time of the newest frame - published as the tile's header
  // stamp, so a subscriber measures the frame-to-tile latency. Tiles without one: now.
  std::map<std::pair<int32_t, int32_t>, int64_t> tile_source_ns_;
  bool tiles_pending_ = false;
  bool snapshot_pending_ = false;
  bool pictures_pending_ = false;
  bool shut_down_ = false;
  uint64_t sequence_ = 0;
  uint64_t columns_applied_ = 0;
  uint64_t tiles_published_ = 0;
  TileVersionLedger published_;  // announced in the heartbeat (map_announcement.h)
  uint64_t queries_answered_ = 0;
  std::chrono::steady_clock::time_point last_publish_;
  std::chrono::steady_clock::time_point last_snapshot_;
  std::chrono::steady_clock::time_point last_pictures_;
};

}  // namespace grid_node
}  // namespace terrain
