#pragma once
// The terrain-planner node: plan requests in, plan results and progress out, over the grid
// that a GridClient reconstructs from terrain/grid_tiles.
//
// Requests and results travel on keyed transient-local topics (key: request_id): a planner
// that starts late still sees pending requests, and a client that connects late still gets
// the result. A request whose result this node already published is not planned again. One
// request is planned at a time (queued in arrival order); PlanCancel with its id stops it
// (status cancelled). Replicas: with replica_count N, replica i answers the requests whose
// FNV-1a hash of request_id modulo N is i.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include <terrain_idl/terrain_plan.h>

#include "services/planner/planner_service_options.pb.h"
#include "terrain/planner/planning_session.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace grid {
class ElevationGrid;
}  // namespace grid

namespace planner_node {

uint64_t RequestHash(const std::string& request_id);

class PlannerNode {
 public:
  // `grid` is read while tiles keep arriving (thread-safe reads); it must outlive the node.
  PlannerNode(transport::Participant& participant, const planner::PlannerServiceOptions& options,
              const planner::PlanningSession& session, const grid::ElevationGrid& grid,
              service::ServiceStatus& status, int replica_index = 0, int replica_count = 1);
  ~PlannerNode();

  uint64_t answered() const { return answered_.load(); }

 private:
  void OnRequest(const plan::PlanRequest& request);
  void OnCancel(const plan::PlanCancel& cancel);
  void Run();
  void Publish(const planner::PlanReport& report);

  planner::PlannerServiceOptions options_;
  const planner::PlanningSession& session_;
  const grid::ElevationGrid& grid_;
  service::ServiceStatus& status_;
  int replica_index_, replica_count_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<plan::PlanRequest> queue_;
  std::set<std::string> seen_;       // queued, running or answered
  std::string running_;
  std::atomic<bool> cancel_{false};
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> answered_{0};
  transport::Publisher<plan::PlanResult> results_;
  transport::Publisher<plan::PlanProgress> progress_;
  std::unique_ptr<transport::Subscriber<plan::PlanRequest>> requests_;
  std::unique_ptr<transport::Subscriber<plan::PlanCancel>> cancels_;
  std::thread worker_;
};

}  // namespace planner_node
}  // namespace terrain
