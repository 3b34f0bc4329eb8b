#include "terrain/dataset/frame.h"

#include <cctype>
#include <cmath>
#include <cstdio>

namespace terrain {
namespace dataset {

map_types::RgbdFrame WrapAsRgbdFrame(const Frame& frame, const map_types::CameraModel& camera,
                                     const Eigen::Isometry3d& camera_to_map) {
  map_types::RgbdFrame f;
  f.stamp_ns = frame.stamp_ns;
  f.depth = cv::Mat(frame.height, frame.width, CV_16UC1, const_cast<uint16_t*>(frame.depth.data()));
  f.rgb = cv::Mat(frame.height, frame.width, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
  if (!frame.labels.empty()) {
    f.labels = cv::Mat(frame.height, frame.width, CV_8UC1, const_cast<uint8_t*>(frame.labels.data()));
  }
  f.camera = camera;
  f.camera.depth_scale = frame.depth_scale;
  f.camera_to_map = camera_to_map;
  f.tracked = true;
  return f;
}

int64_t ParseStampNs(const std::string& text) {
  size_t i = 0;
  int64_t seconds = 0;
  bool digits = false;
  while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) {
    seconds = seconds * 10 + (text[i] - '0');
    if (seconds > 9'000'000'000LL) throw std::invalid_argument("timestamp too large: '" + text + "'");
    digits = true;
    ++i;
  }
  int64_t nanos = 0;
  if (i < text.size() && text[i] == '.') {
    ++i;
    int64_t scale = 100'000'000;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) {
      nanos += (text[i] - '0') * scale;  // digits beyond 9 are truncated (scale reaches 0)
      scale /= 10;
      digits = true;
      ++i;
    }
  }
  if (!digits || i != text.size()) {
    throw std::invalid_argument("malformed timestamp '" + text + "' (expected seconds, e.g. 1305031102.175304)");
  }
  return seconds * 1'000'000'000LL + nanos;
}

std::string FormatStamp(int64_t stamp_ns) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%lld.%09lld", static_cast<long long>(stamp_ns / 1'000'000'000LL),
                static_cast<long long>(stamp_ns % 1'000'000'000LL));
  return buf;
}

}  // namespace dataset
}  // namespace terrain
