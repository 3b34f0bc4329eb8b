#pragma once
// Pinhole intrinsics and depth encoding of an RGB-D camera. Camera optical frame: x right,
// y down, z forward; depth is the z coordinate (not the range). The defaults are the TUM RGB-D
// Kinect's (Freiburg default calibration, depth in 1/5000 m).
#include <Eigen/Core>

namespace terrain {
namespace map_types {

struct CameraModel {
  double fx = 525.0;            // focal length x [px], > 0
  double fy = 525.0;            // focal length y [px], > 0
  double cx = 319.5;            // principal point x [px], finite
  double cy = 239.5;            // principal point y [px], finite
  int width = 640;              // image width [px], > 0
  int height = 480;             // image height [px], > 0
  double depth_scale = 5000.0;  // depth units per metre (TUM 5000, millimetres 1000) [1/m], > 0
  double min_depth = 0.1;       // nearer pixels are dropped [m], 0 <= min_depth < max_depth
  double max_depth = 10.0;      // pixels at or beyond this are dropped [m]

  // Throws std::invalid_argument naming the first bad field.
  void Validate() const;
};

// The point seen at pixel (u, v) [px] with depth z [m], in the camera optical frame [m].
inline Eigen::Vector3d BackProject(const CameraModel& k, double u, double v, double z) {
  return Eigen::Vector3d((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z);
}

}  // namespace map_types
}  // namespace terrain
