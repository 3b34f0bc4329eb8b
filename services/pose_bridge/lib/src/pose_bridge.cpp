#include "terrain/pose_bridge/pose_bridge.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace terrain {
namespace pose_bridge {

void ValidateOptions(const PoseBridgeOptions& options) {
  const auto& parse = options.parse();
  if (!std::isfinite(parse.quaternion_tolerance()) || parse.quaternion_tolerance() < 0) {
    throw std::invalid_argument("parse.quaternion_tolerance must be finite and >= 0");
  }
  const auto& evaluation = options.evaluation();
  if (evaluation.rpe_delta_unit() == EvaluationOptions::FRAMES &&
      (evaluation.rpe_delta() < 1 ||
       std::abs(evaluation.rpe_delta() - std::round(evaluation.rpe_delta())) > 1e-9)) {
    throw std::invalid_argument("evaluation.rpe_delta must be a whole number >= 1 of frames, got " +
                                std::to_string(evaluation.rpe_delta()));
  }
  // The association and map-frame constructors check their own fields and name them.
  TrajectoryStore store(options.association());
  MapFrame map_frame(options.map_frame());
  (void)store;
  (void)map_frame;
}

PoseBridge::PoseBridge(const PoseBridgeOptions& options)
    : options_((ValidateOptions(options), options)),
      store_(options.association()),
      map_frame_(options.map_frame()) {}

bool PoseBridge::Apply(const LineStreamParser::Event& event) {
  switch (event.kind) {
    case LineKind::kPose:
      store_.AddSample(event.pose);
      return true;
    case LineKind::kLost:
      store_.MarkLost(event.stamp_ns);
      return true;
    case LineKind::kIgnored:
    case LineKind::kError:
      return false;
  }
  return false;
}

AssociatedPose PoseBridge::PoseAt(int64_t stamp_ns) const {
  const WorldPose world = store_.Associate(stamp_ns);
  AssociatedPose result;
  result.state = world.state;
  result.camera_to_map = NanIsometry();
  if (world.state != TrackingState::kTracking) return result;
  if (!map_frame_.ready()) {
    result.state = TrackingState::kNotInitialized;
    return result;
  }
  result.camera_to_map = map_frame_.CameraToMap(world.camera_to_world);
  return result;
}

}  // namespace pose_bridge
}  // namespace terrain
