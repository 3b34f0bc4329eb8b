#include "label_refinement.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace terrain {
namespace octree {

ColourFeature ColourFeatureOf(float r8, float g8, float b8) {
  // OpenCV's float RGB -> HSV: V = max, S = (V - min) / V, H in degrees [0, 360).
  const double r = r8 / 255.0, g = g8 / 255.0, b = b8 / 255.0;
  const double v = std::max({r, g, b}), mn = std::min({r, g, b});
  const double s = v > 0.0 ? (v - mn) / v : 0.0;
  double h = 0.0;
  if (v > mn) {
    if (v == r) {
      h = 60.0 * (g - b) / (v - mn);
    } else if (v == g) {
      h = 120.0 + 60.0 * (b - r) / (v - mn);
    } else {
      h = 240.0 + 60.0 * (r - g) / (v - mn);
    }
    if (h < 0.0) h += 360.0;
  }
  const double a = h * (3.14159265358979323846 / 180.0);
  ColourFeature f;
  f.x[0] = s * std::cos(a);
  f.x[1] = s * std::sin(a);
  f.x[2] = v;
  return f;
}

void BlockColourStats::Add(const ColourFeature& f, uint8_t label) {
  ++n;
  for (int i = 0; i < 3; ++i) sum[i] += f.x[i];
  sum_sq[0] += f.x[0] * f.x[0];
  sum_sq[1] += f.x[0] * f.x[1];
  sum_sq[2] += f.x[0] * f.x[2];
  sum_sq[3] += f.x[1] * f.x[1];
  sum_sq[4] += f.x[1] * f.x[2];
  sum_sq[5] += f.x[2] * f.x[2];
  if (label == 255) return;
  for (auto& v : votes) {
    if (v.first == label) {
      ++v.second;
      return;
    }
  }
  votes.emplace_back(label, 1u);
}

uint8_t BlockColourStats::Label() const {
  uint8_t best = 255;
  uint32_t best_n = 0;
  for (const auto& v : votes) {
    if (v.second > best_n || (v.second == best_n && v.first < best)) {
      best = v.first;
      best_n = v.second;
    }
  }
  return best;
}

LabelRefiner::LabelRefiner(const std::unordered_map<BlockKey, BlockColourStats, KeyHash>& blocks,
                           int window_blocks, double block_size, double prior_distance,
                           uint32_t block_columns)
    : blocks_(blocks),
      window_blocks_(window_blocks),
      block_size_(block_size),
      prior_distance_(prior_distance),
      block_columns_(block_columns) {}

LabelRefiner::Window& LabelRefiner::WindowOf(const BlockKey& b) {
  auto it = windows_.find(b);
  if (it != windows_.end()) return it->second;
  Window& w = windows_[b];
  struct Pool {
    uint8_t label = 255;
    uint32_t n = 0;
    double sum[3] = {0.0, 0.0, 0.0};
    double sum_sq[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    std::vector<std::array<double, 4>> footprints[2];  // same layer, layers above / below
  };
  std::vector<Pool> pools;  // few labels per window: a linear search is fastest
  const int r = window_blocks_;
  for (int dz = -1; dz <= 1; ++dz) {
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        const BlockKey k{b.x + dx, b.y + dy, b.z + dz};
        const auto s = blocks_.find(k);
        if (s == blocks_.end()) continue;
        const uint8_t label = s->second.Label();
        if (label == 255) continue;
        auto p = std::find_if(pools.begin(), pools.end(), [&](const Pool& q) { return q.label == label; });
        if (p == pools.end()) {
          Pool fresh;
          fresh.label = label;
          pools.push_back(std::move(fresh));
          p = pools.end() - 1;
        }
        p->n += s->second.n;
        for (int i = 0; i < 3; ++i) p->sum[i] += s->second.sum[i];
        for (int i = 0; i < 6; ++i) p->sum_sq[i] += s->second.sum_sq[i];
        p->footprints[dz == 0 ? 0 : 1].push_back(
            {k.x * block_size_, k.y * block_size_, (k.x + 1) * block_size_, (k.y + 1) * block_size_});
      }
    }
  }
  // Deterministic candidate order (by label) whatever the hash map's iteration order.
  std::sort(pools.begin(), pools.end(), [](const Pool& a, const Pool& c) { return a.label < c.label; });
  for (Pool& p : pools) {
    if (p.n < kMinModelVoxels) continue;
    Candidate c;
    c.label = p.label;
    const double n = p.n;
    for (int i = 0; i < 3; ++i) c.mean[i] = p.sum[i] / n;
    // Covariance with a floor on the diagonal (1e-4: a colour step of 0.01), so that a
    // uniform class stays a proper density.
    const double xx = p.sum_sq[0] / n - c.mean[0] * c.mean[0] + 1e-4;
    const double xy = p.sum_sq[1] / n - c.mean[0] * c.mean[1];
    const double xz = p.sum_sq[2] / n - c.mean[0] * c.mean[2];
    const double yy = p.sum_sq[3] / n - c.mean[1] * c.mean[1] + 1e-4;
    const double yz = p.sum_sq[4] / n - c.mean[1] * c.mean[2];
    const double zz = p.sum_sq[5] / n - c.mean[2] * c.mean[2] + 1e-4;
    const double c00 = yy * zz - yz * yz, c01 = xz * yz - xy * zz, c02 = xy * yz - xz * yy;
    const double det = xx * c00 + xy * c01 + xz * c02;
    if (!(det > 0.0) || !std::isfinite(det)) continue;
    const double inv[9] = {c00, c01, c02,
                           c01, xx * zz - xz * xz, xz * xy - xx * yz,
                           c02, xz * xy - xx * yz, xx * yy - xy * xy};
    for (int i = 0; i < 9; ++i) c.inverse[i] = inv[i] / det;
    c.log_det = std::log(det);
    c.footprints[0] = std::move(p.footprints[0]);
    c.footprints[1] = std::move(p.footprints[1]);
    w.candidates.push_back(std::move(c));
  }
  if (w.candidates.size() < 2) w.candidates.clear();
  w.log_prior.assign(w.candidates.size() * block_columns_, std::numeric_limits<double>::quiet_NaN());
  return w;
}

