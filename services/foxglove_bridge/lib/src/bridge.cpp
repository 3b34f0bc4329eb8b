#include "terrain/foxglove_bridge/bridge.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "terrain/core/logging.h"
#include "terrain/foxglove_bridge/schemas.h"

namespace terrain {
namespace foxglove_bridge {
namespace {

uint64_t NowNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

std::string Base36(uint64_t v, size_t digits) {
  const char* alphabet = "0123456789abcdefghijklmnopqrstuvwxyz";
  std::string s(digits, '0');
  for (size_t i = 0; i < digits; ++i) {
    s[digits - 1 - i] = alphabet[v % 36];
    v /= 36;
  }
  return s;
}

std::string Fixed(double v, int decimals = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(decimals);
  s << v;
  return s.str();
}

constexpr const char* kProgressSchema = R"({
  "title": "terrain plan progress",
  "type": "object",
  "properties": {
    "request_id": {"type": "string"},
    "status": {"type": "string"},
    "iterations": {"type": "integer"},
    "distance_covered_m": {"type": "number"},
    "distance_total_m": {"type": "number"}
  }
})";

}  // namespace

GoalPose RobotPoseFromCamera(const Eigen::Isometry3d& camera_to_map) {
  GoalPose pose;
  pose.frame_id = "map";
  pose.x = camera_to_map.translation().x();
  pose.y = camera_to_map.translation().y();
  const Eigen::Vector3d axis = camera_to_map.rotation() * Eigen::Vector3d::UnitZ();  // optical axis
  pose.yaw = std::hypot(axis.x(), axis.y()) < 1e-6 ? std::nan("") : std::atan2(axis.y(), axis.x());
  return pose;
}

BridgeCore::BridgeCore(BridgeOptions options, GoalSink goal_sink, CancelSink cancel_sink)
    : options_(std::move(options)),
      goal_sink_(std::move(goal_sink)),
      cancel_sink_(std::move(cancel_sink)),
      server_(options_.server),
      coarse_map_(std::max(1, options_.coarse_factor)) {  // the factor is checked below
  if (!(options_.camera_max_rate_hz > 0)) {
    throw std::invalid_argument("camera max rate must be positive, not " +
                                std::to_string(options_.camera_max_rate_hz));
  }
  if (!(options_.camera_scale > 0) || options_.camera_scale > 1) {
    throw std::invalid_argument("camera scale must be in (0, 1], not " +
                                std::to_string(options_.camera_scale));
  }
  if (options_.goal_topic.empty() || options_.cancel_topic.empty() ||
      options_.goal_topic == options_.cancel_topic) {
    throw std::invalid_argument("goal and cancel topics must be non-empty and different");
  }
  if (!(options_.map_margin_m >= 0) || !(options_.time_limit_s >= 0)) {
    throw std::invalid_argument("map margin and time limit must be >= 0");
  }
  if (options_.request_prefix.empty()) {
    options_.request_prefix = "fg" + Base36(NowNs() / 1000000000ull, 4);
  }
  if (options_.request_prefix.size() > 6) {
    throw std::invalid_argument("request prefix '" + options_.request_prefix +
                                "' is longer than 6 characters");
  }
  if (options_.coarse_enabled) {
    if (!(options_.coarse_max_rate_hz > 0)) {
      throw std::invalid_argument("coarse grid max rate must be positive, not " +
                                  std::to_string(options_.coarse_max_rate_hz));
    }
    if (options_.coarse_factor < 1 || options_.coarse_factor > 64) {
      throw std::invalid_argument("coarse factor must be in [1, 64] fine cells, not " +
                                  std::to_string(options_.coarse_factor));
    }
  }
  grid_ = server_.AddChannel(ProtobufChannel<foxglove::Grid>("/grid"));
  if (options_.coarse_enabled)
    coarse_ = server_.AddChannel(ProtobufChannel<foxglove::Grid>("/grid_coarse"));
  plan_ = server_.AddChannel(ProtobufChannel<foxglove::SceneUpdate>("/plan", /*droppable=*/false));
  ChannelSpec progress;
  progress.topic = "/plan_progress";
  progress.encoding = "json";
  progress.schema_name = "terrain.PlanProgress";
  progress.schema = kProgressSchema;
  progress.schema_encoding = "jsonschema";
  progress_ = server_.AddChannel(progress);
  tf_ = server_.AddChannel(ProtobufChannel<foxglove::FrameTransform>("/tf"));
  if (options_.camera_enabled)
    camera_ = server_.AddChannel(ProtobufChannel<foxglove::RawImage>("/camera"));
  log_ = server_.AddChannel(ProtobufChannel<foxglove::Log>("/log"));
  server_.SetClientMessageHandler(
      [this](ClientId client, const ClientChannel& channel, const std::string& payload) {
        return HandleClientMessage(client, channel, payload);
      });
  server_.SetSubscribeHandler(
      [this](ClientId client, ChannelId channel) { HandleSubscribe(client, channel); });
}

