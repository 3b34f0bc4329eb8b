// Fuzz target: terrain/frames and terrain/camera_pose samples decoded from arbitrary bytes with
// the type support our subscribers register (fuzz_support.h), then what the consumers do
// with them:
//   RgbdFrame  -> terrain-octree's DecodeFrame (octree_node/conversions.h, through the shared
//                 map_types::FromMessage) and, when usable, SemanticMap::IntegrateFrame under
//                 an identity pose; the pose bridge's association of the
//                 frame's stamp with a trajectory (PoseBridge::PoseAt, TrajectoryStore::Settled).
//   CameraPose -> terrain-octree's FromMessage (pose validation), and the frame pairing by
//                 frame_index.
// Input: first byte selects the type (even: RgbdFrame, odd: CameraPose), the rest is the
// serialized payload (4-byte encapsulation + CDR).
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <terrain_idl/terrain_sensor.h>
#include <terrain_idl/terrain_slam.h>

#include "fuzz_support.h"
#include "terrain/msg_conversions/map_types_conversions.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/octree_node/conversions.h"
#include "terrain/pose_bridge/pose_bridge.h"

namespace {

namespace oc = terrain::octree;
namespace pb = terrain::pose_bridge;

// A short live trajectory around t = 1 s, as terrain-pose-bridge holds one.
const pb::PoseBridge& Bridge() {
  static const pb::PoseBridge bridge = [] {
    pb::PoseBridge b;
    for (int i = 0; i < 3; ++i) {
      pb::PoseSample s;
      s.stamp_ns = 1'000'000'000LL + i * 33'000'000LL;
      s.position = Eigen::Vector3d(0.1 * i, 0, 0);
      b.trajectory().AddSample(s);
    }
    b.trajectory().MarkLost(1'100'000'000LL);
    return b;
  }();
  return bridge;
}

void Frame(const terrain::msg::sensor::RgbdFrame& message) {
  std::string why;
  oc::RgbdFrame frame;
  if (oc::DecodeFrame(message, &frame, &why) == oc::FrameStatus::kIntegrated) {
    frame.tracked = true;
    oc::SemanticMap map{oc::OctreeOptions()};
    (void)map.IntegrateFrame(frame);
  }
  terrain::map_types::RgbdFrame decoded;
  if (terrain::map_types::FromMessage(message, &decoded, &why) == terrain::map_types::FrameDecodeStatus::kOk) {
    if (decoded.depth.total() != static_cast<size_t>(decoded.camera.width) * decoded.camera.height) __builtin_trap();
  }
  const int64_t stamp = message.header().stamp_ns();
  (void)Bridge().PoseAt(stamp);
  (void)Bridge().trajectory().Settled(stamp);
}

void Pose(const terrain::msg::slam::CameraPose& message) {
  std::string why;
  Eigen::Isometry3d camera_to_map;
  if (oc::FromMessage(message, &camera_to_map, &why) == oc::FrameStatus::kIntegrated) {
    if (!camera_to_map.matrix().allFinite()) __builtin_trap();
  }
  (void)oc::TrackingStateName(message.state());
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  (void)Bridge();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  if (data[0] % 2 == 0) {
    terrain::msg::sensor::RgbdFrame frame;
    if (terrain::fuzz::Deserialize(data + 1, size - 1, &frame)) Frame(frame);
  } else {
    terrain::msg::slam::CameraPose pose;
    if (terrain::fuzz::Deserialize(data + 1, size - 1, &pose)) Pose(pose);
  }
  return 0;
}
