#pragma once
// The octree's own structs (terrain/octree/types.h) <-> wire types (idl/terrain_blocks.idl,
// terrain_slam.idl), in grid_map's toMessage / fromMessage style: plain field copies,
// validation of what comes from outside with the reason in `why`. Keys, planes, voxel columns
// and frames convert through the shared layer, terrain/msg_conversions/map_types_conversions.h
// (included here; argument-dependent lookup finds it).
#include <cstdint>
#include <string>

#include <Eigen/Geometry>
#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_common.h>
#include <terrain_idl/terrain_sensor.h>
#include <terrain_idl/terrain_slam.h>

#include "terrain/msg_conversions/map_types_conversions.h"
#include "terrain/octree/types.h"

namespace terrain {
namespace octree {

using map_types::FromMessage;
using map_types::ToMessage;

// Ground-truth label and votes are not on the wire (FromMessage leaves them unknown / 0).
void ToMessage(const BlockFeatures& features, msg::blocks::BlockFeatures* message);
BlockFeatures FromMessage(const msg::blocks::BlockFeatures& message);

// header: stamp_ns, frame_id "map", sequence_number; shard = map_types::ShardOf(region).
void ToMessage(const RegionBlocks& region, int64_t stamp_ns, uint64_t sequence,
               msg::blocks::BlockFeatureBatch* message);
RegionBlocks FromMessage(const msg::blocks::BlockFeatureBatch& message);

// A terrain/frames sample as the library's RgbdFrame through map_types::FromMessage, its
// outcome as the octree's FrameStatus: kIntegrated when the sample is usable, else kBadDepth
// (depth not width x height), kBadColour (rgb not 3 x width x height) or kBadCamera (zero or
// huge size) with the detail in `why`. The intrinsics are checked when the frame is integrated.
FrameStatus DecodeFrame(const msg::sensor::RgbdFrame& message, RgbdFrame* frame, std::string* why);

// A terrain/camera_pose sample as camera_to_map. Returns kIntegrated for a usable TRACKING
// pose, kUntracked for any other state, kBadPose for NaN / inf or a quaternion whose norm is
// not 1 within 1e-3 (renormalised otherwise). Distance bounds are the library's check.
FrameStatus FromMessage(const msg::slam::CameraPose& message, Eigen::Isometry3d* camera_to_map,
                        std::string* why);

const char* TrackingStateName(msg::slam::TrackingState state);  // "TRACKING", "LOST", ...

}  // namespace octree
}  // namespace terrain