BridgeCore::~BridgeCore() { Stop(); }

void BridgeCore::Start() {
  server_.Start();
  if (options_.coarse_enabled && !coarse_thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(coarse_mutex_);
      coarse_stop_ = false;
    }
    coarse_thread_ = std::thread([this] { CoarseLoop(); });
  }
}

void BridgeCore::Stop() {
  {
    std::lock_guard<std::mutex> lock(coarse_mutex_);
    coarse_stop_ = true;
  }
  coarse_cv_.notify_all();
  if (coarse_thread_.joinable()) coarse_thread_.join();
  server_.Stop();
}

void BridgeCore::ApplyToCoarse(const grid::TileRaster& tile) {
  std::lock_guard<std::mutex> lock(coarse_mutex_);
  if (coarse_map_.Apply(tile)) {
    coarse_dirty_ = true;
    coarse_cv_.notify_all();
  }
}

void BridgeCore::CoarseLoop() {
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / options_.coarse_max_rate_hz));
  auto next = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(coarse_mutex_);
  while (!coarse_stop_) {
    // Wait for a change (and a subscriber: nobody asks for the map otherwise), then for the
    // rate limit. The subscriber count is polled: subscribing wakes the loop too.
    coarse_cv_.wait_for(lock, std::chrono::milliseconds(200), [this] {
      return coarse_stop_ || (coarse_dirty_ && server_.SubscriberCount(coarse_) > 0);
    });
    if (coarse_stop_) break;
    if (!coarse_dirty_ || server_.SubscriberCount(coarse_) == 0) continue;
    if (std::chrono::steady_clock::now() < next) {
      coarse_cv_.wait_until(lock, next, [this] { return coarse_stop_; });
      if (coarse_stop_) break;
    }
    coarse_dirty_ = false;
    std::string payload;
    try {
      const std::optional<foxglove::Grid> grid = coarse_map_.Build(static_cast<int64_t>(NowNs()));
      if (!grid) continue;
      payload = grid->SerializeAsString();
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> stats_lock(mutex_);
      ++stats_.bad_samples;
      log::Warn("foxglove") << "coarse grid not shown: " << e.what();
      continue;
    }
    next = std::chrono::steady_clock::now() + period;
    const uint64_t now = NowNs();
    last_coarse_ = KeptMessage{now, payload};
    {
      std::lock_guard<std::mutex> stats_lock(mutex_);
      ++stats_.coarse_grids;
    }
    lock.unlock();
    server_.Publish(coarse_, now, payload);
    lock.lock();
  }
}

void BridgeCore::OnTile(const grid::TileRaster& tile, int64_t stamp_ns) {
  const auto key = std::make_pair(tile.key.x, tile.key.y);
  std::string payload;
  try {
    payload = ToGrid(tile, stamp_ns).SerializeAsString();
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.bad_samples;
    log::Warn("foxglove") << "grid tile not shown: " << e.what();
    return;
  }
  const uint64_t now = NowNs();
  // The coarse grid's ElevationGrid::ApplyTile ignores stale and duplicate tiles itself.
  if (options_.coarse_enabled) {
    try {
      ApplyToCoarse(tile);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.bad_samples;
      log::Warn("foxglove") << "grid tile not in /grid_coarse: " << e.what();
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto v = tile_versions_.find(key);
    if (v != tile_versions_.end() && v->second >= tile.version) return;  // stale or duplicate
    tile_versions_[key] = tile.version;
    tiles_[key] = KeptMessage{now, payload};
    ++stats_.tiles;
    const bool known = std::any_of(tile.heights.begin(), tile.heights.end(),
                                   [](float h) { return !std::isnan(h); });
    if (known) {
      const double x0 = tile.origin_x, y0 = tile.origin_y;
      const double x1 = x0 + tile.size_x * tile.resolution, y1 = y0 + tile.size_y * tile.resolution;
      if (!have_bounds_) {
        min_x_ = x0, min_y_ = y0, max_x_ = x1, max_y_ = y1;
        have_bounds_ = true;
      } else {
        min_x_ = std::min(min_x_, x0), min_y_ = std::min(min_y_, y0);
        max_x_ = std::max(max_x_, x1), max_y_ = std::max(max_y_, y1);
      }
    }
  }
  server_.Publish(grid_, now, payload);
}

void BridgeCore::OnPlan(const PlanView& plan, int64_t stamp_ns) {
  const std::string payload = ToSceneUpdate(plan, stamp_ns).SerializeAsString();
  const uint64_t now = NowNs();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.plans;
    if (plans_.count(plan.request_id) == 0) plan_order_.push_back(plan.request_id);
    plans_[plan.request_id] = KeptMessage{now, payload};
    while (plan_order_.size() > std::max<size_t>(1, options_.kept_plans)) {
      plans_.erase(plan_order_.front());
      plan_order_.erase(plan_order_.begin());
    }
  }
  server_.Publish(plan_, now, payload);
}

