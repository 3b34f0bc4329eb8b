#include "terrain/planner_node/planner_node.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "terrain/core/hash.h"
#include "terrain/core/logging.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/planner_node/conversions.h"
#include "terrain/service/heartbeat.h"

namespace terrain {
namespace planner_node {
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

uint64_t RequestHash(const std::string& request_id) { return Fnv1a64(request_id); }

int OwnerOf(const std::string& request_id, const std::vector<bool>& alive) {
  if (alive.empty()) return -1;
  const int base = static_cast<int>(RequestHash(request_id) % static_cast<uint64_t>(alive.size()));
  return service::LiveSuccessor(base, alive);
}

void ValidateServiceOptions(const planner::PlannerServiceOptions& options) {
  const auto& r = options.replica();
  if (r.count() < 1 || r.index() < 0 || r.index() >= r.count()) {
    throw std::invalid_argument("planner replica index " + std::to_string(r.index()) + " of " +
                                std::to_string(r.count()) + " replicas is invalid (need 0 <= index < count)");
  }
  if (!(r.heartbeat_period_s() < r.peer_timeout_s())) {
    throw std::invalid_argument("planner replica.heartbeat_period_s (" + std::to_string(r.heartbeat_period_s()) +
                                " s) must be below replica.peer_timeout_s (" + std::to_string(r.peer_timeout_s()) +
                                " s), or live peers would be taken for dead");
  }
}

PlannerNode::PlannerNode(transport::Bus& bus, const planner::PlannerServiceOptions& options,
                         const planner::PlanningSession& session, const grid::ElevationGrid& grid,
                         service::ServiceStatus& status, std::function<MapProgress()> map_progress)
    : options_(options), session_(session), grid_(grid), status_(status), map_progress_(std::move(map_progress)),
      replica_index_(options.replica().index()), replica_count_(options.replica().count()),
      instance_id_(service::InstanceId(kServiceName)),
      alive_(static_cast<size_t>(std::max(1, options.replica().count())), true),
      results_(bus, transport::topics::kPlanResult),
      progress_(bus, transport::topics::kPlanProgress) {
  ValidateServiceOptions(options_);
  service::AnnounceReplica(status_, replica_index_, replica_count_);
  watch_ = std::make_unique<service::ReplicaWatch>(bus, kServiceName, instance_id_, replica_index_,
                                                   replica_count_,
                                                   std::chrono::duration<double>(options_.replica().peer_timeout_s()));
  worker_ = std::thread([this] { Run(); });
  replanner_ = std::thread([this] { ReplanLoop(); });
  if (replica_count_ > 1) watcher_ = std::thread([this] { Watch(); });
  // Results first: a request that already has one (transient-local, from any replica) is then
  // usually known as answered before it arrives.
  result_reader_ = std::make_unique<transport::Subscriber<msg::plan::PlanResult>>(
      bus, transport::topics::kPlanResult,
      [this](const msg::plan::PlanResult& r, const transport::SampleMeta&) { OnResult(r); });
  requests_ = std::make_unique<transport::Subscriber<msg::plan::PlanRequest>>(
      bus, transport::topics::kPlanRequest,
      [this](const msg::plan::PlanRequest& r, const transport::SampleMeta&) { OnRequest(r); });
  cancels_ = std::make_unique<transport::Subscriber<msg::plan::PlanCancel>>(
      bus, transport::topics::kPlanCancel,
      [this](const msg::plan::PlanCancel& c, const transport::SampleMeta&) { OnCancel(c); });
}

PlannerNode::~PlannerNode() {
  requests_.reset();
  cancels_.reset();
  result_reader_.reset();
  stop_.store(true);
  cancel_.store(true);
  {
    std::lock_guard<std::mutex> lock(mutex_);  // ReplanLoop checks stop_ under it
    wake_.notify_all();
    replan_wake_.notify_all();
  }
  if (worker_.joinable()) worker_.join();
  if (replanner_.joinable()) replanner_.join();
  if (watcher_.joinable()) watcher_.join();
  watch_.reset();
}

size_t PlannerNode::watched() {
  std::lock_guard<std::mutex> lock(mutex_);
  return watched_.size();
}

void PlannerNode::TakeLocked(const std::string& id) {
  if (!taken_.insert(id).second) return;
  queue_.push_back(id);
  status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
  wake_.notify_one();
}

void PlannerNode::OnRequest(const msg::plan::PlanRequest& request) {
  const std::string id = request.request_id().to_string();
  std::lock_guard<std::mutex> lock(mutex_);
  if (taken_.count(id) != 0) {
    status_.Add("requests_duplicate");
    return;
  }
  if (answered_ids_.count(id) != 0 || cancelled_ids_.count(id) != 0) return;
  open_[id] = request;
  if (OwnerOf(id, alive_) == replica_index_) TakeLocked(id);
}

void PlannerNode::OnResult(const msg::plan::PlanResult& result) {
  if (result.planner_instance_id() == instance_id_) return;  // our own sample
  const std::string id = result.request_id().to_string();
  std::lock_guard<std::mutex> lock(mutex_);
  answered_ids_.insert(id);
  open_.erase(id);
  if (foreign_results_.count(id) == 0) foreign_order_.push_back(id);
  foreign_results_[id] = result;
  while (foreign_order_.size() > static_cast<size_t>(options_.kept_results())) {
    foreign_results_.erase(foreign_order_.front());
    foreign_order_.pop_front();
  }
  if (taken_.count(id) == 0) return;
  const auto queued = std::find(queue_.begin(), queue_.end(), id);
  if (queued != queue_.end()) {
    queue_.erase(queued);
    status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
    status_.Add("requests_superseded");
  } else if (running_ == id) {
    superseded_.store(true);
    cancel_.store(true);
  }
}

void PlannerNode::OnCancel(const msg::plan::PlanCancel& cancel) {
  const std::string id = cancel.request_id().to_string();
  planner::PlanReport report;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (EndWatchLocked(id)) {
      // A watched request: the watch ends; its last answer stays (no result is published).
      const auto queued = std::find(queue_.begin(), queue_.end(), id);
      if (queued != queue_.end()) queue_.erase(queued);
      status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
      if (running_ == id) cancel_.store(true);
      status_.Add("replan_watches_cancelled");
      log::Info("planner") << "request " << id << ": re-plan watch cancelled";
      return;
    }
    if (running_ == id) {
      cancel_.store(true);
      return;
    }
    const auto queued = std::find(queue_.begin(), queue_.end(), id);
    if (queued == queue_.end()) {
      // Not ours (yet): never take it over.
      if (open_.erase(id) != 0) cancelled_ids_.insert(id);
      return;
    }
    // Cancelled while queued: answered without planning.
    queue_.erase(queued);
    open_.erase(id);
    status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
    report.id = id;
    report.status = planner::PlanStatus::kCancelled;
    report.message = "cancelled before planning";
  }
  Publish(report);  // not under mutex_: a local reader's callback may run in this thread
}

void PlannerNode::Publish(const planner::PlanReport& report, uint32_t revision) {
  msg::plan::PlanResult result;
  result.header().stamp_ns(NowNs());
  result.header().frame_id("map");
  ToMessage(report, &result);
  result.planner_instance_id(instance_id_);
  result.replica_index(static_cast<uint16_t>(replica_index_));
  result.revision(revision);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    answered_ids_.insert(report.id);
    open_.erase(report.id);
  }
  try {
    WriteResult(result);
    answered_.fetch_add(1);
    status_.CountWork();
  } catch (const std::exception& e) {
    status_.ReportError(e.what());
  }
}

