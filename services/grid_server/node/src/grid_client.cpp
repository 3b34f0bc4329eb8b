#include "terrain/grid_node/grid_client.h"

#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <map>
#include <mutex>

#include <terrain_idl/terrain_system.h>

#include "terrain/grid_node/conversions.h"
#include "terrain/service/heartbeat.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace grid_node {

struct GridClient::Impl {
  mutable std::mutex mutex;
  mutable std::condition_variable cv;
  GridClientStats stats;
  TileVersionLedger held;           // the tiles applied here
  MapCompleteness announcement;     // announced_* fields only
  std::unique_ptr<transport::Subscriber<msg::grid::GridTile>> tiles;
  std::unique_ptr<transport::Subscriber<msg::system::Heartbeat>> heartbeats;
};

GridClient::GridClient(transport::Bus& bus, const grid::ElevationGridOptions& options,
                       TileCallback callback)
    : grid_(std::make_unique<grid::ElevationGrid>(options)), callback_(std::move(callback)), impl_(std::make_unique<Impl>()) {
  impl_->tiles = std::make_unique<transport::Subscriber<msg::grid::GridTile>>(
      bus, transport::topics::kGridTiles,
      [this](const msg::grid::GridTile& m, const transport::SampleMeta&) {
        const grid::TileRaster d = FromMessage(m);
        const grid::TileApplyResult r = Apply(d);
        if (callback_) callback_(d, r);
      });
  impl_->heartbeats = std::make_unique<transport::Subscriber<msg::system::Heartbeat>>(
      bus, transport::topics::kHeartbeat, [this](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
        uint64_t tiles = 0, version_sum = 0;
        if (h.service() != kGridServiceName || !service::HeartbeatCounter(h, kMapTilesCounter, &tiles) ||
            !service::HeartbeatCounter(h, kMapTileVersionsCounter, &version_sum)) {
          return;
        }
        {
          std::lock_guard<std::mutex> lock(impl_->mutex);
          impl_->announcement.announced = true;
          impl_->announcement.announced_tiles = tiles;
          impl_->announcement.announced_version_sum = version_sum;
        }
        impl_->cv.notify_all();
      });
}

GridClient::~GridClient() {
  impl_->heartbeats.reset();
  impl_->tiles.reset();
}

grid::TileApplyResult GridClient::Apply(const grid::TileRaster& tile) {
  const grid::TileApplyResult r = grid_->ApplyTile(tile);
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    ++impl_->stats.received;
    switch (r.status) {
      case grid::TileApplyStatus::kApplied:
        ++impl_->stats.applied;
        impl_->held.Note(tile.key.x, tile.key.y, tile.version);
        break;
      case grid::TileApplyStatus::kDuplicate: ++impl_->stats.duplicate; break;
      case grid::TileApplyStatus::kStale: ++impl_->stats.stale; break;
      case grid::TileApplyStatus::kInvalid: ++impl_->stats.invalid; break;
    }
  }
  impl_->cv.notify_all();
  return r;
}

GridClientStats GridClient::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

MapCompleteness GridClient::Completeness() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  MapCompleteness c = impl_->announcement;
  c.tiles = impl_->held.tiles();
  c.version_sum = impl_->held.version_sum();
  return c;
}

bool GridClient::WaitUntil(const std::function<bool()>& predicate,
                           std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::unique_lock<std::mutex> lock(impl_->mutex);
  while (true) {
    lock.unlock();
    if (predicate()) return true;
    lock.lock();
    if (std::chrono::steady_clock::now() >= deadline) return false;
    impl_->cv.wait_for(lock, std::chrono::milliseconds(50));
  }
}

size_t GridClient::MatchedPublishers() const { return impl_->tiles->MatchedPublishers(); }

struct GridQueryClient::Impl {
  std::mutex mutex;
  std::condition_variable cv;
  std::map<uint64_t, grid_server::GridReply> replies;
  std::atomic<uint64_t> foreign{0};
  std::unique_ptr<transport::Publisher<msg::grid::GridQueryRequest>> requests;
  std::unique_ptr<transport::Subscriber<msg::grid::GridQueryReply>> reply_sub;
};

GridQueryClient::GridQueryClient(transport::Bus& bus, std::string client_id)
    : client_id_(std::move(client_id)), impl_(std::make_unique<Impl>()) {
  if (client_id_.empty()) {
    static std::atomic<uint64_t> counter{0};
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    client_id_ = std::string(host) + "-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
  }
  impl_->requests = std::make_unique<transport::Publisher<msg::grid::GridQueryRequest>>(
      bus, transport::topics::kGridQueryRequest);
  impl_->reply_sub = std::make_unique<transport::Subscriber<msg::grid::GridQueryReply>>(
      bus, transport::topics::kGridQueryReply,
      [this](const msg::grid::GridQueryReply& m, const transport::SampleMeta&) {
        if (m.client_id() != client_id_) {
          ++impl_->foreign;
          return;
        }
        grid_server::GridReply d = FromMessage(m);
        {
          std::lock_guard<std::mutex> lock(impl_->mutex);
          impl_->replies[d.request_id] = std::move(d);
        }
        impl_->cv.notify_all();
      });
}

GridQueryClient::~GridQueryClient() { impl_->reply_sub.reset(); }

bool GridQueryClient::WaitForService(std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!impl_->requests->WaitForSubscribers(1, timeout)) return false;
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
  return impl_->reply_sub->WaitForPublishers(1, std::max(left, std::chrono::milliseconds(1)));
}

std::optional<grid_server::GridReply> GridQueryClient::Query(grid_server::GridQuery query, std::chrono::milliseconds timeout) {
  query.request_id = next_request_++;
  query.client_id = client_id_;
  msg::grid::GridQueryRequest message;
  ToMessage(query, &message);
  impl_->requests->Write(message);
  std::unique_lock<std::mutex> lock(impl_->mutex);
  if (!impl_->cv.wait_for(lock, timeout, [&] { return impl_->replies.count(query.request_id) > 0; })) {
    return std::nullopt;
  }
  grid_server::GridReply reply = std::move(impl_->replies[query.request_id]);
  impl_->replies.erase(query.request_id);
  return reply;
}

std::optional<grid_server::GridReply> GridQueryClient::Query(grid_server::Level level, double min_x, double min_y, double max_x,
                                                double max_y, std::chrono::milliseconds timeout) {
  return Query(grid_server::BoxQuery(level, min_x, min_y, max_x, max_y), timeout);
}

uint64_t GridQueryClient::foreign_replies() const { return impl_->foreign.load(); }

}  // namespace grid_node
}  // namespace terrain
