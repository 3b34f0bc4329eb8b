#include "terrain/ingest/conversions.h"

#include <cmath>
#include <stdexcept>

namespace terrain {
namespace ingest {

void ToMessage(const dataset::Frame& frame, const map_types::CameraModel& camera,
               uint64_t sequence, uint64_t frame_index, const std::string& source,
               msg::sensor::RgbdFrame* message) {
  message->header().stamp_ns(frame.stamp_ns);
  message->header().frame_id("camera");
  message->header().sequence_number(sequence);
  message->frame_index(frame_index);
  msg::sensor::CameraIntrinsics& k = message->intrinsics();
  k.fx(camera.fx);
  k.fy(camera.fy);
  k.cx(camera.cx);
  k.cy(camera.cy);
  k.width(static_cast<uint32_t>(frame.width));
  k.height(static_cast<uint32_t>(frame.height));
  k.depth_scale(frame.depth_scale);
  k.min_depth(camera.min_depth);
  k.max_depth(camera.max_depth);
  message->depth(frame.depth);
  message->rgb(frame.rgb);
  message->source(source);
}

dataset::Frame FromMessage(const msg::sensor::RgbdFrame& message, map_types::CameraModel* camera) {
  const msg::sensor::CameraIntrinsics& k = message.intrinsics();
  const size_t pixels = static_cast<size_t>(k.width()) * k.height();
  if (k.width() == 0 || k.height() == 0) throw std::invalid_argument("frame: intrinsics width/height is 0");
  if (message.depth().size() != pixels) {
    throw std::invalid_argument("frame " + std::to_string(message.frame_index()) + ": depth has " +
                                std::to_string(message.depth().size()) + " values, expected " +
                                std::to_string(pixels) + " (width x height)");
  }
  if (message.rgb().size() != 3 * pixels) {
    throw std::invalid_argument("frame " + std::to_string(message.frame_index()) + ": rgb has " +
                                std::to_string(message.rgb().size()) + " bytes, expected " +
                                std::to_string(3 * pixels));
  }
  if (!(k.fx() > 0) || !(k.fy() > 0) || !std::isfinite(k.cx()) || !std::isfinite(k.cy())) {
    throw std::invalid_argument("frame " + std::to_string(message.frame_index()) +
                                ": focal lengths must be positive and the principal point finite");
  }
  if (!(k.depth_scale() > 0)) {
    throw std::invalid_argument("frame " + std::to_string(message.frame_index()) + ": depth_scale must be positive");
  }
  dataset::Frame frame;
  frame.stamp_ns = message.header().stamp_ns();
  frame.width = static_cast<int>(k.width());
  frame.height = static_cast<int>(k.height());
  frame.depth = message.depth();
  frame.depth_scale = k.depth_scale();
  frame.rgb = message.rgb();
  if (camera != nullptr) {
    camera->fx = k.fx();
    camera->fy = k.fy();
    camera->cx = k.cx();
    camera->cy = k.cy();
    camera->width = frame.width;
    camera->height = frame.height;
    camera->depth_scale = k.depth_scale();
    camera->min_depth = k.min_depth();
    camera->max_depth = k.max_depth();
  }
  return frame;
}

}  // namespace ingest
}  // namespace terrain
