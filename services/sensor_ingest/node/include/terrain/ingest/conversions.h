#pragma once
// dataset::Frame <-> the terrain/frames wire type (grid_map-style converter layer).
#include <string>

#include <terrain_idl/terrain_sensor.h>

#include "terrain/dataset/frame.h"

namespace terrain {
namespace ingest {

// `sequence` and `frame_index` fill the header and index; `source` names the origin.
void ToMessage(const dataset::Frame& frame, const map_types::CameraModel& camera,
               uint64_t sequence, uint64_t frame_index, const std::string& source,
               msg::sensor::RgbdFrame* message);

// Throws std::invalid_argument naming the field when the message is inconsistent (sizes that
// do not match width x height, non-positive intrinsics, zero depth scale).
dataset::Frame FromMessage(const msg::sensor::RgbdFrame& message, map_types::CameraModel* camera);

}  // namespace ingest
}  // namespace terrain
