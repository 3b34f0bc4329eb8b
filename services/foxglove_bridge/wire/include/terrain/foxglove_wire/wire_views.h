#pragma once
// The pipeline's wire types (idl/, terrain::msg) -> the plain views the bridge library converts
// to Foxglove's schemas (terrain/foxglove_bridge/conversions.h). Shared by the bridge's DDS node
// and terrain-recorder's Foxglove channels (record --foxglove, convert); plain field copies, no
// participant.
#include <string>

#include <Eigen/Geometry>
#include <terrain_idl/terrain_common.h>
#include <terrain_idl/terrain_plan.h>
#include <terrain_idl/terrain_system.h>

#include "terrain/foxglove_bridge/conversions.h"

namespace terrain {
namespace foxglove_wire {

// "ok", "no_path", "timeout", "cancelled", "invalid_request", "in_progress" ("unknown" else).
std::string PlanStatusName(msg::plan::PlanStatus status);

foxglove_bridge::PlanView ToPlanView(const msg::plan::PlanResult& result);

// A pose (position [m], orientation quaternion, normalised here) as p_parent = T * p_child.
Eigen::Isometry3d ToIsometry(const msg::common::Pose3& pose);

foxglove_bridge::HeartbeatView ToHeartbeatView(const msg::system::Heartbeat& heartbeat);

}  // namespace foxglove_wire
}  // namespace terrain
