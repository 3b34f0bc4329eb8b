#pragma once
// Plain per-block input of the classifier and the feature layouts built from it (paper
// section 4). Decoupled from the octree library and from the wire types: a thin node converts
// terrain::msg::blocks::BlockFeatures to BlockSample.
//
//   outdoor  f_out = [f_h, f_H^hist (32), f_S^hist (32)]                    65 values
//   indoor   f_ind = [mean H, mean S]                                         2 values
//   extended f_out plus the groups of BlockSample::extended (not the paper's), 65 + 29 values
//            (version 2; version 1, before the context group, had 84 and is refused):
//            shape    linearity, planarity, scattering, verticality                    4
//            extent   vertical extent, fill ratio, column fill, height spread, roughness 5
//            spread   spread of V, r, g, S and hue within the block                    5
//            value    mean V                                                           1
//            chroma   mean chromaticity r, g (brightness removed), mean voxel S        3
//            ground   height above the local ground                                    1
//            context  the 8 same-layer neighbours: occupied fraction, differences of
//                     height, V, r, g, S to them; fill of the blocks above and below;
//                     highest voxel up to 6 layers above, own columns and 3 x 3 columns 10
//            "extended/G1+G2..." keeps only the listed groups (ablation); "extended/nohist
//            +G..." also drops the two histograms (f_h and the groups only).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "terrain/map_types/keys.h"

namespace terrain {
namespace classifier {

constexpr int kHistogramBins = 32;
constexpr uint8_t kUnknownLabel = 255;
// Values of BlockSample::extended (IDL EXTENDED_FEATURES, octree ExtendedFeature order).
constexpr int kExtendedFeatureCount = 29;

// Index of an 18 cm classification block; the classifier orders blocks z-major
// (map_types::ZMajorLess).
using BlockKey = map_types::BlockKey;
using BlockKeyHash = map_types::KeyHash;
using BlockKeyLess = map_types::ZMajorLess;
using map_types::ToString;

// Everything the classifier and the CRF need of one block.
struct BlockSample {
  BlockKey key;
  float median_height = 0.f;                              // above the ground plane [m]
  std::array<float, kHistogramBins> hue_histogram{};      // normalised, sums to 1
  std::array<float, kHistogramBins> saturation_histogram{};  // normalised, sums to 1
  float mean_hue = 0.f;                                   // 0..1
  float mean_saturation = 0.f;                            // 0..1
  std::array<float, 3> mean_rgb{};                        // 0..255 (CRF inference feature)
  uint32_t point_count = 0;                               // measurements in the block
  // kExtendedFeatureCount descriptors beyond the paper (octree types.h ExtendedFeature order),
  // or empty when the map or batch was computed without them (layout "extended" refuses it).
  std::vector<float> extended;
  uint8_t label = kUnknownLabel;                          // ground truth class id, 255 unknown
  // Ground truth (training): the block was seen in labelled frames and every labelled point of
  // it was marked "no class" (label 255 in the label images); label is then 255.
  bool no_class = false;
};

// Which values of a BlockSample form the classifier's feature vector. Stored with models;
// a model is only used with the layout (name, length, version) it was trained on.
struct FeatureLayout {
  std::string name;  // "outdoor" | "indoor" | "extended" | "extended/GROUPS"
  int length = 0;    // values per feature vector
  int version = 1;   // bumped whenever the meaning of a value changes
  // Derived from the name by ByName (not compared): extended layouts only.
  bool histograms = true;             // f_out's 65 values first (else only f_h)
  std::vector<int> extended_indices;  // indices into BlockSample::extended, in output order

  static FeatureLayout Outdoor();
  static FeatureLayout Indoor();
  static FeatureLayout Extended();  // f_out and every extended group
  // "outdoor", "indoor", "extended" or "extended/G1+G2..." (groups of the header comment,
  // "nohist" drops the histograms); throws std::invalid_argument naming the value otherwise.
  static FeatureLayout ByName(const std::string& name);
  // Whether the layout reads BlockSample::extended (a sample without it is then refused).
  bool NeedsExtended() const { return name.rfind("extended", 0) == 0; }

  bool operator==(const FeatureLayout& o) const {
    return name == o.name && length == o.length && version == o.version;
  }
  bool operator!=(const FeatureLayout& o) const { return !(*this == o); }
  std::string Describe() const;  // "'outdoor' v1 (65 values)"
};

// Writes the sample's feature vector (layout.length floats) to `out`.
// Throws std::invalid_argument naming the block and the value if a value is not finite.
void ExtractFeatures(const FeatureLayout& layout, const BlockSample& sample, float* out);

// One CV_32F row per sample (layout.length columns); throws as ExtractFeatures.
cv::Mat FeatureMatrix(const FeatureLayout& layout, const std::vector<BlockSample>& samples);

// Checks a feature matrix before prediction or training: CV_32F, one channel,
// layout.length columns, all values finite. Throws std::invalid_argument naming the row and
// column of the first bad value, or the expected and actual column count.
void ValidateFeatureMatrix(const FeatureLayout& layout, const cv::Mat& features);

}  // namespace classifier
}  // namespace terrain
