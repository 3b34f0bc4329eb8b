#pragma once
// dataset::Frame -> the terrain/frames wire type (grid_map-style converter layer). The one
// decoder of terrain/frames is map_types::FromMessage (terrain/msg_conversions).
#include <string>

#include <terrain_idl/terrain_sensor.h>

#include "terrain/dataset/frame.h"

namespace terrain {
namespace ingest {

// `sequence` and `frame_index` fill the header and index; `source` names the origin. The
// intrinsics are `camera`'s with the frame's image size and depth scale.
void ToMessage(const dataset::Frame& frame, const map_types::CameraModel& camera,
               uint64_t sequence, uint64_t frame_index, const std::string& source,
               msg::sensor::RgbdFrame* message);

}  // namespace ingest
}  // namespace terrain
