#pragma once
// Every topic of the system, in one place: name, wire type and default QoS profile
// (profiles are defined in deploy/dds/profiles.xml).
#include <string>
#include <vector>

#include "terrain/transport/type_support.h"

namespace terrain {
namespace transport {

template <typename T>
struct Topic {
  std::string name;
  std::string qos_profile;  // data_writer / data_reader profile name
};

namespace topics {
// Sensor data: best-effort, keep-last (a late frame is worth less than a new one).
inline const Topic<msg::sensor::RgbdFrame> kFrames{"terrain/frames", "sensor_stream"};
inline const Topic<msg::slam::CameraPose> kCameraPose{"terrain/camera_pose", "pose_stream"};
// Map state: keyed, reliable, transient-local; keep-last 1 per key is the whole map. Labels
// keep four samples per key in the writer (map_state_frequent; profiles.xml says why).
inline const Topic<msg::blocks::BlockFeatureBatch> kBlockFeatures{"terrain/block_features", "map_state"};
inline const Topic<msg::blocks::BlockLabelBatch> kBlockLabels{"terrain/block_labels", "map_state_frequent"};
inline const Topic<msg::blocks::VoxelColumns> kVoxelColumns{"terrain/voxel_columns", "map_state"};
inline const Topic<msg::grid::GridTile> kGridTiles{"terrain/grid_tiles", "map_state"};
// Request / reply.
inline const Topic<msg::grid::GridQueryRequest> kGridQueryRequest{"terrain/grid_query_request", "request_reply"};
inline const Topic<msg::grid::GridQueryReply> kGridQueryReply{"terrain/grid_query_reply", "request_reply"};
inline const Topic<msg::plan::PlanRequest> kPlanRequest{"terrain/plan_request", "map_state"};
inline const Topic<msg::plan::PlanCancel> kPlanCancel{"terrain/plan_cancel", "request_reply"};
inline const Topic<msg::plan::PlanResult> kPlanResult{"terrain/plan_result", "map_state"};
// Status: best-effort, latest only.
inline const Topic<msg::plan::PlanProgress> kPlanProgress{"terrain/plan_progress", "status"};
inline const Topic<msg::system::Heartbeat> kHeartbeat{"terrain/heartbeat", "status"};
}  // namespace topics

// Untyped description of a topic, for tools that handle every topic (recorder, `terrain topics`).
struct TopicInfo {
  std::string name;
  std::string type_name;    // DDS type name, e.g. "terrain::msg::sensor::RgbdFrame"
  std::string qos_profile;
  bool keyed;
};

// All topics of the system, in data-flow order.
std::vector<TopicInfo> AllTopics();

}  // namespace transport
}  // namespace terrain
