#pragma once
// The pose bridge without transport: a trajectory store (file or live stream) and the map frame;
// for each frame stamp the camera pose in the map frame or the reason there is none.
// The DDS node maps topics to these calls.
#include <cstdint>
#include <string>

#include <Eigen/Geometry>

#include "services/pose_bridge/lib/pose_bridge_options.pb.h"
#include "terrain/pose_bridge/map_frame.h"
#include "terrain/pose_bridge/trajectory.h"
#include "terrain/pose_bridge/trajectory_store.h"

namespace terrain {
namespace pose_bridge {

struct AssociatedPose {
  TrackingState state = TrackingState::kNotInitialized;
  Eigen::Isometry3d camera_to_map;  // p_map = T * p_camera_optical; all NaN unless kTracking
};

// Checks what the field annotations cannot (transforms, mode-dependent fields); throws
// std::invalid_argument naming the field. LoadOptions has checked the ranges already.
void ValidateOptions(const PoseBridgeOptions& options);

class PoseBridge {
 public:
  explicit PoseBridge(const PoseBridgeOptions& options = PoseBridgeOptions());

  TrajectoryStore& trajectory() { return store_; }
  const TrajectoryStore& trajectory() const { return store_; }
  MapFrame& map_frame() { return map_frame_; }
  const MapFrame& map_frame() const { return map_frame_; }

  // Applies one live-stream event (kPose / kLost) to the store; returns false for kIgnored /
  // kError events (nothing changes). Throws std::invalid_argument for an event out of order for
  // the store, which cannot happen for the events of a single LineStreamParser (it rejects them).
  bool Apply(const LineStreamParser::Event& event);

  // The frame's pose in the map frame. TRACKING in W but the map frame not ready yet
  // (GROUND_PLANE mode before the alignment) gives NOT_INITIALIZED.
  AssociatedPose PoseAt(int64_t stamp_ns) const;

 private:
  PoseBridgeOptions options_;
  TrajectoryStore store_;
  MapFrame map_frame_;
};

}  // namespace pose_bridge
}  // namespace terrain
