#pragma once
// Library structs (terrain/octree/types.h) <-> wire types (idl/terrain_blocks.idl,
// terrain_sensor.idl, terrain_slam.idl), in grid_map's toMessage / fromMessage style: plain
// field copies, validation of what comes from outside with the reason in `why`.
#include <cstdint>
#include <string>

#include <Eigen/Geometry>
#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_common.h>
#include <terrain_idl/terrain_sensor.h>
#include <terrain_idl/terrain_slam.h>

#include "terrain/octree/types.h"

namespace terrain {
namespace octree {

void ToMessage(const Plane& plane, msg::common::Plane* message);
Plane FromMessage(const msg::common::Plane& message);

void ToMessage(const BlockKey& key, msg::blocks::BlockKey* message);
BlockKey FromMessage(const msg::blocks::BlockKey& message);
void ToMessage(const RegionKey& key, msg::blocks::RegionKey* message);
RegionKey FromMessage(const msg::blocks::RegionKey& message);

// Ground-truth label and votes are not on the wire (FromMessage leaves them unknown / 0).
void ToMessage(const BlockFeatures& features, msg::blocks::BlockFeatures* message);
BlockFeatures FromMessage(const msg::blocks::BlockFeatures& message);

// header: stamp_ns, frame_id "map", sequence_number; shard = map_types::ShardOf(region).
void ToMessage(const RegionBlocks& region, int64_t stamp_ns, uint64_t sequence,
               msg::blocks::BlockFeatureBatch* message);
RegionBlocks FromMessage(const msg::blocks::BlockFeatureBatch& message);

void ToMessage(const VoxelColumns& columns, int64_t stamp_ns, uint64_t sequence,
               msg::blocks::VoxelColumns* message);
VoxelColumns FromMessage(const msg::blocks::VoxelColumns& message);

// A terrain/frames sample as the library's RgbdFrame (images copied; camera_to_map and
// tracked are left for the pose). Returns kIntegrated when the sample is usable, else the
// reason (kBadDepth: depth not width x height; kBadColour: rgb not 3 x width x height;
// kBadCamera: zero size or intrinsics not finite and positive) with the detail in `why`.
FrameStatus FromMessage(const msg::sensor::RgbdFrame& message, RgbdFrame* frame, std::string* why);

// A terrain/camera_pose sample as camera_to_map. Returns kIntegrated for a usable TRACKING
// pose, kUntracked for any other state, kBadPose for NaN / inf or a quaternion whose norm is
// not 1 within 1e-3 (renormalised otherwise). Distance bounds are the library's check.
FrameStatus FromMessage(const msg::slam::CameraPose& message, Eigen::Isometry3d* camera_to_map,
                        std::string* why);

const char* TrackingStateName(msg::slam::TrackingState state);  // "TRACKING", "LOST", ...

}  // namespace octree
}  // namespace terrain
