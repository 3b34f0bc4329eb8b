#pragma once
// map_types (terrain/map_types/*.h) <-> wire types (idl/terrain_common.idl, terrain_blocks.idl,
// terrain_sensor.idl). Plain field copies; what comes from outside is checked where a copy
// could not even be made (image sizes), everything else by the library that uses it. The
// functions live in namespace map_types, so argument-dependent lookup finds them from any
// stage's namespace.
#include <cstdint>
#include <string>

#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_common.h>
#include <terrain_idl/terrain_sensor.h>

#include "terrain/map_types/camera_model.h"
#include "terrain/map_types/keys.h"
#include "terrain/map_types/plane.h"
#include "terrain/map_types/rgbd_frame.h"
#include "terrain/map_types/voxel_columns.h"

namespace terrain {
namespace map_types {

// header.stamp_ns [ns], frame_id, sequence_number.
void FillHeader(int64_t stamp_ns, uint64_t sequence, const std::string& frame_id,
                msg::common::Header* header);

void ToMessage(const Plane& plane, msg::common::Plane* message);
Plane FromMessage(const msg::common::Plane& message);

void ToMessage(const BlockKey& key, msg::blocks::BlockKey* message);
BlockKey FromMessage(const msg::blocks::BlockKey& message);
void ToMessage(const RegionKey& key, msg::blocks::RegionKey* message);
RegionKey FromMessage(const msg::blocks::RegionKey& message);

// header: stamp_ns, frame_id "map", sequence_number.
void ToMessage(const VoxelColumns& columns, int64_t stamp_ns, uint64_t sequence,
               msg::blocks::VoxelColumns* message);
VoxelColumns FromMessage(const msg::blocks::VoxelColumns& message);

// The intrinsics of a frame; width / height are the image size.
void ToMessage(const CameraModel& camera, msg::sensor::CameraIntrinsics* message);
CameraModel FromMessage(const msg::sensor::CameraIntrinsics& message);

enum class FrameDecodeStatus {
  kOk = 0,
  kBadSize,    // width or height 0 or above 16384 px
  kBadDepth,   // depth not width x height values
  kBadColour,  // rgb not 3 x width x height bytes
};

// A terrain/frames sample as an RgbdFrame (images copied; camera_to_map and tracked are left
// for the pose; no labels). kOk when the images could be copied, else the reason with the
// detail in `why` ("frame <index>: ..."). The intrinsics themselves are checked by the
// consumer (the octree rejects them as kBadCamera).
FrameDecodeStatus FromMessage(const msg::sensor::RgbdFrame& message, RgbdFrame* frame,
                              std::string* why);

}  // namespace map_types
}  // namespace terrain