uint8_t LabelRefiner::Refine(const BlockKey& b, uint32_t column, double x, double y,
                             const float rgb[3], uint8_t stored) {
  if (stored == 255) return stored;
  if (column >= block_columns_) {
    throw std::invalid_argument("LabelRefiner::Refine: column " + std::to_string(column) +
                                " outside the block's " + std::to_string(block_columns_));
  }
  Window& w = WindowOf(b);
  if (w.candidates.empty()) return stored;
  const size_t nc = w.candidates.size();
  double* log_prior = &w.log_prior[static_cast<size_t>(column) * nc];
  if (std::isnan(log_prior[0])) {
    for (size_t k = 0; k < nc; ++k) {
      // Nearest footprint of the class in the voxel's layer and in the layers above / below
      // (weight 1/2): prior = max(exp(-d_0 / l), exp(-d_1 / l) / 2).
      double d2[2];
      for (int layer = 0; layer < 2; ++layer) {
        double m = std::numeric_limits<double>::infinity();
        for (const auto& fp : w.candidates[k].footprints[layer]) {
          const double dx = std::max({fp[0] - x, 0.0, x - fp[2]});
          const double dy = std::max({fp[1] - y, 0.0, y - fp[3]});
          m = std::min(m, dx * dx + dy * dy);
        }
        d2[layer] = m;
      }
      const double prior = std::max(std::exp(-std::sqrt(d2[0]) / prior_distance_),
                                    0.5 * std::exp(-std::sqrt(d2[1]) / prior_distance_));
      log_prior[k] = std::log(prior + 1e-12);
    }
  }
  const ColourFeature f = ColourFeatureOf(rgb[0], rgb[1], rgb[2]);
  double best = -std::numeric_limits<double>::infinity();
  uint8_t best_label = stored;
  for (size_t k = 0; k < nc; ++k) {
    const Candidate& c = w.candidates[k];
    const double d[3] = {f.x[0] - c.mean[0], f.x[1] - c.mean[1], f.x[2] - c.mean[2]};
    double q = 0.0;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) q += d[i] * c.inverse[3 * i + j] * d[j];
    }
    const double score = -0.5 * q - 0.5 * c.log_det + log_prior[k];
    if (score > best) {
      best = score;
      best_label = c.label;
    }
  }
  return best_label;
}

}  // namespace octree
}  // namespace terrain
