#include "terrain/grid_node/grid_node.h"

#include <algorithm>
#include <string>

#include "terrain/core/logging.h"
#include "terrain/grid_node/conversions.h"

namespace terrain {
namespace grid_node {
namespace {

using grid_server::ColumnsOutcome;
using grid_server::GridQuery;
using grid_server::GridReply;
using grid_server::QueryStatus;

constexpr const char* kLog = "grid";
// Tile versions a restarted node skips above the newest restored one.
constexpr uint64_t kVersionsPerRestart = uint64_t{1} << 16;

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

const char* StatusName(ColumnsOutcome::Status s) {
  switch (s) {
    case ColumnsOutcome::Status::kApplied: return "applied";
    case ColumnsOutcome::Status::kDuplicate: return "duplicate";
    case ColumnsOutcome::Status::kStale: return "stale";
    case ColumnsOutcome::Status::kInvalid: return "invalid";
  }
  return "?";
}

}  // namespace

GridNode::GridNode(transport::Bus& bus, const grid::GridServiceOptions& options,
                   service::ServiceStatus& status)
    : options_(options), status_(status), core_(options),
      tiles_pub_(bus, transport::topics::kGridTiles),
      reply_pub_(bus, transport::topics::kGridQueryReply) {
  last_publish_ = last_snapshot_ = last_pictures_ = std::chrono::steady_clock::now();
  try {
    const size_t restored = core_.RestoreSnapshot();
    if (restored > 0) {
      log::Info(kLog) << "restored " << restored << " tiles (" << core_.known_cells()
                      << " known cells) from " << core_.snapshot_path();
      status_.Add("tiles_restored", restored);
      tiles_pending_ = true;
    }
  } catch (const std::exception& e) {
    status_.ReportError(e.what());
    log::Error(kLog) << "snapshot not restored, starting empty: " << e.what();
  }
  // Tile versions continue above anything this service may have published before a restart:
  // the planner and other clients keep the newest version of a tile, and a run that ended
  // without its shutdown snapshot (an abort) had published versions above the snapshot's. A
  // restored tile with an older version would be stale there, and the next change of it too.
  // The floor: 65536 above the newest restored version (what a tile may have changed since
  // the snapshot), and at least the wall clock in s shifted by 16 bits (a run without a
  // snapshot: fewer than 65536 changes of a tile per second it ran). The heartbeat's sum of
  // tile versions stays below 2^64 up to 150 000 tiles. Restored tiles go out again with it.
  uint64_t floor = static_cast<uint64_t>(NowNs() / 1000000000) << 16;
  for (const grid::TileIndex& key : core_.grid().TileKeys()) {
    floor = std::max(floor, core_.grid().TileVersion(key) + kVersionsPerRestart);
  }
  core_.grid().AdvanceVersions(floor);
  tiles_pending_ = true;
  PublishTiles();
  columns_sub_ = std::make_unique<transport::Subscriber<msg::blocks::VoxelColumns>>(
      bus, transport::topics::kVoxelColumns,
      [this](const msg::blocks::VoxelColumns& m, const transport::SampleMeta&) {
        ColumnsSample d{m.header().stamp_ns(), FromMessage(m)};
        {
          std::lock_guard<std::mutex> lock(mutex_);
          columns_queue_.push_back(std::move(d));
          status_.SetQueueDepth(static_cast<uint32_t>(columns_queue_.size() + query_queue_.size()));
        }
        cv_.notify_one();
      });
  query_sub_ = std::make_unique<transport::Subscriber<msg::grid::GridQueryRequest>>(
      bus, transport::topics::kGridQueryRequest,
      [this](const msg::grid::GridQueryRequest& m, const transport::SampleMeta&) {
        GridQuery d = FromMessage(m);
        {
          std::lock_guard<std::mutex> lock(mutex_);
          query_queue_.push_back(std::move(d));
        }
        cv_.notify_one();
      });
}

GridNode::~GridNode() {
  query_sub_.reset();
  columns_sub_.reset();
}

void GridNode::WaitForWork(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_for(lock, timeout, [this] { return !columns_queue_.empty() || !query_queue_.empty(); });
}

size_t GridNode::Process() {
  // Every writer of the voxel columns lost (a cut link): a new reader, see
  // transport::Subscriber::RenewIfWritersLost.
  if (columns_sub_->RenewIfWritersLost()) {
    status_.Set("columns_reader_renewals", columns_sub_->renewals());
    log::Warn(kLog) << "every writer of the voxel columns was lost: a new reader takes the current columns "
                       "once they are back";
  }
  std::deque<ColumnsSample> columns;
  std::deque<GridQuery> queries;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    columns.swap(columns_queue_);
    queries.swap(query_queue_);
    status_.SetQueueDepth(0);
  }
  for (const ColumnsSample& c : columns) {
    const ColumnsOutcome r = core_.ApplyColumns(c.columns);
    status_.Add(std::string("columns_") + StatusName(r.status));
    if (r.unknown_class_labels > 0) status_.Add("unknown_class_labels", r.unknown_class_labels);
    if (r.status == ColumnsOutcome::Status::kApplied) {
      ++columns_applied_;
      status_.CountWork();
      if (r.cells_changed > 0) {
        tiles_pending_ = snapshot_pending_ = pictures_pending_ = true;
        NoteSourceStamp(c);
      }
    } else if (r.status == ColumnsOutcome::Status::kInvalid) {
      const std::string what = "voxel columns of region " + map_types::ToString(c.columns.region) +
                               " rejected: " + r.message;
      status_.ReportError(what);
      log::Warn(kLog) << what;
    } else if (r.status == ColumnsOutcome::Status::kStale) {
      log::Debug(kLog) << "voxel columns of region " << map_types::ToString(c.columns.region)
                       << " ignored: " << r.message;
    }
  }
  // Queries after the columns that arrived before them: the reply reflects those samples.
  if (tiles_pending_ && !queries.empty()) PublishTiles();
  for (const GridQuery& q : queries) {
    const GridReply reply = core_.Answer(q);
    if (reply.status == QueryStatus::kInvalid) {
      status_.Add("queries_invalid");
      log::Warn(kLog) << "query " << q.request_id << " of '" << q.client_id << "' invalid: " << reply.message;
    }
    msg::grid::GridQueryReply message;
    ToMessage(reply, NowNs(), sequence_++, &message);
    try {
      reply_pub_.Write(message);
      ++queries_answered_;
      status_.Add("queries_answered");
    } catch (const std::exception& e) {
      status_.ReportError(e.what());
      log::Error(kLog) << "reply to query " << q.request_id << " not sent: " << e.what();
    }
  }
  if (tiles_pending_ && SecondsSince(last_publish_) >= options_.publish().min_period_s()) PublishTiles();
  if (snapshot_pending_ && core_.snapshots_enabled() && options_.snapshot().period_s() > 0 &&
      SecondsSince(last_snapshot_) >= options_.snapshot().period_s()) {
    WriteSnapshot("periodic");
  }
  if (pictures_pending_ && !options_.pictures().directory().empty() &&
      options_.pictures().period_s() > 0 &&
      SecondsSince(last_pictures_) >= options_.pictures().period_s()) {
    WritePictures("periodic");
  }
  return columns.size() + queries.size();
}

void GridNode::NoteSourceStamp(const ColumnsSample& sample) {
  const map_types::VoxelColumns& c = sample.columns;
  if (sample.stamp_ns <= 0 || c.size_x == 0 || c.size_y == 0) return;
  const int64_t tile = core_.grid_options().tile_size();
  auto floor_div = [](int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); };
  const int64_t x0 = floor_div(c.origin_key_x, tile), x1 = floor_div(int64_t{c.origin_key_x} + c.size_x - 1, tile);
  const int64_t y0 = floor_div(c.origin_key_y, tile), y1 = floor_div(int64_t{c.origin_key_y} + c.size_y - 1, tile);
  for (int64_t ty = y0; ty <= y1; ++ty) {
    for (int64_t tx = x0; tx <= x1; ++tx) {
      int64_t& stamp = tile_source_ns_[{static_cast<int32_t>(tx), static_cast<int32_t>(ty)}];
      stamp = std::max(stamp, sample.stamp_ns);
    }
  }
}

