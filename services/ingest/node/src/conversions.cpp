#include "terrain/ingest/conversions.h"

#include "terrain/msg_conversions/map_types_conversions.h"

namespace terrain {
namespace ingest {

void ToMessage(const dataset::Frame& frame, const map_types::CameraModel& camera,
               uint64_t sequence, uint64_t frame_index, const std::string& source,
               msg::sensor::RgbdFrame* message) {
  map_types::FillHeader(frame.stamp_ns, sequence, "camera", &message->header());
  message->frame_index(frame_index);
  map_types::CameraModel sent = camera;
  sent.width = frame.width;
  sent.height = frame.height;
  sent.depth_scale = frame.depth_scale;
  map_types::ToMessage(sent, &message->intrinsics());
  message->depth(frame.depth);
  message->rgb(frame.rgb);
  message->source(source);
}

}  // namespace ingest
}  // namespace terrain
