#include "terrain/pose_bridge/trajectory_store.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>

namespace terrain {
namespace pose_bridge {
namespace {

int64_t SecondsToNs(double seconds, const char* name) {
  if (!std::isfinite(seconds) || seconds < 0 || seconds > 1e9) {
    throw std::invalid_argument(std::string("association option '") + name +
                                "' must be finite and >= 0 [s], got " + std::to_string(seconds));
  }
  return static_cast<int64_t>(std::llround(seconds * 1e9));
}

// a - b [ns], saturated to the int64 range: frame stamps come from the network and may be
// anywhere in it (INT64_MIN - a sample's stamp overflows).
int64_t SaturatingDifference(int64_t a, int64_t b) {
  int64_t d = 0;
  if (!__builtin_sub_overflow(a, b, &d)) return d;
  return a > b ? std::numeric_limits<int64_t>::max() : std::numeric_limits<int64_t>::min();
}

}  // namespace

const char* TrackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kTracking:
      return "TRACKING";
    case TrackingState::kLost:
      return "LOST";
    case TrackingState::kNotInitialized:
      return "NOT_INITIALIZED";
    case TrackingState::kUnassociated:
      return "UNASSOCIATED";
  }
  return "?";
}

Eigen::Isometry3d NanIsometry() {
  Eigen::Isometry3d t;
  t.matrix().setConstant(std::numeric_limits<double>::quiet_NaN());
  return t;
}

Eigen::Isometry3d Interpolate(const PoseSample& a, const PoseSample& b, double alpha) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = (1.0 - alpha) * a.position + alpha * b.position;
  t.linear() = a.orientation.slerp(alpha, b.orientation).normalized().toRotationMatrix();
  return t;
}

TrajectoryStore::TrajectoryStore(const AssociationOptions& options)
    : max_gap_ns_(SecondsToNs(options.max_gap_s(), "max_gap_s")),
      match_tolerance_ns_(SecondsToNs(options.match_tolerance_s(), "match_tolerance_s")) {}

int64_t TrajectoryStore::latest_event_ns() const {
  int64_t latest = std::numeric_limits<int64_t>::min();
  if (!samples_.empty()) latest = std::max(latest, samples_.back().stamp_ns);
  if (!losses_.empty()) latest = std::max(latest, losses_.back());
  return latest;
}

void TrajectoryStore::AddSample(const PoseSample& sample) {
  if (!samples_.empty() && sample.stamp_ns <= samples_.back().stamp_ns) {
    throw std::invalid_argument("pose sample at " + FormatStamp(sample.stamp_ns) +
                                " s is not after the latest sample at " +
                                FormatStamp(samples_.back().stamp_ns) + " s");
  }
  if (!losses_.empty() && sample.stamp_ns <= losses_.back()) {
    throw std::invalid_argument("pose sample at " + FormatStamp(sample.stamp_ns) +
                                " s is not after the LOST report at " +
                                FormatStamp(losses_.back()) + " s");
  }
  if (!sample.position.allFinite() || !sample.orientation.coeffs().allFinite() ||
      std::abs(sample.orientation.norm() - 1.0) > 1e-6) {
    throw std::invalid_argument("pose sample at " + FormatStamp(sample.stamp_ns) +
                                " s is not finite or its quaternion is not unit");
  }
  samples_.push_back(sample);
}

void TrajectoryStore::AddTrajectory(const Trajectory& trajectory) {
  for (const auto& s : trajectory) AddSample(s);
}

void TrajectoryStore::MarkLost(int64_t stamp_ns) {
  if (!samples_.empty() && stamp_ns <= samples_.back().stamp_ns) {
    throw std::invalid_argument("LOST report at " + FormatStamp(stamp_ns) +
                                " s is not after the latest sample at " +
                                FormatStamp(samples_.back().stamp_ns) + " s");
  }
  if (!losses_.empty() && stamp_ns < losses_.back()) {
    throw std::invalid_argument("LOST report at " + FormatStamp(stamp_ns) +
                                " s is before the previous one at " + FormatStamp(losses_.back()) +
                                " s");
  }
  // Still lost since the previous report (no sample since): nothing changes.
  if (!losses_.empty() && (samples_.empty() || samples_.back().stamp_ns < losses_.back())) return;
  losses_.push_back(stamp_ns);
}

bool TrajectoryStore::Settled(int64_t stamp_ns) const {
  if (samples_.empty() && losses_.empty()) return false;
  const int64_t latest = latest_event_ns();
  return latest >= stamp_ns && SaturatingDifference(latest, stamp_ns) >= match_tolerance_ns_;
}

WorldPose TrajectoryStore::Associate(int64_t t) const {
  WorldPose result;
  result.camera_to_world = NanIsometry();
  // First sample with stamp > t, and the one before it (the last <= t).
  const auto after = std::upper_bound(
      samples_.begin(), samples_.end(), t,
      [](int64_t value, const PoseSample& s) { return value < s.stamp_ns; });
  const bool has_before = after != samples_.begin();
  const bool has_after = after != samples_.end();

  // 1. Interpolation between a <= t < b.
  if (has_before && has_after) {
    const PoseSample& a = *std::prev(after);
    const PoseSample& b = *after;
    const auto loss_between = std::upper_bound(losses_.begin(), losses_.end(), a.stamp_ns);
    const bool loss_inside = loss_between != losses_.end() && *loss_between <= b.stamp_ns;
    if (SaturatingDifference(b.stamp_ns, a.stamp_ns) <= max_gap_ns_ && !loss_inside) {
      const double alpha =
          static_cast<double>(t - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
      result.state = TrackingState::kTracking;
      result.camera_to_world = Interpolate(a, b, alpha);
      return result;
    }
  }

  // 2. A sample within the match tolerance (nearest; earlier on a tie).
  const PoseSample* match = nullptr;
  if (has_before && SaturatingDifference(t, std::prev(after)->stamp_ns) <= match_tolerance_ns_) {
    match = &*std::prev(after);
  }
  if (has_after && SaturatingDifference(after->stamp_ns, t) <= match_tolerance_ns_ &&
      (match == nullptr ||
       SaturatingDifference(after->stamp_ns, t) < SaturatingDifference(t, match->stamp_ns))) {
    match = &*after;
  }
  if (match != nullptr) {
    result.state = TrackingState::kTracking;
    result.camera_to_world = match->CameraToWorld();
    return result;
  }

  // 3. Inside a tracking-loss interval [L, next sample).
  const auto loss_after = std::upper_bound(losses_.begin(), losses_.end(), t);
  if (loss_after != losses_.begin()) {
    const int64_t loss = *std::prev(loss_after);
    if (!has_before || std::prev(after)->stamp_ns < loss) {
      result.state = TrackingState::kLost;
      return result;
    }
  }

  // 4. Before the first sample; 5. anything else has no pose.
  result.state = has_before ? TrackingState::kUnassociated : TrackingState::kNotInitialized;
  return result;
}

}  // namespace pose_bridge
}  // namespace terrain
