#pragma once
// Trajectory samples and tracking-loss reports over time, and the association of a frame's
// stamp with them.
//
// Association of a frame stamp t [ns] (first rule that applies wins):
//   1. Consecutive samples a <= t < b, no LOST report in (a, b], and b - a <= max_gap
//      -> TRACKING, interpolated: position linearly, rotation by slerp (shortest arc), at
//         alpha = (t - a) / (b - a) (t == a gives a's pose exactly).
//   2. A sample s with |t - s| <= match_tolerance -> TRACKING with that sample's pose
//      (the nearest such sample; the earlier one on a tie). This covers a frame at the very
//      stamp of a pose (ORB-SLAM2 writes one per tracked frame) at the trajectory's ends and
//      next to gaps or losses, where rule 1 cannot apply.
//   3. A LOST report L <= t with no sample in [L, t]  -> LOST.
//   4. No sample <= t (none at all, or t before the first) -> NOT_INITIALIZED.
//   5. Otherwise (t after the last sample, the bracketing samples further apart than
//      max_gap, or a LOST report between them) -> UNASSOCIATED.
// A pose is never extrapolated and never held: every state but TRACKING carries a NaN pose.
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "services/pose_bridge/lib/pose_bridge_options.pb.h"
#include "terrain/pose_bridge/trajectory.h"

namespace terrain {
namespace pose_bridge {

// Values as in the wire type terrain::msg::slam::TrackingState.
enum class TrackingState {
  kTracking,        // pose valid
  kLost,            // SLAM reported tracking loss; no pose
  kNotInitialized,  // no pose yet (before the first sample)
  kUnassociated,    // no sample within the association rules above; no pose
};

const char* TrackingStateName(TrackingState state);  // "TRACKING", "LOST", ...

// Pose in the world frame W of the trajectory.
struct WorldPose {
  TrackingState state = TrackingState::kNotInitialized;
  Eigen::Isometry3d camera_to_world;  // p_W = T * p_camera_optical; all NaN unless kTracking
};

// A transform filled with NaN: what every non-TRACKING result carries.
Eigen::Isometry3d NanIsometry();

// Interpolates between two samples at alpha in [0, 1]: lerp position, slerp rotation.
Eigen::Isometry3d Interpolate(const PoseSample& a, const PoseSample& b, double alpha);

class TrajectoryStore {
 public:
  // Throws std::invalid_argument on a negative or non-finite gap or tolerance.
  explicit TrajectoryStore(const AssociationOptions& options = AssociationOptions());

  // Appends a sample; its stamp must be after every stored sample and LOST report.
  // Throws std::invalid_argument otherwise, or on a non-unit quaternion (|q| - 1 > 1e-6).
  void AddSample(const PoseSample& sample);
  // Appends a whole trajectory (same rules).
  void AddTrajectory(const Trajectory& trajectory);
  // Tracking lost at `stamp_ns` [ns]; must be after every stored sample and not before the
  // latest LOST report (equal to it: no change). Throws std::invalid_argument otherwise.
  void MarkLost(int64_t stamp_ns);

  WorldPose Associate(int64_t stamp_ns) const;

  // True when later samples or reports can no longer change Associate(stamp_ns), i.e. the
  // latest event is at or after stamp_ns + match_tolerance. A live node waits (bounded) for this.
  bool Settled(int64_t stamp_ns) const;

  size_t size() const { return samples_.size(); }
  const Trajectory& samples() const { return samples_; }
  const std::vector<int64_t>& losses() const { return losses_; }
  // Latest sample or LOST stamp [ns]; INT64_MIN when empty.
  int64_t latest_event_ns() const;

  int64_t max_gap_ns() const { return max_gap_ns_; }
  int64_t match_tolerance_ns() const { return match_tolerance_ns_; }

 private:
  int64_t max_gap_ns_;
  int64_t match_tolerance_ns_;
  Trajectory samples_;
  std::vector<int64_t> losses_;
};

}  // namespace pose_bridge
}  // namespace terrain
