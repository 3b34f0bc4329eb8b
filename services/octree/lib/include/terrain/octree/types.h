#pragma once
// Plain data types of the semantic octree library. The keys, plane, voxel columns, camera and
// RGB-D frame are the shared domain types of common/map_types; BlockFeatures and RegionBlocks
// mirror idl/terrain_blocks.idl field by field. This header includes no DDS code.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "terrain/map_types/camera_model.h"
#include "terrain/map_types/keys.h"
#include "terrain/map_types/plane.h"
#include "terrain/map_types/rgbd_frame.h"
#include "terrain/map_types/voxel_columns.h"

namespace terrain {
namespace octree {

constexpr int kHistogramBins = 32;  // HISTOGRAM_BINS of the IDL

// Descriptors beyond the paper's features (BlockFeatures::extended, IDL EXTENDED_FEATURES), in
// this order. Over the block's voxels (one entry per occupied fine voxel, as the histograms):
// p = (voxel centre x, y, voxel mean elevation), covariance eigenvalues l1 >= l2 >= l3 >= 0.
enum ExtendedFeature : int {
  kLinearity = 0,        // (l1 - l2) / l1 (0 when the block has fewer than 3 voxels)
  kPlanarity,            // (l2 - l3) / l1
  kScattering,           // l3 / l1
  kVerticality,          // 1 - |z of the eigenvector of l3| (0 horizontal surface, 1 wall)
  kVerticalExtent,       // max - min voxel height above the ground plane [m]
  kFillRatio,            // occupied voxels / voxels of the block
  kColumnFill,           // occupied (x, y) columns / columns of the block
  kHeightSpread,         // standard deviation of the voxel heights [m]
  kRoughness,            // sqrt(l3): spread about the best-fit plane [m]
  kMeanValue,            // mean HSV value V of the voxel colours, 0..1
  kValueSpread,          // standard deviation of V
  kMeanChromaR,          // mean r = R / (R + G + B) (brightness removed), 0..1
  kMeanChromaG,          // mean g = G / (R + G + B)
  kChromaSpreadR,        // standard deviation of r
  kChromaSpreadG,        // standard deviation of g
  kMeanVoxelSaturation,  // mean HSV saturation of the voxel colours (not of the mean colour)
  kSaturationSpread,     // standard deviation of the voxel saturations
  kHueSpread,            // circular spread of the voxel hues, 1 - |mean of exp(i 2 pi H)|, 0..1
  kHeightAboveLocalGround,  // median height minus the lowest occupied voxel in the block's
                            // columns down to 4 blocks below it [m] (0 on the ground)
  // Context (group "context"): the block's neighbourhood. "Neighbours" are the 8 blocks of the
  // same layer around it (x +- 1, y +- 1, same z); their values are pooled over their occupied
  // voxels (0 without any). Heights above the ground plane, colours as above.
  kNeighbourFill,           // neighbours with an occupied voxel / 8, 0..1 (isolated trunk ~0)
  kNeighbourHeightDiff,     // median height minus the neighbours' mean voxel height [m]
  kNeighbourValueDiff,      // mean V minus the neighbours' mean voxel V, -1..1
  kNeighbourChromaRDiff,    // mean r minus the neighbours' mean voxel r
  kNeighbourChromaGDiff,    // mean g minus the neighbours' mean voxel g
  kNeighbourSaturationDiff, // mean voxel S minus the neighbours' mean voxel S, -1..1
  kFillAbove,               // occupied voxels of the block directly above / block_size_voxels^2
                            // (12^2), clamped to 1 (the foot of a wall ~1)
  kFillBelow,               // the same of the block directly below, 0..1
  kHighestAboveInColumn,    // highest occupied voxel in the block's columns up to 6 blocks
                            // above its top, minus the median height [m] (0 when none)
  kHighestAboveAround,      // the same over the 3 x 3 blocks' columns (the neighbours' voxels
                            // of this layer, every voxel up to 6 layers above) [m] (0 when none)
  kExtendedFeatureCount
};
// Values written before the context group (block files of issue 23's first slices), still read.
constexpr int kExtendedFeatureCountBeforeContext = kNeighbourFill;
// Reach of the context in blocks (the incremental extraction marks the blocks whose context a
// changed block is part of dirty: SemanticMap::MarkContextDirty).
constexpr int kContextBlocksAbove = 6;  // kHighestAbove*: layers above the block's own
constexpr int kGroundBlocksBelow = 4;   // kHeightAboveLocalGround: layers below

using BlockKey = map_types::BlockKey;
using RegionKey = map_types::RegionKey;
using KeyHash = map_types::KeyHash;
using Plane = map_types::Plane;
using VoxelColumns = map_types::VoxelColumns;
using CameraModel = map_types::CameraModel;
using RgbdFrame = map_types::RgbdFrame;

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
  // kExtendedFeatureCount values in ExtendedFeature order (ComputeBlockFeatures always computes
  // them); empty for blocks from older block files and messages, which had none.
  std::vector<float> extended;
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
  uint64_t voxels_free = 0;           // free-space updates (ray casting and projection)
  uint64_t voxels_seen_through = 0;   // projection: occupied voxels seen through (free updates)
  uint64_t voxels_freed = 0;          // occupied voxels that a free update made free
  uint64_t frames_clearing_skipped = 0;  // projection: frames that cleared nothing (pose jump)
  double clear_seconds = 0.0;         // wall time of the projection test [s] (in integrate_seconds)
  double integrate_seconds = 0.0;     // wall time spent integrating [s]
  // Colour normalisation (OctreeOptions.colour_normalisation): the gains (R, G, B) applied to
  // the last integrated frame (1 with mode NONE) and the wall time of the histograms' gain
  // estimate and the gains' application [s] (in integrate_seconds; the per-point histogram
  // increments in the point loop are not in it).
  std::array<double, 3> last_colour_gains{{1.0, 1.0, 1.0}};
  double colour_seconds = 0.0;
  uint64_t rejected(FrameStatus s) const { return frames_rejected[static_cast<size_t>(s)]; }
  uint64_t total_rejected() const {
    uint64_t t = 0;
    for (size_t i = 1; i < frames_rejected.size(); ++i) t += frames_rejected[i];
    return t;
  }
};

}  // namespace octree
}  // namespace terrain