void BridgeCore::OnPlanProgress(const PlanProgressView& p, int64_t stamp_ns) {
  const nlohmann::json j = {{"request_id", p.request_id},
                            {"status", p.status},
                            {"iterations", p.iterations},
                            {"distance_covered_m", p.distance_covered_m},
                            {"distance_total_m", p.distance_total_m}};
  server_.Publish(progress_, NowNs(), j.dump());
}

void BridgeCore::OnCameraPose(const Eigen::Isometry3d& camera_to_map, bool tracking,
                              int64_t stamp_ns) {
  if (!tracking || !camera_to_map.matrix().allFinite()) return;
  const std::string payload =
      ToFrameTransform(camera_to_map, stamp_ns, "map", "camera").SerializeAsString();
  const uint64_t now = NowNs();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    camera_to_map_ = camera_to_map;
    last_tf_ = KeptMessage{now, payload};
  }
  server_.Publish(tf_, now, payload);
}

bool BridgeCore::WantFrame() {
  if (!options_.camera_enabled) return false;
  std::lock_guard<std::mutex> lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(1.0 / options_.camera_max_rate_hz);
  if (server_.SubscriberCount(camera_) == 0 || now - last_image_ < period) {
    ++stats_.frames_skipped;
    return false;
  }
  return true;
}

void BridgeCore::OnFrame(uint32_t width, uint32_t height, const std::vector<uint8_t>& rgb,
                         int64_t stamp_ns) {
  if (!options_.camera_enabled) return;
  std::string payload;
  try {
    payload = ToRawImage(width, height, rgb, options_.camera_scale, stamp_ns).SerializeAsString();
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.bad_samples;
    log::Warn("foxglove") << "camera frame not shown: " << e.what();
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_image_ = std::chrono::steady_clock::now();
    ++stats_.images;
  }
  server_.Publish(camera_, NowNs(), payload);
}

void BridgeCore::OnHeartbeat(const HeartbeatView& heartbeat, int64_t stamp_ns) {
  std::vector<KeptMessage> lines;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& line : heartbeat_log_.Update(heartbeat, stamp_ns)) {
      lines.push_back(KeptMessage{NowNs(), line.SerializeAsString()});
      log_lines_.push_back(lines.back());
      while (log_lines_.size() > std::max<size_t>(1, options_.kept_log_lines))
        log_lines_.pop_front();
    }
  }
  for (const auto& line : lines) server_.Publish(log_, line.receive_ns, line.payload);
}

ChannelId BridgeCore::AddRawChannel(const std::string& topic, const std::string& type_name,
                                    const std::string& idl_text) {
  ChannelSpec spec;
  spec.topic = topic;
  spec.encoding = "cdr";
  spec.schema_name = type_name;
  spec.schema = idl_text;
  spec.schema_encoding = "omgidl";
  spec.droppable = true;
  return server_.AddChannel(spec);
}

void BridgeCore::PublishRaw(ChannelId channel, const std::vector<uint8_t>& cdr) {
  server_.Publish(channel, NowNs(), std::string(cdr.begin(), cdr.end()));
}

BridgeStats BridgeCore::stats() const {
  BridgeStats s;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    s = stats_;
  }
  s.server = server_.stats();
  return s;
}

std::string BridgeCore::last_request_id() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_request_id_;
}

std::string BridgeCore::NextRequestId() {
  return options_.request_prefix + "-" + std::to_string(++request_counter_ % 10000);
}

