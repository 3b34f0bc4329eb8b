#pragma once
// Per-voxel label refinement of the voxel columns (private header of terrain_octree;
// goal: cell labels as good as block labels). The classifier labels 18 cm blocks; a block
// at a class border, or one over which leaf litter is scattered, holds voxels of two or more
// classes, and every one of them carries the block's label. ExtractColumns re-decides the label
// of each published voxel among the labels of the blocks around its block, by the voxel's colour
// under each of those classes' local colour models, with a prior that falls off with the
// distance to the nearest block of the class:
//
//   label(v) = argmax_k  log N(f(v); mu_k, Sigma_k) + log max_{b' in W, label(b') = k} w(v, b')
//   w(v, b') = exp(-d_xy(v, b') / prior_distance) * (1 if b' is in v's block layer, else 1/2)
//
// f = (S cos H, S sin H, V) of the voxel's mean colour (HSV as OpenCV's float conversion): the
// chroma vector, continuous across hue 0/360 and small for greys, and the value. W = the blocks
// within window_blocks of v's block in x and y and one layer in z; mu_k, Sigma_k = mean and
// covariance of f over the voxels of W's blocks labelled k (every voxel of a block counts for
// the block's label: the models are mixtures where blocks are, which the spatial prior and the
// majority of the pure blocks outweigh). d_xy = horizontal distance from the voxel's centre to
// the block's footprint (0 inside it). A block's label is the majority label of its voxels
// (SetBlockLabel writes it into all of them). Classes with fewer than kMinModelVoxels voxels in
// W are not candidates; with one candidate or none the voxel keeps its stored label, as does a
// voxel without a label (255).
//
// The result depends only on the voxels of the blocks within window_blocks (x, y) and one
// layer (z) of the voxel's block: the map's content, not the order labels arrived in, so
// replay stays deterministic; SemanticMap marks the regions within that reach changed when a
// block changes.
#include <array>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "terrain/octree/types.h"

namespace terrain {
namespace octree {

// (S cos H, S sin H, V) of an RGB colour, 0..255 per channel.
struct ColourFeature {
  double x[3] = {0.0, 0.0, 0.0};
};
ColourFeature ColourFeatureOf(float r, float g, float b);

// Colour statistics and label votes of the voxels of one block.
struct BlockColourStats {
  uint32_t n = 0;
  double sum[3] = {0.0, 0.0, 0.0};
  double sum_sq[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};  // xx, xy, xz, yy, yz, zz
  std::vector<std::pair<uint8_t, uint32_t>> votes;   // label -> voxels (255 not counted)
  void Add(const ColourFeature& f, uint8_t label);
  // Majority label (ties: the smaller id); 255 without labelled voxels.
  uint8_t Label() const;
};

struct ColourCache {
  std::unordered_map<BlockKey, BlockColourStats, KeyHash> blocks;
};

class LabelRefiner {
 public:
  static constexpr uint32_t kMinModelVoxels = 5;

  // `blocks` must hold every block within window_blocks (x, y) and one layer (z) of the blocks
  // whose voxels are refined; it is referenced, not copied.
  // block_columns: columns per block (block_size_voxels^2), the range of Refine's `column`.
  LabelRefiner(const std::unordered_map<BlockKey, BlockColourStats, KeyHash>& blocks,
               int window_blocks, double block_size, double prior_distance, uint32_t block_columns);

  // Label of a voxel of block `b` with horizontal centre (x, y) [m], in the block's column
  // `column` (0 .. block_columns - 1; every voxel of one column of a block must come with the
  // same x, y: the spatial prior is computed once per column and candidate, then reused),
  // mean colour rgb (0..255) and stored label `stored`.
  uint8_t Refine(const BlockKey& b, uint32_t column, double x, double y, const float rgb[3],
                 uint8_t stored);

 private:
  struct Candidate {
    uint8_t label = 255;
    double mean[3] = {0.0, 0.0, 0.0};
    double inverse[9] = {0.0};  // inverse covariance, row major
    double log_det = 0.0;
    // Footprints [m] (x0, y0, x1, y1) of W's blocks of this label: [0] in the voxel's block
    // layer (prior weight 1), [1] in the layers above and below (weight 1/2).
    std::vector<std::array<double, 4>> footprints[2];
  };
  struct Window {
    std::vector<Candidate> candidates;  // empty: keep the stored label
    // log(prior + 1e-12) per column and candidate, [column * candidates + k]; NaN until the
    // column's first voxel computes it (a column holds a few to a few tens of voxels).
    std::vector<double> log_prior;
  };
  Window& WindowOf(const BlockKey& b);

  const std::unordered_map<BlockKey, BlockColourStats, KeyHash>& blocks_;
  int window_blocks_;
  double block_size_;      // [m]
  double prior_distance_;  // [m]
  uint32_t block_columns_;
  std::unordered_map<BlockKey, Window, KeyHash> windows_;
};

}  // namespace octree
}  // namespace terrain
