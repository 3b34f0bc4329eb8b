#pragma once
// One registered RGB-D frame as the mapping stage integrates it (IDL RgbdFrame + CameraPose).
// Camera optical frame: x right, y down, z forward.
#include <cstdint>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "terrain/map_types/camera_model.h"

namespace terrain {
namespace map_types {

struct RgbdFrame {
  int64_t stamp_ns = 0;  // [ns]
  cv::Mat depth;         // CV_16UC1, 0 = invalid; metres = value / camera.depth_scale
  cv::Mat rgb;           // CV_8UC3 in R, G, B channel order, same size as depth
  cv::Mat labels;        // optional CV_8UC1 ground-truth class ids (255 = unlabelled), same size
  CameraModel camera;
  Eigen::Isometry3d camera_to_map = Eigen::Isometry3d::Identity();  // p_map = T * p_camera
  bool tracked = false;  // pose from a tracking SLAM / trajectory; untracked frames rejected
};

}  // namespace map_types
}  // namespace terrain
