#pragma once
// The terrain-planner node: plan requests in, plan results and progress out, over the grid
// that a GridClient reconstructs from terrain/grid_tiles.
//
// Requests and results travel on keyed transient-local topics (key: request_id): a planner
// that starts late still sees pending requests, and a client that connects late still gets
// the result. A request that already has a result (from this node or any other replica) is
// not planned again. One request is planned at a time (queued in arrival order); PlanCancel
// with its id stops it (status cancelled).
//
// Replicas (options.replica: index i of count N): the request with FNV-1a hash h of its
// request_id belongs to replica h mod N, or, while that replica is dead (no heartbeat for
// peer_timeout_s, see terrain/service/replica_watch.h), to the next live replica in ring
// order. Every replica reads every request and every result, so when a peer dies its
// successor plans the peer's unanswered requests (also the one it was planning) and
// re-publishes the results the dead peer had published (their DDS durability went with its
// writer). A result from another replica for a request queued here removes it from the
// queue; one for the request being planned here stops it without publishing.
//
// Re-planning (PlanOptions.replan): after its answer such a request stays watched on the
// replica that answered. Every replan_check_period_s the node compares the versions of the
// watched grid tiles (TileWatch: along the answered path, or the whole map) with those when its
// last plan started (a change while it ran counts); when one went up and replan_min_interval_s has passed since that plan ended, the
// request is queued again and planned on the map as it is now, from the same start to the same
// goal. Each answer is published with the next revision. PlanCancel ends the watch (a re-plan
// that is running stops and publishes nothing: the last answer stays). At most
// max_watched_requests are watched; a result dropped by kept_results ends its watch too.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <terrain_idl/terrain_plan.h>

#include "services/planner/planner_service_options.pb.h"
#include "terrain/planner/planning_session.h"
#include "terrain/planner_node/tile_watch.h"
#include "terrain/service/replica_watch.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace grid {
class ElevationGrid;
}  // namespace grid

namespace planner_node {

inline constexpr const char* kServiceName = "terrain-planner";

uint64_t RequestHash(const std::string& request_id);

// The replica that answers `request_id` among `alive.size()` replicas of which alive[j] live;
// -1 when none lives.
int OwnerOf(const std::string& request_id, const std::vector<bool>& alive);

// Throws std::invalid_argument for replica options out of range (index >= count...).
void ValidateServiceOptions(const planner::PlannerServiceOptions& options);

// What the planner knows of how much of the map it holds (in terrain-planner: from
// grid_node::GridClient, see terrain/grid_node/map_announcement.h).
struct MapProgress {
  uint64_t tile_samples = 0;     // tile samples received so far
  bool announced = false;        // terrain-grid announced its map in its heartbeat
  bool complete = false;         // every announced tile is held, at least at its announced version
  uint64_t tiles = 0;            // tiles held
  uint64_t announced_tiles = 0;  // tiles announced
};

class PlannerNode {
 public:
  // `grid` is read while tiles keep arriving (thread-safe reads); it must outlive the node.
  // `map_progress` (may be empty) tells how much of the map has arrived: the first plan waits
  // until the grid's announced map is complete, or, without an announcement within
  // options.map_announcement_wait_s, until no tile sample arrived for options.map_settle_s; at
  // most options.map_wait_s. Replica index and
  // count come from options.replica(); `status` gets the replica counters peers watch.
  PlannerNode(transport::Bus& bus, const planner::PlannerServiceOptions& options,
              const planner::PlanningSession& session, const grid::ElevationGrid& grid,
              service::ServiceStatus& status, std::function<MapProgress()> map_progress = {});
  ~PlannerNode();

  uint64_t answered() const { return answered_.load(); }
  uint64_t taken_over() const { return taken_over_.load(); }
  uint64_t replanned() const { return replanned_.load(); }  // re-plans published
  size_t watched();                                          // requests watched for re-planning