void PlannerNode::WriteResult(const msg::plan::PlanResult& result) {
  results_.Write(result);
  const std::string id = result.request_id().to_string();
  std::vector<std::string> dropped;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto again = std::find(published_order_.begin(), published_order_.end(), id);
    if (again != published_order_.end()) published_order_.erase(again);
    published_order_.push_back(id);
    while (published_order_.size() > static_cast<size_t>(options_.kept_results())) {
      dropped.push_back(published_order_.front());
      published_order_.pop_front();
      // No longer answered: the same request sent again is planned again.
      answered_ids_.erase(dropped.back());
      taken_.erase(dropped.back());
      EndWatchLocked(dropped.back());
    }
  }
  // Not under mutex_ (a local reader's callback may run in this thread).
  for (const std::string& old : dropped) {
    msg::plan::PlanResult key;
    key.request_id(old);
    try {
      results_.Unregister(key);
      status_.Add("results_dropped");
      log::Debug("planner") << "result " << old << " dropped (kept_results " << options_.kept_results() << ")";
    } catch (const std::exception& e) {  // the new result is out; this one stays kept
      status_.ReportError(e.what());
    }
  }
}

void PlannerNode::Watch() {
  const auto period = std::chrono::duration_cast<std::chrono::milliseconds>(
      std::chrono::duration<double>(std::min(0.1, options_.replica().peer_timeout_s() / 5.0)));
  while (!stop_.load()) {
    std::this_thread::sleep_for(period);
    const std::vector<bool> alive = watch_->Alive(std::chrono::steady_clock::now());
    std::vector<msg::plan::PlanResult> republish;
    size_t taken = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (alive == alive_) continue;
      const std::vector<bool> before = alive_;
      alive_ = alive;
      for (const auto& [id, request] : open_) {
        if (taken_.count(id) == 0 && OwnerOf(id, alive_) == replica_index_) {
          TakeLocked(id);
          ++taken;
        }
      }
      bool newly_dead = false;
      for (int j = 0; j < replica_count_; ++j) {
        if (!before[static_cast<size_t>(j)] || alive[static_cast<size_t>(j)]) continue;
        newly_dead = true;
        if (service::LiveSuccessor(j, alive) != replica_index_) continue;
        for (const auto& [id, result] : foreign_results_) {
          if (result.replica_index() == j) republish.push_back(result);
        }
      }
      if (newly_dead) {
        log::Warn("planner") << "replicas dead: " << service::ReplicaWatch::DeadList(alive) << "; taking over "
                             << taken << " unanswered requests, re-publishing " << republish.size() << " results";
      } else {
        log::Info("planner") << "replicas alive again; dead now: " << service::ReplicaWatch::DeadList(alive);
      }
    }
    taken_over_.fetch_add(taken);
    status_.Add("requests_taken_over", taken);
    for (const msg::plan::PlanResult& result : republish) {
      try {
        WriteResult(result);
        status_.Add("results_republished");
      } catch (const std::exception& e) {
        status_.ReportError(e.what());
      }
    }
  }
}

