#pragma once
// The bridge without DDS: the Foxglove server with the bridge's channels, the latest map state
// (tiles, plans) sent in full to each new subscriber, camera rate limiting, heartbeat log
// lines, and operator goals turned into plan requests from the robot's current pose.
//
//   /grid           foxglove.Grid (protobuf)        one message per changed tile
//   /grid_coarse    foxglove.Grid (protobuf)        the whole map's coarse grid in one message,
//                                                   re-sent at most coarse_max_rate_hz on change
//   /plan           foxglove.SceneUpdate (protobuf) one entity per plan (never dropped)
//   /plan_progress  JSON (jsonschema)               the planner's progress
//   /tf             foxglove.FrameTransform         map -> camera
//   /camera         foxglove.RawImage rgb8          downscaled, rate limited
//   /log            foxglove.Log                    heartbeat state changes and errors
//   raw topics      cdr (omgidl schema)             the project's own samples unchanged
//
// Client channels: goal_topic (foxglove.PoseInFrame, protobuf or JSON) -> GoalSink; any message
// on cancel_topic -> CancelSink with the last request id sent. Thread-safe: the On* calls come
// from DDS threads, goals from the server's I/O thread.
#include <chrono>
#include <deque>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <condition_variable>
#include <thread>

#include <Eigen/Geometry>

#include "terrain/elevation_grid/elevation_grid.h"

#include "terrain/elevation_grid/types.h"
#include "terrain/foxglove_bridge/conversions.h"
#include "terrain/foxglove_bridge/ws_server.h"

namespace terrain {
namespace foxglove_bridge {

struct BridgeOptions {
  ServerOptions server;
  bool camera_enabled = true;
  double camera_max_rate_hz = 2.0;  // [Hz]
  double camera_scale = 0.5;        // (0, 1]
  std::string goal_topic = "/goal";
  std::string cancel_topic = "/goal_cancel";
  bool full_plan = true;
  double time_limit_s = 0.0;    // [s], 0 = planner default
  double map_margin_m = 0.0;    // [m] goals this far outside the known map are accepted
  size_t kept_plans = 16;       // plans sent to a new /plan subscriber
  size_t kept_log_lines = 200;  // latest /log lines sent to a new /log subscriber
  // /grid_coarse: the coarse grid (coarse_factor x coarse_factor fine cells per cell) of the
  // whole map as one foxglove.Grid, rebuilt on a thread of its own after tiles changed, at most
  // coarse_max_rate_hz and only while someone subscribes.
  bool coarse_enabled = true;
  double coarse_max_rate_hz = 1.0;  // [Hz]
  int coarse_factor = 6;            // [fine cells] (the planner's 9 cm at 1.5 cm)
  // Prefix of request ids ("fg" + 4 base-36 characters of the start time when empty); ids are
  // prefix + "-" + counter and at most 11 characters.
  std::string request_prefix;
};

// A plan request the bridge wants sent (the node writes it as msg::plan::PlanRequest).
struct GoalRequest {
  std::string request_id;           // at most 11 characters
  double start_x = 0, start_y = 0;  // [m]
  double start_yaw = 0;             // [rad]
  double goal_x = 0, goal_y = 0;    // [m]
  double goal_yaw = 0;              // [rad]
  bool full_plan = true;
  double time_limit_s = 0;  // [s]
};

struct PlanProgressView {
  std::string request_id;
  std::string status;
  uint32_t iterations = 0;
  double distance_covered_m = 0;  // [m]
  double distance_total_m = 0;    // [m]
};

struct BridgeStats {
  ServerStats server;
  uint64_t tiles = 0;           // tiles received (latest kept per key)
  uint64_t plans = 0;           // plan results received
  uint64_t images = 0;          // camera images published
  uint64_t frames_skipped = 0;  // frames not shown (rate limit, no subscriber)
  uint64_t goals_sent = 0;
  uint64_t goals_rejected = 0;
  uint64_t cancels_sent = 0;
  uint64_t bad_samples = 0;   // samples that could not be converted
  uint64_t coarse_grids = 0;  // /grid_coarse messages built
};

// The robot's planar pose from the camera pose: position of the optical centre, yaw of the
// optical axis (z) projected on the map plane. NaN yaw when the axis is vertical.
GoalPose RobotPoseFromCamera(const Eigen::Isometry3d& camera_to_map);

class BridgeCore {
 public:
  using GoalSink =
      std::function<void(const GoalRequest& request)>;  // may throw: the client gets the error
  using CancelSink = std::function<void(const std::string& request_id)>;

