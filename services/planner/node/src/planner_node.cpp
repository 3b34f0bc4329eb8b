#include "terrain/planner_node/planner_node.h"

#include <chrono>

#include "terrain/core/hash.h"
#include "terrain/core/logging.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/planner_node/conversions.h"

namespace terrain {
namespace planner_node {
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

uint64_t RequestHash(const std::string& request_id) { return Fnv1a64(request_id); }

PlannerNode::PlannerNode(transport::Participant& participant, const planner::PlannerServiceOptions& options,
                         const planner::PlanningSession& session, const grid::ElevationGrid& grid,
                         service::ServiceStatus& status, int replica_index, int replica_count)
    : options_(options), session_(session), grid_(grid), status_(status),
      replica_index_(replica_index), replica_count_(std::max(1, replica_count)),
      results_(participant, transport::topics::kPlanResult),
      progress_(participant, transport::topics::kPlanProgress) {
  worker_ = std::thread([this] { Run(); });
  requests_ = std::make_unique<transport::Subscriber<plan::PlanRequest>>(
      participant, transport::topics::kPlanRequest,
      [this](const plan::PlanRequest& r, const transport::SampleMeta&) { OnRequest(r); });
  cancels_ = std::make_unique<transport::Subscriber<plan::PlanCancel>>(
      participant, transport::topics::kPlanCancel,
      [this](const plan::PlanCancel& c, const transport::SampleMeta&) { OnCancel(c); });
}

PlannerNode::~PlannerNode() {
  requests_.reset();
  cancels_.reset();
  stop_.store(true);
  cancel_.store(true);
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void PlannerNode::OnRequest(const plan::PlanRequest& request) {
  const std::string id = request.request_id().to_string();
  if (static_cast<int>(RequestHash(id) % static_cast<uint64_t>(replica_count_)) != replica_index_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (!seen_.insert(id).second) {
    status_.Add("requests_duplicate");
    return;
  }
  queue_.push_back(request);
  status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
  wake_.notify_one();
}

void PlannerNode::OnCancel(const plan::PlanCancel& cancel) {
  const std::string id = cancel.request_id().to_string();
  std::lock_guard<std::mutex> lock(mutex_);
  if (running_ == id) {
    cancel_.store(true);
    return;
  }
  // Cancelled while queued: answered without planning.
  for (auto it = queue_.begin(); it != queue_.end(); ++it) {
    if (it->request_id().to_string() != id) continue;
    queue_.erase(it);
    planner::PlanReport report;
    report.id = id;
    report.status = planner::PlanStatus::kCancelled;
    report.message = "cancelled before planning";
    Publish(report);
    return;
  }
}

void PlannerNode::Publish(const planner::PlanReport& report) {
  plan::PlanResult result;
  result.header().stamp_ns(NowNs());
  result.header().frame_id("map");
  ToMessage(report, &result);
  try {
    results_.Write(result);
    answered_.fetch_add(1);
    status_.CountWork();
  } catch (const std::exception& e) {
    status_.ReportError(e.what());
  }
}

void PlannerNode::Run() {
  for (;;) {
    plan::PlanRequest request;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stop_.load() || !queue_.empty(); });
      if (stop_.load()) return;
      request = queue_.front();
      queue_.pop_front();
      running_ = request.request_id().to_string();
      cancel_.store(false);
      status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
    }
    // A request that arrives before the map waits (bounded) for the first tiles.
    const auto map_deadline = std::chrono::steady_clock::now() +
                              std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                  std::chrono::duration<double>(options_.map_wait_s()));
    while (grid_.KnownCellCount() == 0 && !stop_.load() && !cancel_.load() &&
           std::chrono::steady_clock::now() < map_deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    planner::PlanQuery query;
    std::string error;
    planner::PlanReport report;
    if (!FromMessage(request, grid_.catalogue(), &query, &error)) {
      report.id = running_;
      report.status = planner::PlanStatus::kInvalidRequest;
      report.message = error;
      status_.Add("requests_invalid");
    } else {
      log::Info("planner") << "request " << query.id << ": (" << query.start.x() << ", " << query.start.y()
                           << ") -> (" << query.goal.x() << ", " << query.goal.y() << ")"
                           << (query.geometric_only ? ", geometry only" : "")
                           << (query.full_plan ? ", full plan" : ", A* only");
      auto last = std::chrono::steady_clock::now();
      const auto period = std::chrono::duration<double>(options_.progress_period_s());
      query.progress = [&](const rrt::GuidedProgress& p) {
        const auto now = std::chrono::steady_clock::now();
        if (now - last < period) return;
        last = now;
        plan::PlanProgress progress;
        progress.header().stamp_ns(NowNs());
        progress.request_id(query.id);
        progress.status(plan::PLAN_IN_PROGRESS);
        progress.iterations(static_cast<uint32_t>(p.iterations));
        progress.distance_covered_m(p.distance_covered);
        progress.distance_total_m(p.total_distance);
        try {
          progress_.Write(progress);
        } catch (const std::exception&) {
        }
      };
      report = session_.Plan(grid_, query, &cancel_);
    }
    log::Info("planner") << "request " << report.id << ": " << planner::PlanStatusName(report.status) << ", "
                         << report.statistics.length_m << " m, " << report.planning_time_s << " s"
                         << (report.message.empty() ? "" : ": " + report.message);
    Publish(report);
    std::lock_guard<std::mutex> lock(mutex_);
    running_.clear();
  }
}

}  // namespace planner_node
}  // namespace terrain
