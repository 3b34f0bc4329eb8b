#include "terrain/pose_bridge_node/pose_bridge_node.h"

#include "terrain/core/logging.h"

namespace terrain {
namespace pose_bridge {
namespace {

msg::slam::TrackingState ToWire(TrackingState state) {
  switch (state) {
    case TrackingState::kTracking: return msg::slam::TRACKING;
    case TrackingState::kLost: return msg::slam::LOST;
    case TrackingState::kNotInitialized: return msg::slam::NOT_INITIALIZED;
    case TrackingState::kUnassociated: return msg::slam::UNASSOCIATED;
  }
  return msg::slam::UNASSOCIATED;
}

}  // namespace

void ToMessage(const AssociatedPose& pose, int64_t stamp_ns, uint64_t frame_index,
               uint64_t sequence, const std::string& source, msg::slam::CameraPose* message) {
  message->header().stamp_ns(stamp_ns);
  message->header().frame_id("map");
  message->header().sequence_number(sequence);
  message->frame_index(frame_index);
  message->state(ToWire(pose.state));
  const Eigen::Vector3d t = pose.camera_to_map.translation();
  const Eigen::Quaterniond q(pose.camera_to_map.rotation());
  msg::common::Pose3& p = message->camera_to_map();
  p.position().x(t.x());
  p.position().y(t.y());
  p.position().z(t.z());
  p.orientation().x(q.x());
  p.orientation().y(q.y());
  p.orientation().z(q.z());
  p.orientation().w(q.w());
  message->source(source);
}

PoseBridgeNode::PoseBridgeNode(transport::Bus& bus,
                               const PoseBridgeServiceOptions& options, std::string source_name,
                               service::ServiceStatus& status, const Trajectory* trajectory)
    : options_(options), source_name_(std::move(source_name)), status_(status),
      live_(options.source().kind() != PoseSourceOptions::FILE),
      bridge_(options.bridge()), parser_(source_name_, options.bridge().parse()),
      poses_(bus, transport::topics::kCameraPose) {
  if (trajectory != nullptr) bridge_.trajectory().AddTrajectory(*trajectory);
  frames_ = std::make_unique<transport::Subscriber<msg::sensor::RgbdFrame>>(
      bus, transport::topics::kFrames,
      [this](const msg::sensor::RgbdFrame& frame, const transport::SampleMeta&) { OnFrame(frame); },
      options.source().frames_qos_profile());
}

PoseBridgeNode::~PoseBridgeNode() { frames_.reset(); }

void PoseBridgeNode::FeedLine(const std::string& line) {
  std::lock_guard<std::mutex> lock(mutex_);
  const LineStreamParser::Event event = parser_.Feed(line);
  if (event.kind == LineKind::kError) {
    status_.Add("lines_rejected");
    status_.ReportError(event.error);
    log::Warn("pose-bridge") << "skipping line: " << event.error;
    return;
  }
  if (bridge_.Apply(event)) {
    status_.Add(event.kind == LineKind::kLost ? "tracking_lost_reports" : "poses_received");
  }
}

void PoseBridgeNode::OnFrame(const msg::sensor::RgbdFrame& frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.push_back({frame.header().stamp_ns(), frame.frame_index(), std::chrono::steady_clock::now()});
  status_.SetQueueDepth(static_cast<uint32_t>(pending_.size()));
  if (!bridge_.map_frame().ready()) TryAlign(frame);
}

void PoseBridgeNode::TryAlign(const msg::sensor::RgbdFrame& frame) {
  // GROUND_PLANE alignment: pool the points of the first tracked frames, in the optical frame
  // of the first one, and fit the ground once.
  const WorldPose world = bridge_.trajectory().Associate(frame.header().stamp_ns());
  if (world.state != TrackingState::kTracking) return;
  if (!alignment_camera_to_world_) alignment_camera_to_world_ = world.camera_to_world;
  const Eigen::Isometry3d to_first = alignment_camera_to_world_->inverse() * world.camera_to_world;
  const auto& k = frame.intrinsics();
  // The frame comes from the network: its size must be plausible and match the depth image
  // before we loop over it (a width x height of 2^32 - 1 with an empty image kept this thread
  // in the loop below practically forever, and `v += step` could wrap around).
  if (k.width() == 0 || k.height() == 0 || k.width() > 16384 || k.height() > 16384 ||
      frame.depth().size() != static_cast<size_t>(k.width()) * k.height() || !(k.depth_scale() > 0) ||
      !(k.fx() > 0) || !(k.fy() > 0)) {
    status_.Add("alignment_frames_malformed");
    return;
  }
  const int step = options_.source().alignment_pixel_step();
  std::vector<Eigen::Vector3d> points;
  for (uint32_t v = 0; v < k.height(); v += static_cast<uint32_t>(step)) {
    for (uint32_t u = 0; u < k.width(); u += static_cast<uint32_t>(step)) {
      const size_t i = static_cast<size_t>(v) * k.width() + u;
      if (i >= frame.depth().size() || frame.depth()[i] == 0) continue;
      const double z = frame.depth()[i] / k.depth_scale();
      if (z < k.min_depth() || z > k.max_depth()) continue;
      points.push_back(to_first * Eigen::Vector3d((u - k.cx()) * z / k.fx(), (v - k.cy()) * z / k.fy(), z));
    }
  }
  const Eigen::Index old = alignment_points_.cols();
  alignment_points_.conservativeResize(3, old + static_cast<Eigen::Index>(points.size()));
  for (size_t i = 0; i < points.size(); ++i) alignment_points_.col(old + static_cast<Eigen::Index>(i)) = points[i];
  if (++alignment_frames_used_ < options_.source().alignment_frames()) return;
  try {
    const GroundPlane plane = bridge_.map_frame().AlignToGroundPlane(alignment_points_, *alignment_camera_to_world_);
    log::Info("pose-bridge") << "gravity alignment from the ground plane of " << alignment_frames_used_
                             << " frames: " << plane.inliers << " inliers, rms " << plane.rms_m
                             << " m, camera " << plane.offset << " m above the ground";
  } catch (const std::exception& e) {
    status_.ReportError(std::string("ground plane alignment failed: ") + e.what());
    log::Warn("pose-bridge") << "ground plane alignment failed (retrying with the next frames): " << e.what();
    alignment_points_.resize(3, 0);
    alignment_frames_used_ = 0;
    alignment_camera_to_world_.reset();
  }
}

size_t PoseBridgeNode::Process() {
  std::vector<msg::slam::CameraPose> ready;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    const auto timeout = std::chrono::duration<double>(options_.source().settle_timeout_s());
    while (!pending_.empty()) {
      const Pending& p = pending_.front();
      const bool timed_out = now - p.arrived >= timeout;
      const bool settled = !live_ || bridge_.trajectory().Settled(p.stamp_ns);
      // GROUND_PLANE: frames wait (bounded) for the alignment.
      const bool aligned = bridge_.map_frame().ready();
      if (!timed_out && (!settled || !aligned)) break;
      const AssociatedPose pose = bridge_.PoseAt(p.stamp_ns);
      msg::slam::CameraPose message;
      ToMessage(pose, p.stamp_ns, p.frame_index, published_.load() + ready.size(), source_name_, &message);
      ready.push_back(message);
      if (pose.state != TrackingState::kTracking) status_.Add(std::string("frames_") + TrackingStateName(pose.state));
      pending_.pop_front();
    }
    status_.SetQueueDepth(static_cast<uint32_t>(pending_.size()));
  }
  for (const auto& message : ready) {
    try {
      poses_.Write(message);
      published_.fetch_add(1);
      status_.CountWork();
    } catch (const std::exception& e) {
      status_.ReportError(e.what());
      log::Error("pose-bridge") << e.what();
    }
  }
  return ready.size();
}

}  // namespace pose_bridge
}  // namespace terrain
