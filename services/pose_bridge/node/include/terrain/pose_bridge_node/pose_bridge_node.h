#pragma once
// The terrain-pose-bridge node: for every frame seen on terrain/frames, the camera pose in the
// map frame (or the reason there is none) on terrain/camera_pose.
#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include <terrain_idl/terrain_sensor.h>
#include <terrain_idl/terrain_slam.h>

#include "services/pose_bridge/pose_bridge_service_options.pb.h"
#include "terrain/pose_bridge/pose_bridge.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace pose_bridge {

// AssociatedPose -> wire type.
void ToMessage(const AssociatedPose& pose, int64_t stamp_ns, uint64_t frame_index,
               uint64_t sequence, const std::string& source, msg::slam::CameraPose* message);

class PoseBridgeNode {
 public:
  // `trajectory` (FILE / ground truth) is loaded before frames arrive; live sources feed it
  // through FeedLine.
  PoseBridgeNode(transport::Bus& bus, const PoseBridgeServiceOptions& options,
                 std::string source_name, service::ServiceStatus& status,
                 const Trajectory* trajectory = nullptr);
  ~PoseBridgeNode();

  // One line of the live stream (thread-safe).
  void FeedLine(const std::string& line);
  // Publishes the frames whose pose is decided; call periodically. Returns poses published.
  size_t Process();
  uint64_t published() const { return published_.load(); }

 private:
  struct Pending {
    int64_t stamp_ns;
    uint64_t frame_index;
    std::chrono::steady_clock::time_point arrived;
  };
  void OnFrame(const msg::sensor::RgbdFrame& frame);
  void TryAlign(const msg::sensor::RgbdFrame& frame);

  PoseBridgeServiceOptions options_;
  std::string source_name_;
  service::ServiceStatus& status_;
  bool live_;
  std::mutex mutex_;  // guards bridge_, parser_, pending_, alignment
  PoseBridge bridge_;
  LineStreamParser parser_;
  std::deque<Pending> pending_;
  Eigen::Matrix3Xd alignment_points_;
  int alignment_frames_used_ = 0;
  std::optional<Eigen::Isometry3d> alignment_camera_to_world_;
  std::atomic<uint64_t> published_{0};
  transport::Publisher<msg::slam::CameraPose> poses_;
  std::unique_ptr<transport::Subscriber<msg::sensor::RgbdFrame>> frames_;
};

}  // namespace pose_bridge
}  // namespace terrain
