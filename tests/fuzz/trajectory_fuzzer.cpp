// Fuzz target: camera trajectories in the TUM RGB-D / ORB-SLAM2 CameraTrajectory.txt format and
// the live line protocol of the pose bridge (services/pose_bridge/lib/src/trajectory.cpp,
// trajectory_store.cpp, pose_bridge.cpp, alignment.cpp).
// Input: text. It is parsed as a trajectory file; fed line by line to a LineStreamParser whose
// events go into a PoseBridge (as terrain-pose-bridge --stdin does); the bridge is asked for
// the pose at every event stamp, its neighbours and the extremes of the wire's int64 stamp (a
// frame's stamp comes from the network); a parsed trajectory is evaluated against a shifted
// copy of itself (ATE, RPE) as `terrain ate` would.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "fuzz_support.h"
#include "terrain/pose_bridge/alignment.h"
#include "terrain/pose_bridge/pose_bridge.h"
#include "terrain/pose_bridge/trajectory.h"

namespace pb = terrain::pose_bridge;

namespace {

void CheckPose(const pb::AssociatedPose& pose) {
  // TRACKING carries a finite pose, every other state the NaN pose (trajectory_store.h).
  const bool finite = pose.camera_to_map.matrix().allFinite();
  if ((pose.state == pb::TrackingState::kTracking) != finite) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);

  pb::Trajectory trajectory;
  try {
    std::istringstream in(text);
    trajectory = pb::ParseTrajectory(in, "fuzz.txt");
  } catch (const pb::TrajectoryError&) {
  }

  pb::PoseBridge bridge;
  pb::LineStreamParser parser("fuzz");
  std::vector<int64_t> stamps = {std::numeric_limits<int64_t>::min(), -1, 0,
                                 std::numeric_limits<int64_t>::max()};
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    const pb::LineStreamParser::Event event = parser.Feed(line);
    // Events of one parser are in order by contract: Apply must not throw for them.
    bridge.Apply(event);
    if (event.kind == pb::LineKind::kPose || event.kind == pb::LineKind::kLost) {
      for (int64_t d : {-1, 0, 1}) stamps.push_back(event.stamp_ns + d);
    }
  }
  for (const int64_t t : stamps) {
    CheckPose(bridge.PoseAt(t));
    (void)bridge.trajectory().Settled(t);
  }

  if (trajectory.size() >= 2) {
    pb::Trajectory shifted = trajectory;
    for (auto& s : shifted) s.position += Eigen::Vector3d(0.5, -0.25, 1.0);
    try {
      (void)pb::EvaluateAte(trajectory, shifted);
    } catch (const std::invalid_argument&) {
    }
    try {
      (void)pb::EvaluateRpe(trajectory, shifted);
    } catch (const std::invalid_argument&) {
    }
  }
  return 0;
}