 private:
  void OnRequest(const msg::plan::PlanRequest& request);
  void OnResult(const msg::plan::PlanResult& result);
  void OnCancel(const msg::plan::PlanCancel& cancel);
  void Run();
  // Before the first plan: waits for the announced map to be complete (or, without an
  // announcement, for the tiles to stop arriving for map_settle_s) and, with replicas, for every
  // peer to be heard or its start-up grace to pass; at most map_wait_s, or until stop or cancel.
  void WaitForInitialMap();
  void Watch();
  // Queues `id` (from open_) for planning; mutex_ held.
  void TakeLocked(const std::string& id);
  // Publishes a report of this node (not when superseded by another replica's result) as
  // revision `revision` of its request.
  void Publish(const planner::PlanReport& report, uint32_t revision = 0);
  // Queues watched requests whose tiles changed (PlanOptions.replan), until stop.
  void ReplanLoop();
  // After a plan of `request` (revision `revision`) that ended with `report`: starts, renews or
  // ends its watch; `at_start` holds the tile versions when that plan started (so that tiles
  // that changed while it ran count as changed). mutex_ held.
  void UpdateWatchLocked(const msg::plan::PlanRequest& request, const planner::PlanReport& report,
                         uint32_t revision, const TileWatch& at_start);
  // Ends the watch of `id` (watched_ and watch_order_); false when it had none. mutex_ held.
  bool EndWatchLocked(const std::string& id);
  // Writes a result and unregisters our oldest beyond options_.kept_results(). Throws
  // TransportError when the write fails (an unregistration error is only reported). Not under
  // mutex_.
  void WriteResult(const msg::plan::PlanResult& result);

  planner::PlannerServiceOptions options_;
  const planner::PlanningSession& session_;
  const grid::ElevationGrid& grid_;
  service::ServiceStatus& status_;
  std::function<MapProgress()> map_progress_;
  bool initial_map_ = false;  // WaitForInitialMap has seen the map settle (Run thread only)
  int replica_index_, replica_count_;
  uint64_t instance_id_;

  std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::string, msg::plan::PlanRequest> open_;  // requests without a result yet (any owner)
  std::set<std::string> taken_;                    // queued, running or answered here
  std::set<std::string> answered_ids_;             // a result was seen or published
  std::set<std::string> cancelled_ids_;            // cancelled before any result
  // Results published by other replicas, kept to re-publish when their publisher dies; the
  // newest options_.kept_results(), in arrival order in foreign_order_.
  std::map<std::string, msg::plan::PlanResult> foreign_results_;
  std::deque<std::string> foreign_order_;
  // The ids of our own published results, oldest first (at most options_.kept_results()).
  std::deque<std::string> published_order_;
  std::deque<std::string> queue_;
  // Requests kept open for re-planning (PlanOptions.replan), oldest first in watch_order_.
  struct Watched {
    msg::plan::PlanRequest request;
    TileWatch tiles;                                // versions when its last plan started
    uint32_t revision = 0;                          // of its last published answer
    std::chrono::steady_clock::time_point planned;  // when its last plan ended
    bool queued = false;                            // a re-plan is queued or running
  };
  std::map<std::string, Watched> watched_;
  std::deque<std::string> watch_order_;
  std::vector<bool> alive_;  // the peers' liveness as last seen by Watch
  std::string running_;
  std::atomic<bool> cancel_{false};
  std::atomic<bool> superseded_{false};  // another replica answered the running request
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> answered_{0};
  std::atomic<uint64_t> taken_over_{0};
  std::atomic<uint64_t> replanned_{0};
  std::condition_variable replan_wake_;  // wakes ReplanLoop to stop

  transport::Publisher<msg::plan::PlanResult> results_;
  transport::Publisher<msg::plan::PlanProgress> progress_;
  std::unique_ptr<service::ReplicaWatch> watch_;
  std::unique_ptr<transport::Subscriber<msg::plan::PlanResult>> result_reader_;
  std::unique_ptr<transport::Subscriber<msg::plan::PlanRequest>> requests_;
  std::unique_ptr<transport::Subscriber<msg::plan::PlanCancel>> cancels_;
  std::thread worker_;
  std::thread watcher_;
  std::thread replanner_;
};

}  // namespace planner_node
}  // namespace terrain
