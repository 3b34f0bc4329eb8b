#pragma once
// Synthetic, seeded, class-structured block maps for tests and benchmarks (no real data).
//
// Blocks fill an nx x ny x layers lattice. Classes form spatial patches: a Voronoi partition of
// the (x, y) plane around `patches` random sites, each site with a random class; all layers of
// a column share its class. Per class there is a prototype (hue and saturation centre, height
// model, mean colour). A block's histograms come from `points_per_block` hue / saturation draws
// around its prototype, shifted by a per-block offset (so neighbouring classes overlap); its
// median height follows the class's height model: classes 5 (concrete) and 6 (pavement) share
// their colour and differ only in height (0.12 m vs 0 m), while for the tall classes (bushes,
// trees, wall) height is uniform and carries little information - the situation in which the
// paper found RT better than SVM. With probability `confusion_rate` a block's histograms are
// drawn from another class's prototype (label and mean colour unchanged): isolated errors a
// spatial CRF can repair. Mean RGB is the class colour plus Gaussian noise.
#include <cstdint>
#include <vector>

#include "terrain/classifier/features.h"

namespace terrain {
namespace classifier {

struct SyntheticMapOptions {
  int nx = 24;                    // blocks along x
  int ny = 24;                    // blocks along y
  int layers = 2;                 // blocks along z
  int patches = 14;               // Voronoi sites (class patches)
  int points_per_block = 40;      // hue / saturation draws per block histogram
  double hue_spread = 0.03;       // per-point hue standard deviation (hue 0..1)
  double block_offset = 0.02;     // per-block hue / saturation offset standard deviation
  double confusion_rate = 0.15;   // blocks whose histograms come from another class
  double rgb_noise = 3.0;         // mean RGB noise standard deviation (0..255 units)
  double unlabelled_rate = 0.0;   // blocks whose ground truth is hidden (label 255)
  // Width of a frame of ground blocks (layer 0) around the lattice that belong to no known
  // class (a brownish plain, like the simulator's apron): label 255, no_class true.
  int no_class_border = 0;
  int class_count = 8;            // classes used (prototypes of the outdoor catalogue), 2..8
  // > 0: blocks carry BlockSample::extended, values of their true class (not the histogram
  // source: descriptors a confusion of colours does not reach) plus noise of this standard
  // deviation, from a random stream of their own (the other values do not change).
  double extended_noise = 0.0;
  uint64_t seed = 1;
};

// One map; throws std::invalid_argument for bad options.
std::vector<BlockSample> MakeSyntheticMap(const SyntheticMapOptions& options);

}  // namespace classifier
}  // namespace terrain