  // Throws std::invalid_argument for bad options (rates, scale, topics).
  BridgeCore(BridgeOptions options, GoalSink goal_sink, CancelSink cancel_sink);
  ~BridgeCore();
  BridgeCore(const BridgeCore&) = delete;
  BridgeCore& operator=(const BridgeCore&) = delete;

  void Start();  // see FoxgloveServer::Start; also starts the /grid_coarse thread
  void Stop();
  uint16_t port() const { return server_.port(); }
  FoxgloveServer& server() { return server_; }

  // Pipeline samples (any thread). stamp_ns: the sample's own time; the receive timestamp of
  // the Message Data is the wall clock at the call.
  void OnTile(const grid::TileRaster& tile, int64_t stamp_ns);
  void OnPlan(const PlanView& plan, int64_t stamp_ns);
  void OnPlanProgress(const PlanProgressView& progress, int64_t stamp_ns);
  void OnCameraPose(const Eigen::Isometry3d& camera_to_map, bool tracking, int64_t stamp_ns);
  // Cheap check before converting a frame: false when it would be skipped anyway.
  bool WantFrame();
  void OnFrame(uint32_t width, uint32_t height, const std::vector<uint8_t>& rgb, int64_t stamp_ns);
  void OnHeartbeat(const HeartbeatView& heartbeat, int64_t stamp_ns);

  // A raw channel of the project's own topic (encoding cdr, schema omgidl = `idl_text`).
  ChannelId AddRawChannel(const std::string& topic, const std::string& type_name,
                          const std::string& idl_text);
  void PublishRaw(ChannelId channel, const std::vector<uint8_t>& cdr);

  BridgeStats stats() const;
  std::string last_request_id() const;

 private:
  std::string HandleClientMessage(ClientId client, const ClientChannel& channel,
                                  const std::string& payload);
  void HandleSubscribe(ClientId client, ChannelId channel);
  std::string NextRequestId();
  void CoarseLoop();
  // Applies a tile to the coarse grid's fine copy (creates it on the first tile). Throws
  // std::invalid_argument for a tile that does not fit the grid (resolution, size, catalogue).
  void ApplyToCoarse(const grid::TileRaster& tile);

  BridgeOptions options_;
  GoalSink goal_sink_;
  CancelSink cancel_sink_;
  FoxgloveServer server_;
  ChannelId grid_ = 0, coarse_ = 0, plan_ = 0, progress_ = 0, tf_ = 0, camera_ = 0, log_ = 0;

  mutable std::mutex mutex_;
  struct KeptMessage {
    uint64_t receive_ns = 0;
    std::string payload;
  };
  std::map<std::pair<int32_t, int32_t>, KeptMessage> tiles_;  // latest Grid per tile key
  std::map<std::pair<int32_t, int32_t>, uint64_t> tile_versions_;
  std::map<std::string, KeptMessage> plans_;  // latest SceneUpdate per request id
  std::vector<std::string> plan_order_;       // oldest first
  std::optional<KeptMessage> last_tf_;
  std::deque<KeptMessage> log_lines_;  // latest /log lines, oldest first
  bool have_bounds_ = false;
  double min_x_ = 0, min_y_ = 0, max_x_ = 0, max_y_ = 0;  // known map [m]
  std::optional<Eigen::Isometry3d> camera_to_map_;        // latest TRACKING pose
  std::chrono::steady_clock::time_point last_image_{};
  HeartbeatLog heartbeat_log_;
  std::string last_request_id_;
  uint64_t request_counter_ = 0;
  BridgeStats stats_;

  // /grid_coarse state (coarse_mutex_; never held together with mutex_ while waiting).
  std::mutex coarse_mutex_;
  std::condition_variable coarse_cv_;
  CoarseMap coarse_map_;       // fine copy of the map
  bool coarse_dirty_ = false;  // tiles changed since the last build
  bool coarse_stop_ = false;
  std::optional<KeptMessage> last_coarse_;  // latest /grid_coarse message, for new subscribers
  std::thread coarse_thread_;
};

}  // namespace foxglove_bridge
}  // namespace terrain
