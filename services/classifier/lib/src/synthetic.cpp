#include "terrain/classifier/synthetic.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <stdexcept>

namespace terrain {
namespace classifier {

namespace {

struct Prototype {
  double hue;         // 0..1
  double saturation;  // 0..1
  bool uniform_height;
  double h0, h1;      // uniform [h0, h1] or normal (mean h0, std h1) [m]
  std::array<double, 3> rgb;  // 0..255
};

// grass, bushes, trees, leaves, wall, concrete, pavement, asphalt
const std::array<Prototype, 8> kPrototypes = {{
    {0.28, 0.60, false, 0.03, 0.02, {70, 120, 50}},
    {0.25, 0.50, true, 0.0, 0.9, {50, 90, 40}},
    {0.08, 0.45, true, 0.0, 1.5, {90, 70, 50}},
    {0.11, 0.65, false, 0.02, 0.02, {150, 110, 50}},
    {0.05, 0.15, true, 0.0, 1.5, {180, 170, 160}},
    {0.12, 0.10, false, 0.12, 0.02, {150, 150, 145}},
    {0.12, 0.10, false, 0.00, 0.02, {145, 145, 140}},
    {0.60, 0.06, false, 0.00, 0.02, {80, 80, 85}},
}};

double Wrap(double v) { return v - std::floor(v); }

}  // namespace

std::vector<BlockSample> MakeSyntheticMap(const SyntheticMapOptions& o) {
  if (o.nx < 1 || o.ny < 1 || o.layers < 1 || o.patches < 1 || o.points_per_block < 1 ||
      o.class_count < 2 || o.class_count > static_cast<int>(kPrototypes.size()) || o.no_class_border < 0) {
    throw std::invalid_argument("synthetic map: bad options");
  }
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  // The extended values' own stream (and distribution: it caches draws), so that maps with
  // them equal maps without them in every other value.
  std::mt19937_64 extended_rng(o.seed ^ 0x9e3779b97f4a7c15ULL);
  std::normal_distribution<double> extended_normal(0.0, 1.0);
  struct Site {
    double x, y;
    int label;
  };
  std::vector<Site> sites(o.patches);
  for (Site& s : sites) {
    s.x = unit(rng) * o.nx;
    s.y = unit(rng) * o.ny;
    s.label = static_cast<int>(unit(rng) * o.class_count) % o.class_count;
  }
  std::vector<BlockSample> out;
  out.reserve(static_cast<size_t>(o.nx) * o.ny * o.layers);
  for (int z = 0; z < o.layers; ++z) {
    for (int y = 0; y < o.ny; ++y) {
      for (int x = 0; x < o.nx; ++x) {
        int label = 0;
        double best = 1e300;
        for (const Site& s : sites) {
          const double d = (s.x - x - 0.5) * (s.x - x - 0.5) + (s.y - y - 0.5) * (s.y - y - 0.5);
          if (d < best) {
            best = d;
            label = s.label;
          }
        }
        int source = label;
        if (unit(rng) < o.confusion_rate) {
          source = (label + 1 + static_cast<int>(unit(rng) * (o.class_count - 1))) % o.class_count;
        }
        const Prototype& p = kPrototypes[source];
        const Prototype& truth = kPrototypes[label];
        BlockSample b;
        b.key = BlockKey{x, y, z};
        b.label = unit(rng) < o.unlabelled_rate ? kUnknownLabel : static_cast<uint8_t>(label);
        b.point_count = static_cast<uint32_t>(o.points_per_block);
        const double hue_offset = o.block_offset * normal(rng);
        const double sat_offset = o.block_offset * normal(rng);
        double hue_sum_x = 0.0, hue_sum_y = 0.0, sat_sum = 0.0;
        for (int i = 0; i < o.points_per_block; ++i) {
          const double h = Wrap(p.hue + hue_offset + o.hue_spread * normal(rng));
          const double s = std::clamp(p.saturation + sat_offset + 1.5 * o.hue_spread * normal(rng), 0.0, 1.0);
          const int hb = std::min(kHistogramBins - 1, static_cast<int>(h * kHistogramBins));
          const int sb = std::min(kHistogramBins - 1, static_cast<int>(s * kHistogramBins));
          b.hue_histogram[hb] += 1.f;
          b.saturation_histogram[sb] += 1.f;
          hue_sum_x += std::cos(2 * M_PI * h);
          hue_sum_y += std::sin(2 * M_PI * h);
          sat_sum += s;
        }
        for (int i = 0; i < kHistogramBins; ++i) {
          b.hue_histogram[i] /= static_cast<float>(o.points_per_block);
          b.saturation_histogram[i] /= static_cast<float>(o.points_per_block);
        }
        b.mean_hue = static_cast<float>(Wrap(std::atan2(hue_sum_y, hue_sum_x) / (2 * M_PI)));
        b.mean_saturation = static_cast<float>(sat_sum / o.points_per_block);
        // Height follows the histogram source too: the block looks like that class throughout.
        const double h = p.uniform_height ? p.h0 + (p.h1 - p.h0) * unit(rng)
                                          : p.h0 + p.h1 * normal(rng);
        b.median_height = static_cast<float>(h + 0.18 * z * (p.uniform_height ? 1.0 : 0.0));
        for (int c = 0; c < 3; ++c) {
          b.mean_rgb[c] = static_cast<float>(std::clamp(truth.rgb[c] + o.rgb_noise * normal(rng), 0.0, 255.0));
        }
        if (o.extended_noise > 0.0) {
          b.extended.resize(kExtendedFeatureCount);
          for (int i = 0; i < kExtendedFeatureCount; ++i) {
            b.extended[static_cast<size_t>(i)] = static_cast<float>(
                0.5 + 0.3 * std::sin(7.1 * label + 1.3 * i) + o.extended_noise * extended_normal(extended_rng));
          }
        }
        out.push_back(b);
      }
    }
  }
  // The no-class frame: flat, brownish, a little like leaves and concrete.
  const int w = o.no_class_border;
  for (int y = -w; y < o.ny + w; ++y) {
    for (int x = -w; x < o.nx + w; ++x) {
      if (x >= 0 && x < o.nx && y >= 0 && y < o.ny) continue;
      BlockSample b;
      b.key = BlockKey{x, y, 0};
      b.label = kUnknownLabel;
      b.no_class = true;
      b.point_count = static_cast<uint32_t>(o.points_per_block);
      for (int i = 0; i < o.points_per_block; ++i) {
        const double h = Wrap(0.10 + o.hue_spread * normal(rng));
        const double sat = std::clamp(0.28 + 1.5 * o.hue_spread * normal(rng), 0.0, 1.0);
        b.hue_histogram[std::min(kHistogramBins - 1, static_cast<int>(h * kHistogramBins))] += 1.f;
        b.saturation_histogram[std::min(kHistogramBins - 1, static_cast<int>(sat * kHistogramBins))] += 1.f;
      }
      for (int i = 0; i < kHistogramBins; ++i) {
        b.hue_histogram[i] /= static_cast<float>(o.points_per_block);
        b.saturation_histogram[i] /= static_cast<float>(o.points_per_block);
      }
      b.mean_hue = 0.10f;
      b.mean_saturation = 0.28f;
      b.median_height = static_cast<float>(0.01 * normal(rng));
      const std::array<double, 3> rgb = {110, 95, 75};
      for (int c = 0; c < 3; ++c) {
        b.mean_rgb[c] = static_cast<float>(std::clamp(rgb[c] + o.rgb_noise * normal(rng), 0.0, 255.0));
      }
      if (o.extended_noise > 0.0) {
        b.extended.resize(kExtendedFeatureCount);
        for (auto& e : b.extended) e = static_cast<float>(0.2 + o.extended_noise * extended_normal(extended_rng));
      }
      out.push_back(b);
    }
  }
  return out;
}

}  // namespace classifier
}  // namespace terrain