void PlannerNode::WaitForInitialMap() {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(options_.map_wait_s()));
  const auto settle = std::chrono::duration<double>(options_.map_settle_s());
  const auto announcement_deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(options_.map_announcement_wait_s()));
  const auto progress = [this] { return map_progress_ ? map_progress_() : MapProgress{}; };
  MapProgress p = progress();
  uint64_t last_count = p.tile_samples;
  auto last_change = Clock::now();
  while (!stop_.load() && !cancel_.load() && Clock::now() < deadline) {
    p = progress();
    if (p.tile_samples != last_count) {
      last_count = p.tile_samples;
      last_change = Clock::now();
    }
    const bool quiet = Clock::now() >= announcement_deadline && Clock::now() - last_change >= settle;
    const bool loaded = grid_.KnownCellCount() > 0 && (p.announced ? p.complete : quiet);
    // Replicas: also until every peer has been heard or its start-up grace is over. Until then a
    // restarted replica does not know who owns what, nor has it got the peers' results for the
    // requests it queued, and would plan them again.
    if (loaded && watch_->PeersKnown(Clock::now())) {
      initial_map_ = true;
      log::Info("planner") << "map loaded: " << grid_.KnownCellCount() << " known cells in " << p.tiles
                           << " tiles from " << p.tile_samples << " tile samples ("
                           << (p.announced ? "all " + std::to_string(p.announced_tiles) + " tiles terrain-grid announced"
                                           : "no announcement from terrain-grid; tiles quiet for " +
                                                 std::to_string(options_.map_settle_s()) + " s")
                           << ")";
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (!stop_.load() && !cancel_.load()) {
    initial_map_ = true;  // waited long enough: later requests are planned at once
    log::Warn("planner") << "planning on an incomplete map: " << grid_.KnownCellCount() << " known cells in "
                         << p.tiles << " tiles"
                         << (p.announced ? " of " + std::to_string(p.announced_tiles) + " announced" : "")
                         << " after " << options_.map_wait_s() << " s (map_wait_s)";
  }
}

void PlannerNode::Run() {
  for (;;) {
    msg::plan::PlanRequest request;
    std::string id;
    uint32_t revision = 0;  // of the answer this plan gives
    bool replan = false;    // a watched request planned again
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stop_.load() || !queue_.empty(); });
      if (stop_.load()) return;
      id = queue_.front();
      queue_.pop_front();
      status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
      const auto it = open_.find(id);
      const auto watched = watched_.find(id);
      if (it != open_.end()) {
        request = it->second;
      } else if (watched != watched_.end() && watched->second.queued) {
        request = watched->second.request;
        revision = watched->second.revision + 1;
        replan = true;
      } else {
        continue;  // answered or cancelled meanwhile
      }
      running_ = id;
      cancel_.store(false);
      superseded_.store(false);
    }
    if (!initial_map_) WaitForInitialMap();
    const std::string what = (replan ? "re-plan " + std::to_string(revision) + " of request " : std::string("request ")) + id;
    // The map this plan starts from: a watch compares later tile versions with these.
    const TileWatch at_start = request.options().replan() != msg::plan::REPLAN_NEVER ? TileWatch::WholeMap(grid_)
                                                                                     : TileWatch();
    planner::PlanQuery query;
    std::string error;
    planner::PlanReport report;
    if (!FromMessage(request, grid_.catalogue(), &query, &error)) {
      report.id = id;
      report.status = planner::PlanStatus::kInvalidRequest;
      report.message = error;
      status_.Add("requests_invalid");
    } else {
      log::Info("planner") << what << ": (" << query.start.x() << ", " << query.start.y()
                           << ") -> (" << query.goal.x() << ", " << query.goal.y() << ")"
                           << (query.geometric_only ? ", geometry only" : "")
                           << (query.full_plan ? ", full plan" : ", A* only");
      auto last = std::chrono::steady_clock::now();
      const auto period = std::chrono::duration<double>(options_.progress_period_s());
      query.progress = [&](const rrt::GuidedProgress& p) {
        const auto now = std::chrono::steady_clock::now();
        if (now - last < period) return;
        last = now;
        msg::plan::PlanProgress progress;
        progress.header().stamp_ns(NowNs());
        progress.request_id(query.id);
        progress.status(msg::plan::PLAN_IN_PROGRESS);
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
    bool watch_ended = false;  // a re-plan whose watch was cancelled while it ran
    {
      std::lock_guard<std::mutex> lock(mutex_);
      running_.clear();
      if (replan) {
        watch_ended = watched_.count(id) == 0;
      }
      if (!stop_.load() && !superseded_.load() && !watch_ended) UpdateWatchLocked(request, report, revision, at_start);
    }
    if (stop_.load()) {
      // Stopping mid-plan: no "cancelled" result, so that the next live replica (our STOPPING
      // heartbeat marks us dead at once) or our next start plans it.
      log::Info("planner") << "stopping: request " << report.id << " left unanswered for another replica";
      return;
    }
    if (superseded_.load()) {
      log::Info("planner") << "request " << report.id << ": answered by another replica meanwhile; dropped ours";
      status_.Add("requests_superseded");
      continue;
    }
    if (watch_ended) {
      log::Info("planner") << what << " dropped: watch cancelled";
      continue;
    }
    log::Info("planner") << what << ": " << planner::PlanStatusName(report.status) << ", "
                         << report.statistics.length_m << " m, " << report.planning_time_s << " s"
                         << (report.message.empty() ? "" : ": " + report.message);
    Publish(report, revision);
    if (replan) {
      replanned_.fetch_add(1);
      status_.Add("replans_published");
    }
  }
}

