#pragma once
// One RGB-D frame and the camera that took it, as every stage sees it (no DDS, no OpenCV).
// Camera optical frame: x right, y down, z forward. Depth is the z coordinate (not the range).
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "terrain/map_types/camera_model.h"
#include "terrain/map_types/rgbd_frame.h"

namespace terrain {
namespace dataset {

// Bad dataset input. The message names the file (and the line, for text files).
class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Frame {
  int64_t stamp_ns = 0;  // [ns]
  int width = 0;         // [px]
  int height = 0;        // [px]
  // Raw depth, row-major, 0 = missing. Metres = depth / depth_scale.
  std::vector<uint16_t> depth;
  double depth_scale = 5000.0;  // depth units per metre
  // Colour registered to depth: rgb8 interleaved, row-major, width*height*3.
  std::vector<uint8_t> rgb;
  // Per-pixel class ids (255 = unknown), width*height; empty when the dataset has none.
  std::vector<uint8_t> labels;
  // Camera (optical frame) to world; absent when the dataset has no pose for this frame.
  std::optional<Eigen::Isometry3d> camera_to_world;
  // Where the images came from (for messages); empty for rendered frames.
  std::string rgb_path;
  std::string depth_path;

  size_t PixelCount() const { return static_cast<size_t>(width) * height; }
  // Depth of pixel (u, v) [m]; 0 when missing.
  double DepthAt(int u, int v) const {
    return depth[static_cast<size_t>(v) * width + u] / depth_scale;
  }
};

// `frame` as the octree's input (map_types::RgbdFrame), tracked, at `camera_to_map`, with
// `camera`'s intrinsics and the frame's depth scale. The images are wrapped without copies:
// valid while `frame` lives and is not changed.
map_types::RgbdFrame WrapAsRgbdFrame(const Frame& frame, const map_types::CameraModel& camera,
                                     const Eigen::Isometry3d& camera_to_map);

// Seconds with a fractional part ("1305031102.175304", up to 9 digits) to [ns], exact.
// Throws std::invalid_argument on anything that is not a non-negative decimal number.
int64_t ParseStampNs(const std::string& text);
// [ns] to "seconds.nanoseconds" with 9 fractional digits.
std::string FormatStamp(int64_t stamp_ns);

}  // namespace dataset
}  // namespace terrain
