#include "colour_normalisation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "frame_accumulator.h"

namespace terrain {
namespace octree {

namespace {

[[noreturn]] void Refuse(const std::string& what) {
  throw std::invalid_argument("octree: colour_normalisation" + what);
}

}  // namespace

ColourNormaliser::ColourNormaliser(const ColourNormalisationOptions& o)
    : mode_(o.mode()),
      target_(o.target()),
      trim_(o.trim_fraction()),
      min_gain_(o.min_gain()),
      max_gain_(o.max_gain()),
      min_points_(static_cast<uint64_t>(std::max(1, o.min_points()))) {
  if (!ColourNormalisationOptions::Mode_IsValid(mode_)) {
    Refuse(".mode " + std::to_string(static_cast<int>(mode_)) + " is not a known mode");
  }
  if (!(std::isfinite(target_) && target_ >= 1.0 && target_ <= 254.0)) {
    Refuse(".target must be in [1, 254] (8-bit colour value), is " + std::to_string(target_));
  }
  if (!(trim_ >= 0.0 && trim_ < 0.5)) {
    Refuse(".trim_fraction must be in [0, 0.5), is " + std::to_string(trim_));
  }
  if (!(min_gain_ > 0.0 && min_gain_ <= 1.0 && max_gain_ >= 1.0 && std::isfinite(max_gain_))) {
    Refuse(" needs 0 < min_gain <= 1 <= max_gain (finite), has min_gain " +
           std::to_string(min_gain_) + ", max_gain " + std::to_string(max_gain_));
  }
  if (o.min_points() < 1) Refuse(".min_points must be >= 1, is " + std::to_string(o.min_points()));
}

void ColourNormaliser::Clear() {
  if (points_ == 0) return;
  for (auto& h : hist_) h.fill(0);
  points_ = 0;
}

double ColourNormaliser::TrimmedMean(const std::array<uint64_t, 256>& hist, uint64_t points,
                                     double trim, bool log_domain) {
  static const std::array<double, 256> kLog = [] {
    std::array<double, 256> t{};
    // log v: a channel scaled by a gain moves every log by the same amount (log(v + 1) would
    // not: dark pixels would shift the balance). 0 counts as 0.5 (the rounding's upper bound).
    for (size_t v = 0; v < t.size(); ++v) t[v] = std::log(std::max(0.5, static_cast<double>(v)));
    return t;
  }();
  if (points == 0) return 0.0;
  const double n = static_cast<double>(points);
  const double lo = trim * n, hi = (1.0 - trim) * n;  // kept: ranks in [lo, hi)
  double below = 0.0, sum = 0.0, weight = 0.0;
  for (int v = 0; v < 256; ++v) {
    const double c = static_cast<double>(hist[static_cast<size_t>(v)]);
    if (c == 0.0) continue;
    const double a = std::max(below, lo), b = std::min(below + c, hi);
    if (b > a) {
      sum += (b - a) * (log_domain ? kLog[static_cast<size_t>(v)] : static_cast<double>(v));
      weight += b - a;
    }
    below += c;
    if (below >= hi) break;
  }
  if (!(weight > 0.0)) return 0.0;
  return log_domain ? std::exp(sum / weight) : sum / weight;
}

std::array<double, 3> ColourNormaliser::Gains() const {
  std::array<double, 3> gains{{1.0, 1.0, 1.0}};
  if (!enabled() || points_ < min_points_) return gains;
  std::array<double, 3> mean{};
  const bool log_domain = mode_ == ColourNormalisationOptions::GEOMETRIC;
  for (size_t c = 0; c < 3; ++c) mean[c] = TrimmedMean(hist_[c], points_, trim_, log_domain);
  const auto gain = [&](double m) {
    // A channel that is black throughout gets the largest gain (nothing to scale anyway).
    return m > 0.0 ? std::clamp(target_ / m, min_gain_, max_gain_) : max_gain_;
  };
  if (mode_ == ColourNormalisationOptions::GRAY_WORLD || mode_ == ColourNormalisationOptions::GEOMETRIC) {
    for (size_t c = 0; c < 3; ++c) gains[c] = gain(mean[c]);
  } else {  // EXPOSURE
    const double g = gain((mean[0] + mean[1] + mean[2]) / 3.0);
    gains = {{g, g, g}};
  }
  return gains;
}

void ColourNormaliser::Apply(const std::array<double, 3>& gains, std::vector<VoxelSums>* voxels) {
  for (VoxelSums& v : *voxels) {
    const double cap = 255.0 * v.count;
    v.sum_r = static_cast<uint32_t>(std::lround(std::min(cap, gains[0] * v.sum_r)));
    v.sum_g = static_cast<uint32_t>(std::lround(std::min(cap, gains[1] * v.sum_g)));
    v.sum_b = static_cast<uint32_t>(std::lround(std::min(cap, gains[2] * v.sum_b)));
  }
}

}  // namespace octree
}  // namespace terrain
