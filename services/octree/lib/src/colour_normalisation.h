#pragma once
// Per-frame colour normalisation of SemanticMap (private header; OctreeOptions
// .colour_normalisation, services/octree/README.md "Colour normalisation"): per-channel
// histograms of the colours of the points a frame integrates, gains from their trimmed means,
// applied to the frame's per-voxel colour sums before they reach the tree.
#include <array>
#include <cstdint>
#include <vector>

#include "services/octree/lib/octree_options.pb.h"

namespace terrain {
namespace octree {

struct VoxelSums;

class ColourNormaliser {
 public:
  // Throws std::invalid_argument for options the field ranges let through but that make no
  // sense together (min_gain > max_gain, ...), with the field named.
  explicit ColourNormaliser(const ColourNormalisationOptions& options);

  bool enabled() const { return mode_ != ColourNormalisationOptions::NONE; }
  void Clear();
  // One point's colour (only called when enabled()).
  void Add(uint8_t r, uint8_t g, uint8_t b) {
    ++hist_[0][r];
    ++hist_[1][g];
    ++hist_[2][b];
    ++points_;
  }
  // The frame's gains from the colours added since Clear() (1, 1, 1 with fewer than
  // min_points points).
  std::array<double, 3> Gains() const;
  // Multiplies each voxel's colour sums by the gains (rounded to the nearest integer; the
  // voxel's mean capped at 255).
  static void Apply(const std::array<double, 3>& gains, std::vector<VoxelSums>* voxels);

  // Trimmed mean of one channel's histogram: the values between the trim fraction of the
  // points at each end (fractional weights at the cut points, so it is exact for any count).
  // `log_domain`: the mean of log(max(v, 0.5)), returned as exp(mean) (a geometric mean).
  static double TrimmedMean(const std::array<uint64_t, 256>& hist, uint64_t points, double trim,
                            bool log_domain);

 private:
  ColourNormalisationOptions::Mode mode_;
  double target_, trim_, min_gain_, max_gain_;
  uint64_t min_points_;
  std::array<std::array<uint64_t, 256>, 3> hist_{};
  uint64_t points_ = 0;
};

}  // namespace octree
}  // namespace terrain