bool PlannerNode::EndWatchLocked(const std::string& id) {
  if (watched_.erase(id) == 0) return false;
  watch_order_.erase(std::find(watch_order_.begin(), watch_order_.end(), id));
  return true;
}

void PlannerNode::UpdateWatchLocked(const msg::plan::PlanRequest& request, const planner::PlanReport& report,
                                    uint32_t revision, const TileWatch& at_start) {
  const std::string id = request.request_id().to_string();
  const msg::plan::ReplanTrigger trigger = request.options().replan();
  const bool keep = trigger != msg::plan::REPLAN_NEVER && report.status != planner::PlanStatus::kInvalidRequest &&
                    report.status != planner::PlanStatus::kCancelled;
  if (!keep) {
    EndWatchLocked(id);
    return;
  }
  Watched w;
  w.request = request;
  // Along the path only when there is one: without a path any tile may open a way.
  w.tiles = trigger == msg::plan::REPLAN_ON_PATH && report.status == planner::PlanStatus::kOk
                ? TileWatch::AlongPath(grid_, report.path, options_.replan_path_margin_m(), &at_start)
                : at_start;
  w.revision = revision;
  w.planned = std::chrono::steady_clock::now();
  if (watched_.count(id) == 0) {
    watch_order_.push_back(id);
    while (watch_order_.size() > static_cast<size_t>(options_.max_watched_requests())) {
      log::Info("planner") << "request " << watch_order_.front() << ": re-plan watch ended (max_watched_requests "
                           << options_.max_watched_requests() << ")";
      watched_.erase(watch_order_.front());
      watch_order_.pop_front();
      status_.Add("replan_watches_evicted");
    }
  }
  watched_[id] = std::move(w);
}

void PlannerNode::ReplanLoop() {
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(options_.replan_check_period_s()));
  const auto min_interval = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(options_.replan_min_interval_s()));
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_.load()) {
    replan_wake_.wait_for(lock, period, [this] { return stop_.load(); });
    if (stop_.load()) return;
    const auto now = std::chrono::steady_clock::now();
    for (const std::string& id : watch_order_) {  // oldest watch first
      Watched& w = watched_.at(id);
      if (w.queued || now - w.planned < min_interval || !w.tiles.Changed(grid_)) continue;
      w.queued = true;
      queue_.push_back(id);
      status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
      status_.Add("replans_queued");
      log::Debug("planner") << "request " << id << ": watched tiles changed; re-plan " << w.revision + 1 << " queued";
      wake_.notify_one();
    }
  }
}

}  // namespace planner_node
}  // namespace terrain