void GridNode::PublishTiles() {
  last_publish_ = std::chrono::steady_clock::now();
  tiles_pending_ = false;
  const int64_t stamp = NowNs();
  for (const grid::TileRaster& t : core_.TakeChangedTiles()) {
    msg::grid::GridTile message;
    const auto source = tile_source_ns_.find({t.key.x, t.key.y});
    ToMessage(t, source != tile_source_ns_.end() ? source->second : stamp, sequence_++, &message);
    try {
      tiles_pub_.Write(message);
      ++tiles_published_;
      published_.Note(t.key.x, t.key.y, t.version);
      status_.Add("tiles_published");
    } catch (const std::exception& e) {
      status_.ReportError(e.what());
      log::Error(kLog) << "tile (" << t.key.x << ", " << t.key.y << ") v" << t.version
                       << " not published: " << e.what();
    }
  }
  tile_source_ns_.clear();
  // After the tiles: a client that sees these figures may already hold what they count.
  status_.Set(kMapTilesCounter, published_.tiles());
  status_.Set(kMapTileVersionsCounter, published_.version_sum());
}

void GridNode::WriteSnapshot(const char* why) {
  last_snapshot_ = std::chrono::steady_clock::now();
  snapshot_pending_ = false;
  try {
    core_.WriteSnapshot();
    status_.Add("snapshots_written");
    log::Info(kLog) << why << " snapshot: " << core_.tile_count() << " tiles in " << core_.snapshot_path();
  } catch (const std::exception& e) {
    // The previous snapshot file is intact (WriteGridSnapshot writes a temporary file and
    // renames it); try again at the next period, whether the grid changes or not.
    snapshot_pending_ = true;
    status_.Add("snapshot_errors");
    status_.ReportError(std::string("snapshot failed: ") + e.what());
    log::Error(kLog) << why << " snapshot failed (the previous one is kept): " << e.what();
  }
}

void GridNode::WritePictures(const char* why) {
  last_pictures_ = std::chrono::steady_clock::now();
  pictures_pending_ = false;
  try {
    const auto files = core_.WritePictures(options_.pictures().directory());
    status_.Add("pictures_written", files.size());
    log::Info(kLog) << why << " pictures: " << files.size() << " PNGs in " << options_.pictures().directory();
  } catch (const std::exception& e) {
    status_.ReportError(e.what());
    log::Error(kLog) << "pictures failed: " << e.what();
  }
}

void GridNode::Shutdown() {
  if (shut_down_) return;
  shut_down_ = true;
  Process();
  PublishTiles();
  if (core_.snapshots_enabled()) WriteSnapshot("shutdown");
  if (!options_.pictures().directory().empty()) WritePictures("shutdown");
  tiles_pub_.WaitForAcknowledgments(std::chrono::milliseconds(
      static_cast<int64_t>(options_.publish().shutdown_ack_timeout_s() * 1000)));
}

}  // namespace grid_node
}  // namespace terrain
