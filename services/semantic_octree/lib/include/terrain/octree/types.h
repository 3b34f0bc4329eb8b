#pragma once
// Plain data types of the semantic octree library. They mirror the wire types of
// idl/terrain_blocks.idl (BlockFeatures, BlockFeatureBatch, VoxelColumns) field by field, so
// the DDS node converts them with plain copies; this header includes no DDS code.
//
// Indices: a fine voxel index i is the OctoMap key minus 32768 (voxel i covers
// [i * resolution, (i + 1) * resolution) [m]); a block index is floor(i / block_size_voxels);
// a region index is floor(block / region_size_blocks), per axis.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

namespace terrain {
namespace octree {

constexpr int kHistogramBins = 32;  // HISTOGRAM_BINS of the IDL

struct BlockKey {
  int32_t x = 0;
  int32_t y = 0;
  int32_t z = 0;
  bool operator==(const BlockKey& o) const { return x == o.x && y == o.y && z == o.z; }
  bool operator!=(const BlockKey& o) const { return !(*this == o); }
  bool operator<(const BlockKey& o) const {
    return x != o.x ? x < o.x : (y != o.y ? y < o.y : z < o.z);
  }
};

struct RegionKey {
  int32_t x = 0;
  int32_t y = 0;
  int32_t z = 0;
  bool operator==(const RegionKey& o) const { return x == o.x && y == o.y && z == o.z; }
  bool operator!=(const RegionKey& o) const { return !(*this == o); }
  bool operator<(const RegionKey& o) const {
    return x != o.x ? x < o.x : (y != o.y ? y < o.y : z < o.z);
  }
};

struct KeyHash {
  template <typename K>
  size_t operator()(const K& k) const {
    uint64_t h = static_cast<uint32_t>(k.x);
    h = h * 0x9E3779B97F4A7C15ull ^ static_cast<uint32_t>(k.y);
    h = h * 0x9E3779B97F4A7C15ull ^ static_cast<uint32_t>(k.z);
    return static_cast<size_t>(h ^ (h >> 29));
  }
};

// Plane n . p = offset, n unit length, n.z > 0 for a ground plane (IDL terrain::common::Plane).
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0.0;  // [m]
  // Signed distance of p above the plane [m].
  double Height(const Eigen::Vector3d& p) const { return normal.dot(p) - offset; }
};

// Classification features of one block (IDL BlockFeatures), plus the ground-truth label.
struct BlockFeatures {
  BlockKey key;
  uint32_t point_count = 0;      // points integrated into the block's occupied voxels
  uint32_t voxel_count = 0;      // occupied fine voxels with statistics in the block
  std::array<float, 3> mean_rgb{{0.f, 0.f, 0.f}};  // point-weighted mean colour, 0..255
  float median_height = 0.f;     // median height of the voxels above the ground plane [m]
  float mean_hue = 0.f;          // hue of the mean colour, 0..1 (OpenCV HSV H / 360)
  float mean_saturation = 0.f;   // saturation of the mean colour, 0..1
  std::array<float, kHistogramBins> hue_histogram{};         // one vote per voxel, sums to 1
  std::array<float, kHistogramBins> saturation_histogram{};  // one vote per voxel, sums to 1
  // Not on the wire (training data): majority label of the labelled points projected into
  // the block (kUnknownLabel without votes) and the number of votes.
  uint8_t ground_truth_label = 255;
  uint64_t ground_truth_votes = 0;           // points of labelled frames with a class label
  uint64_t ground_truth_no_class_votes = 0;  // points of labelled frames marked "no class" (255)
};

// The complete current state of one region's blocks (IDL BlockFeatureBatch without header
// and shard, which the node adds).
struct RegionBlocks {
  RegionKey region;
  uint64_t map_version = 0;
  double block_size = 0.0;  // [m]
  Plane ground_plane;
  std::vector<BlockFeatures> blocks;  // sorted by key; blocks without occupied voxels absent
};

// Occupied fine voxels of one region per (x, y) column (IDL VoxelColumns without header).
struct VoxelColumns {
  RegionKey region;
  uint64_t map_version = 0;
  double resolution = 0.0;       // [m]
  int32_t origin_key_x = 0;      // fine voxel index of the region's first column (x)
  int32_t origin_key_y = 0;      // fine voxel index of the region's first column (y)
  uint32_t size_x = 0;           // columns along x
  uint32_t size_y = 0;           // columns along y
  // size_x * size_y + 1 offsets into z_index / labels; column (cx, cy) is index cy*size_x+cx.
  std::vector<uint32_t> column_start;
  std::vector<int32_t> z_index;  // fine voxel index along z, ascending per column
  std::vector<uint8_t> labels;   // class id per voxel, 255 = unknown
  // Per voxel: surface elevation estimate [m], the point-weighted mean elevation of the
  // voxels of its column within OctreeOptions::column_band_voxels of it.
  std::vector<float> elevations;
  Plane ground_plane;
};

// Pinhole intrinsics and depth encoding of a depth image.
struct CameraModel {
  double fx = 0, fy = 0;  // focal lengths [px]
  double cx = 0, cy = 0;  // principal point [px]
  double depth_scale = 1000.0;  // depth units per metre (mm: 1000, TUM: 5000) [1/m]
  double min_depth = 0.0;       // pixels nearer than this are dropped [m]
  double max_depth = 10.0;      // pixels at or beyond this are dropped [m]
  int width = 0;                // expected image size [px]; 0 = not checked
  int height = 0;               // [px]; 0 = not checked
};

// One registered RGB-D frame. Camera optical frame: x right, y down, z forward.
struct RgbdFrame {
  int64_t stamp_ns = 0;
  cv::Mat depth;   // CV_16UC1, 0 = invalid
  cv::Mat rgb;     // CV_8UC3 in R, G, B channel order, same size as depth
  cv::Mat labels;  // optional CV_8UC1 ground-truth class ids (255 = unlabelled), same size
  CameraModel camera;
  Eigen::Isometry3d camera_to_map = Eigen::Isometry3d::Identity();  // p_map = T * p_camera
  bool tracked = false;  // pose from a tracking SLAM / trajectory; untracked frames rejected
};

// Points already in the map frame, with the sensor origin for ray casting.
struct PointCloud {
  std::vector<Eigen::Vector3f> points;              // [m], map frame
  std::vector<std::array<uint8_t, 3>> colours;      // RGB, same length as points
  std::vector<uint8_t> labels;                      // optional, empty or same length
  Eigen::Vector3d origin = Eigen::Vector3d::Zero(); // sensor origin [m], map frame
  bool tracked = true;
};

enum class FrameStatus {
  kIntegrated = 0,
  kUntracked,          // the caller's tracking state says the pose is not valid
  kBadPose,            // NaN / inf / not a rotation / beyond max_pose_distance
  kBadDepth,           // wrong type, empty, or size other than the colour / label image
  kBadColour,          // wrong type or size
  kBadLabels,          // wrong type or size
  kBadCamera,          // intrinsics not finite / positive, min_depth >= max_depth
  kBadCloud,           // colour / label arrays not matching the points
  kCount
};
const char* FrameStatusName(FrameStatus status);

struct IntegrationStats {
  uint64_t frames_integrated = 0;
  int64_t last_frame_stamp_ns = 0;    // stamp of the newest integrated RGB-D frame [ns]; 0 = none
  std::array<uint64_t, static_cast<size_t>(FrameStatus::kCount)> frames_rejected{};
  uint64_t points_integrated = 0;     // points that updated a voxel's statistics
  uint64_t points_invalid_depth = 0;  // depth 0, < min_depth or >= max_depth
  uint64_t points_non_finite = 0;     // NaN / inf coordinates (point clouds)
  uint64_t points_outside_map = 0;    // outside the 16-bit key range
  uint64_t points_beyond_max_range = 0;  // ray casting: shortened to max_range, no endpoint
  uint64_t voxels_hit = 0;            // occupied updates (one per voxel per frame)
  uint64_t voxels_free = 0;           // free-space updates (ray casting)
  double integrate_seconds = 0.0;     // wall time spent integrating [s]
  uint64_t rejected(FrameStatus s) const { return frames_rejected[static_cast<size_t>(s)]; }
  uint64_t total_rejected() const {
    uint64_t t = 0;
    for (size_t i = 1; i < frames_rejected.size(); ++i) t += frames_rejected[i];
    return t;
  }
};

}  // namespace octree
}  // namespace terrain