void BridgeCore::HandleSubscribe(ClientId client, ChannelId channel) {
  std::vector<KeptMessage> catch_up;
  if (channel == grid_) {
    // Every tile of the map, paced by the client's queue (FoxgloveServer::StartCatchUp): the
    // keys as they are now, in key order; each message is the tile's latest version when it is
    // fed, so a tile that changes meanwhile may also arrive live, never an older version after
    // a newer one from the catch-up.
    auto keys = std::make_shared<std::vector<std::pair<int32_t, int32_t>>>();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      keys->reserve(tiles_.size());
      for (const auto& [key, m] : tiles_) keys->push_back(key);
    }
    if (keys->empty()) return;
    auto next = std::make_shared<size_t>(0);
    server_.StartCatchUp(client, channel,
                         [this, keys, next](uint64_t* stamp, std::string* payload) {
                           std::lock_guard<std::mutex> lock(mutex_);
                           while (*next < keys->size()) {
                             auto it = tiles_.find((*keys)[(*next)++]);
                             if (it == tiles_.end()) continue;
                             *stamp = it->second.receive_ns;
                             *payload = it->second.payload;
                             return true;
                           }
                           return false;
                         });
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (channel == plan_) {
      for (const auto& id : plan_order_) catch_up.push_back(plans_.at(id));
    } else if (channel == tf_ && last_tf_) {
      catch_up.push_back(*last_tf_);
    } else if (channel == log_) {
      catch_up.assign(log_lines_.begin(), log_lines_.end());
    }
  }
  if (channel == coarse_ && coarse_ != 0) {
    // The latest whole-map grid, unless a newer one is being built (the loop then publishes it
    // to every subscriber, this one included).
    std::lock_guard<std::mutex> lock(coarse_mutex_);
    if (last_coarse_ && !coarse_dirty_) catch_up.push_back(*last_coarse_);
    coarse_cv_.notify_all();
  }
  for (const auto& m : catch_up) server_.SendTo(client, channel, m.receive_ns, m.payload);
}

std::string BridgeCore::HandleClientMessage(ClientId client, const ClientChannel& channel,
                                            const std::string& payload) {
  auto reject = [&](const std::string& why) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.goals_rejected;
    return why;
  };
  if (channel.topic == options_.cancel_topic) {
    std::string id;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      id = last_request_id_;
    }
    if (id.empty()) return "cancel: no plan request has been sent from this bridge";
    try {
      cancel_sink_(id);
    } catch (const std::exception& e) {
      return std::string("cancel of ") + id + " failed: " + e.what();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.cancels_sent;
    }
    server_.SendStatus(client, StatusLevel::kInfo, "cancel sent for plan request " + id);
    return "";
  }
  if (channel.topic != options_.goal_topic) {
    return "client topic '" + channel.topic +
           "' is not handled by this bridge (goals: " + options_.goal_topic +
           ", cancel: " + options_.cancel_topic + ")";
  }
  GoalPose goal;
  try {
    goal = ParseGoal(channel.encoding, channel.schema_name, payload);
  } catch (const std::exception& e) {
    return reject(e.what());
  }
  GoalRequest request;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!have_bounds_) {
      ++stats_.goals_rejected;
      return "goal: no map yet (no grid tile with a known cell received)";
    }
    const double m = options_.map_margin_m;
    if (goal.x < min_x_ - m || goal.x > max_x_ + m || goal.y < min_y_ - m || goal.y > max_y_ + m) {
      ++stats_.goals_rejected;
      return "goal (" + Fixed(goal.x) + ", " + Fixed(goal.y) + ") is outside the known map [" +
             Fixed(min_x_) + ", " + Fixed(max_x_) + "] x [" + Fixed(min_y_) + ", " + Fixed(max_y_) +
             "] m";
    }
    if (!camera_to_map_) {
      ++stats_.goals_rejected;
      return "goal: the robot's pose is not known yet (no TRACKING camera pose received)";
    }
    const GoalPose start = RobotPoseFromCamera(*camera_to_map_);
    request.request_id = NextRequestId();
    request.start_x = start.x;
    request.start_y = start.y;
    request.start_yaw = std::isnan(start.yaw) ? 0.0 : start.yaw;
    request.goal_x = goal.x;
    request.goal_y = goal.y;
    request.goal_yaw = goal.yaw;
    request.full_plan = options_.full_plan;
    request.time_limit_s = options_.time_limit_s;
  }
  try {
    goal_sink_(request);
  } catch (const std::exception& e) {
    return reject("goal: plan request " + request.request_id + " could not be sent: " + e.what());
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_request_id_ = request.request_id;
    ++stats_.goals_sent;
  }
  const std::string text = "plan request " + request.request_id + " sent: from (" +
                           Fixed(request.start_x) + ", " + Fixed(request.start_y) + ", " +
                           Fixed(request.start_yaw) + ") to (" + Fixed(request.goal_x) + ", " +
                           Fixed(request.goal_y) + ", " + Fixed(request.goal_yaw) + ")";
  log::Info("foxglove") << "client " << client << ": " << text;
  server_.SendStatus(client, StatusLevel::kInfo, text);
  return "";
}

}  // namespace foxglove_bridge
}  // namespace terrain
