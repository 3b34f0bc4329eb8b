// Block features (paper section 4): f_out = [f_h, f_H^hist, f_S^hist], f_ind = [mean H, mean S],
// and the CRF features mean RGB and median height.
//   - One entry per occupied fine voxel with statistics (its mean colour, eq. 3; its mean
//     elevation, eq. 2, at the voxel's x, y centre), so the histograms describe the surface
//     independently of how often each part was seen.
//   - HSV with OpenCV's float convention (cv::cvtColor COLOR_RGB2HSV on 0..1 RGB: H in
//     [0, 360), S in [0, 1]); hue is reported as H / 360. Bin j of 32 holds values in
//     [j / 32, (j + 1) / 32), the last bin includes 1.
//   - mean_rgb is point weighted (sum of count * mean / sum of count); mean_hue and
//     mean_saturation are the HSV of that mean colour (the paper's "HSV representation of
//     the average colour").
//   - median_height: median over the voxels of their height above the ground plane (the
//     mean of the two middle values for an even count).
//   - extended (types.h ExtendedFeature): descriptors beyond the paper over the same voxel
//     entries, computed for every block when OctreeOptions.extended_features is on (one pass
//     over the voxels already collected, an eigen-decomposition of a 3 x 3 covariance and one
//     box query below the block); empty otherwise. The context group (ComputeContextFeatures)
//     reads the 3 x 3 blocks around the block in one box query (this layer, the layer below
//     and kContextBlocksAbove layers above); SemanticMap::MarkContextDirty keeps the
//     incremental extraction equal to the full one.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include <opencv2/imgproc.hpp>

#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace octree {

namespace {

int Bin(float value01) {
  const int b = static_cast<int>(std::floor(value01 * kHistogramBins));
  return std::min(kHistogramBins - 1, std::max(0, b));
}

// The extended descriptors of a block (ExtendedFeature order) from its voxel entries: x, y
// centres and heights above the ground plane, colours 0..1 and their HSV (OpenCV float), and
// the lowest voxel height in the block's columns below it.
std::vector<float> ExtendedFeatures(const std::vector<Eigen::Vector3d>& points, const std::vector<float>& rgb,
                                    const cv::Mat& hsv, double median, double lowest_below, int block_voxels) {
  std::vector<float> e(kExtendedFeatureCount, 0.f);
  const size_t n = points.size();
  const double inv_n = 1.0 / static_cast<double>(n);
  // Shape: covariance eigenvalues of the voxel positions.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean *= inv_n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double hmin = points[0].z(), hmax = points[0].z();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p - mean;
    cov += d * d.transpose();
    hmin = std::min(hmin, p.z());
    hmax = std::max(hmax, p.z());
  }
  cov *= inv_n;
  if (n >= 3) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const Eigen::Vector3d l = eig.eigenvalues().cwiseMax(0.0);  // ascending
    const double l1 = l[2], l2 = l[1], l3 = l[0];
    if (l1 > 1e-12) {
      e[kLinearity] = static_cast<float>((l1 - l2) / l1);
      e[kPlanarity] = static_cast<float>((l2 - l3) / l1);
      e[kScattering] = static_cast<float>(l3 / l1);
      e[kVerticality] = static_cast<float>(1.0 - std::abs(eig.eigenvectors().col(0).z()));
    }
    e[kRoughness] = static_cast<float>(std::sqrt(l3));
  }
  e[kVerticalExtent] = static_cast<float>(hmax - hmin);
  e[kHeightSpread] = static_cast<float>(std::sqrt(std::max(0.0, cov(2, 2))));
  const double volume = static_cast<double>(block_voxels) * block_voxels * block_voxels;
  e[kFillRatio] = static_cast<float>(std::min(1.0, static_cast<double>(n) / volume));
  std::vector<std::pair<double, double>> columns;
  columns.reserve(n);
  for (const auto& p : points) columns.emplace_back(p.x(), p.y());
  std::sort(columns.begin(), columns.end());
  const size_t distinct = static_cast<size_t>(std::unique(columns.begin(), columns.end()) - columns.begin());
  e[kColumnFill] = static_cast<float>(std::min(1.0, static_cast<double>(distinct) / (block_voxels * block_voxels)));
  // Colour: value, chromaticity, saturation and hue statistics over the voxels.
  double sv = 0, svv = 0, sr = 0, srr = 0, sg = 0, sgg = 0, ss = 0, sss = 0, hc = 0, hs = 0;
  for (size_t i = 0; i < n; ++i) {
    const cv::Vec3f& px = hsv.at<cv::Vec3f>(static_cast<int>(i), 0);
    const double v = px[2], sat = px[1], hue = px[0] / 360.0;
    const double sum = static_cast<double>(rgb[3 * i]) + rgb[3 * i + 1] + rgb[3 * i + 2];
    const double r = sum > 1e-6 ? rgb[3 * i] / sum : 1.0 / 3.0, g = sum > 1e-6 ? rgb[3 * i + 1] / sum : 1.0 / 3.0;
    sv += v;
    svv += v * v;
    sr += r;
    srr += r * r;
    sg += g;
    sgg += g * g;
    ss += sat;
    sss += sat * sat;
    hc += std::cos(2.0 * M_PI * hue);
    hs += std::sin(2.0 * M_PI * hue);
  }
  const auto spread = [&](double s1, double s2) {
    return static_cast<float>(std::sqrt(std::max(0.0, s2 * inv_n - (s1 * inv_n) * (s1 * inv_n))));
  };
  e[kMeanValue] = static_cast<float>(sv * inv_n);
  e[kValueSpread] = spread(sv, svv);
  e[kMeanChromaR] = static_cast<float>(sr * inv_n);
  e[kMeanChromaG] = static_cast<float>(sg * inv_n);
  e[kChromaSpreadR] = spread(sr, srr);
  e[kChromaSpreadG] = spread(sg, sgg);
  e[kMeanVoxelSaturation] = static_cast<float>(ss * inv_n);
  e[kSaturationSpread] = spread(ss, sss);
  e[kHueSpread] = static_cast<float>(std::clamp(1.0 - std::hypot(hc, hs) * inv_n, 0.0, 1.0));
  e[kHeightAboveLocalGround] = static_cast<float>(std::max(0.0, median - std::min(lowest_below, hmin)));
  return e;
}

// Sums over occupied voxels for the context group: count, height [m], V, r, g, S.
struct VoxelSums {
  double n = 0, height = 0, value = 0, r = 0, g = 0, saturation = 0;
  void Add(const SemanticOcTreeNode& node, double h, double voxels) {
    const double R = node.mean_r() / 255.0, G = node.mean_g() / 255.0, B = node.mean_b() / 255.0;
    const double max = std::max({R, G, B}), min = std::min({R, G, B}), sum = R + G + B;
    n += voxels;
    height += voxels * h;
    value += voxels * max;  // OpenCV HSV: V = max, S = (max - min) / max
    saturation += voxels * (max > 0 ? (max - min) / max : 0.0);
    r += voxels * (sum > 1e-6 ? R / sum : 1.0 / 3.0);
    g += voxels * (sum > 1e-6 ? G / sum : 1.0 / 3.0);
  }
};

}  // namespace

void SemanticMap::ComputeContextFeatures(const BlockKey& b, double median, std::vector<float>* e) const {
  octomap::OcTreeKey lo, hi;
  BlockKeyRange(b, &lo, &hi);
  const SemanticOcTree& t = *tree_;
  const Plane plane = ground_plane_.value_or(Plane{});
  const int bv = static_cast<int>(hi[0]) - static_cast<int>(lo[0]) + 1;
  const auto clipped = [&](const octomap::OcTreeKey& key, unsigned depth, const octomap::OcTreeKey& box_lo,
                           const octomap::OcTreeKey& box_hi, int* a, int* z) {
    const int level = static_cast<int>(t.getTreeDepth()) - static_cast<int>(depth);
    const int half = level == 0 ? 0 : (1 << (level - 1));
    for (int i = 0; i < 3; ++i) {
      a[i] = std::max<int>(box_lo[i], key[i] - half);
      z[i] = std::min<int>(box_hi[i], level == 0 ? key[i] : key[i] + half - 1);
    }
  };
  // kFillBelow: the voxels of the block directly below.
  double below = 0;
  if (lo[2] >= bv) {
    octomap::OcTreeKey below_lo = lo, below_hi = hi;
    below_lo[2] = static_cast<octomap::key_type>(lo[2] - bv);
    below_hi[2] = static_cast<octomap::key_type>(lo[2] - 1);
    t.ForEachLeafInBox(below_lo, below_hi, [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key,
                                               unsigned depth) {
      if (!t.isNodeOccupied(node) || node.count() == 0) return;
      int a[3], z[3];
      clipped(key, depth, below_lo, below_hi, a, z);
      below += static_cast<double>(z[0] - a[0] + 1) * (z[1] - a[1] + 1) * (z[2] - a[2] + 1);
    });
  }
  // The box: x, y +- one block, z from this layer up to kContextBlocksAbove layers above.
  octomap::OcTreeKey box_lo, box_hi;
  for (int i = 0; i < 2; ++i) {
    box_lo[i] = static_cast<octomap::key_type>(std::max(0, static_cast<int>(lo[i]) - bv));
    box_hi[i] = static_cast<octomap::key_type>(std::min(65535, static_cast<int>(hi[i]) + bv));
  }
  box_lo[2] = lo[2];
  box_hi[2] = static_cast<octomap::key_type>(std::min(65535, static_cast<int>(hi[2]) + kContextBlocksAbove * bv));
  VoxelSums around;                 // the 8 same-layer neighbours
  std::array<bool, 9> occupied{};  // neighbour (dx + 1) * 3 + (dy + 1)
  double above = 0;                 // voxels of the block directly above
  const double none = -std::numeric_limits<double>::infinity();
  double highest_column = none, highest_around = none;  // [m]
  t.ForEachLeafInBox(box_lo, box_hi, [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key,
                                         unsigned depth) {
    if (!t.isNodeOccupied(node) || node.count() == 0) return;
    int a[3], z[3];
    clipped(key, depth, box_lo, box_hi, a, z);
    // Voxels of the leaf per column: in and above the block's layer.
    const double n_layer = std::max(0, std::min(z[2], static_cast<int>(hi[2])) - a[2] + 1);
    const double n_above = std::max(0, z[2] - std::max(a[2], hi[2] + 1) + 1);
    const double n_next = std::max(0, std::min(z[2], hi[2] + bv) - std::max(a[2], hi[2] + 1) + 1);
    // Per fine voxel column of the leaf inside the box (one for an unpruned leaf), as the block's own.
    for (int x = a[0]; x <= z[0]; ++x)
      for (int y = a[1]; y <= z[1]; ++y) {
        const int dx = x < lo[0] ? -1 : (x > hi[0] ? 1 : 0), dy = y < lo[1] ? -1 : (y > hi[1] ? 1 : 0);
        const bool own = dx == 0 && dy == 0;
        if (own && n_above == 0) continue;  // the block's own voxels
        const Eigen::Vector3d p(t.keyToCoord(static_cast<octomap::key_type>(x)),
                                t.keyToCoord(static_cast<octomap::key_type>(y)),
                                static_cast<double>(node.mean_elevation()));
        const double h = plane.Height(p);
        highest_around = std::max(highest_around, h);
        if (own) {
          above += n_next;
          highest_column = std::max(highest_column, h);
        } else if (n_layer > 0) {
          around.Add(node, h, n_layer);
          occupied[static_cast<size_t>((dx + 1) * 3 + (dy + 1))] = true;
        }
      }
  });
  const double columns = static_cast<double>(bv) * bv;
  int neighbours = 0;
  for (bool o : occupied) neighbours += o ? 1 : 0;
  std::vector<float>& v = *e;
  v[kNeighbourFill] = static_cast<float>(neighbours / 8.0);
  if (around.n > 0) {
    const double inv = 1.0 / around.n;
    v[kNeighbourHeightDiff] = static_cast<float>(median - around.height * inv);
    v[kNeighbourValueDiff] = static_cast<float>(v[kMeanValue] - around.value * inv);
    v[kNeighbourChromaRDiff] = static_cast<float>(v[kMeanChromaR] - around.r * inv);
    v[kNeighbourChromaGDiff] = static_cast<float>(v[kMeanChromaG] - around.g * inv);
    v[kNeighbourSaturationDiff] = static_cast<float>(v[kMeanVoxelSaturation] - around.saturation * inv);
  }
  v[kFillAbove] = static_cast<float>(std::min(1.0, above / columns));
  v[kFillBelow] = static_cast<float>(std::min(1.0, below / columns));
  if (highest_column > none) v[kHighestAboveInColumn] = static_cast<float>(std::max(0.0, highest_column - median));
  if (highest_around > none) v[kHighestAboveAround] = static_cast<float>(std::max(0.0, highest_around - median));
}

std::optional<BlockFeatures> SemanticMap::ComputeBlockFeatures(const BlockKey& b) const {
  octomap::OcTreeKey lo, hi;
  BlockKeyRange(b, &lo, &hi);
  const SemanticOcTree& t = *tree_;
  const Plane plane = ground_plane_.value_or(Plane{});
  std::vector<float> rgb;          // 3 per voxel, 0..1
  std::vector<double> heights;     // [m]
  const bool extended = options_.extended_features();
  std::vector<Eigen::Vector3d> positions;  // voxel x, y centre and height above the plane [m] (extended)
  double sum_w = 0, sum_r = 0, sum_g = 0, sum_b = 0;
  uint64_t points = 0;
  t.ForEachLeafInBox(lo, hi, [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key,
                                 unsigned depth) {
    if (!t.isNodeOccupied(node) || node.count() == 0) return;
    const int level = static_cast<int>(t.getTreeDepth()) - static_cast<int>(depth);
    const int half = level == 0 ? 0 : (1 << (level - 1));
    int a[3], e[3];
    for (int i = 0; i < 3; ++i) {
      a[i] = std::max<int>(lo[i], key[i] - half);
      e[i] = std::min<int>(hi[i], level == 0 ? key[i] : key[i] + half - 1);
    }
    for (int x = a[0]; x <= e[0]; ++x)
      for (int y = a[1]; y <= e[1]; ++y)
        for (int z = a[2]; z <= e[2]; ++z) {
          (void)z;
          rgb.push_back(node.mean_r() / 255.f);
          rgb.push_back(node.mean_g() / 255.f);
          rgb.push_back(node.mean_b() / 255.f);
          const Eigen::Vector3d p(t.keyToCoord(static_cast<octomap::key_type>(x)),
                                  t.keyToCoord(static_cast<octomap::key_type>(y)),
                                  static_cast<double>(node.mean_elevation()));
          heights.push_back(plane.Height(p));
          if (extended) positions.emplace_back(p.x(), p.y(), heights.back());
          const double w = node.count();
          sum_w += w;
          sum_r += w * node.mean_r();
          sum_g += w * node.mean_g();
          sum_b += w * node.mean_b();
          points += node.count();
        }
  });
  if (heights.empty()) return std::nullopt;
  BlockFeatures f;
  f.key = b;
  const size_t n = heights.size();
  f.voxel_count = static_cast<uint32_t>(n);
  f.point_count = static_cast<uint32_t>(std::min<uint64_t>(points, 0xffffffffu));
  f.mean_rgb = {static_cast<float>(sum_r / sum_w), static_cast<float>(sum_g / sum_w),
                static_cast<float>(sum_b / sum_w)};
  // Median height.
  std::vector<double> h = heights;
  const size_t mid = n / 2;
  std::nth_element(h.begin(), h.begin() + static_cast<long>(mid), h.end());
  double median = h[mid];
  if (n % 2 == 0) {
    const double lower = *std::max_element(h.begin(), h.begin() + static_cast<long>(mid));
    median = 0.5 * (median + lower);
  }
  f.median_height = static_cast<float>(median);
  // Histograms over the voxels' colours.
  cv::Mat rgb_mat(static_cast<int>(n), 1, CV_32FC3, rgb.data());
  cv::Mat hsv;
  cv::cvtColor(rgb_mat, hsv, cv::COLOR_RGB2HSV);
  const float inv_n = 1.f / static_cast<float>(n);
  for (size_t i = 0; i < n; ++i) {
    const cv::Vec3f& px = hsv.at<cv::Vec3f>(static_cast<int>(i), 0);
    f.hue_histogram[static_cast<size_t>(Bin(px[0] / 360.f))] += inv_n;
    f.saturation_histogram[static_cast<size_t>(Bin(px[1]))] += inv_n;
  }
  // HSV of the mean colour.
  cv::Mat mean_mat(1, 1, CV_32FC3,
                   cv::Scalar(f.mean_rgb[0] / 255.f, f.mean_rgb[1] / 255.f, f.mean_rgb[2] / 255.f));
  cv::Mat mean_hsv;
  cv::cvtColor(mean_mat, mean_hsv, cv::COLOR_RGB2HSV);
  const cv::Vec3f& m = mean_hsv.at<cv::Vec3f>(0, 0);
  f.mean_hue = m[0] / 360.f;
  f.mean_saturation = m[1];
  f.ground_truth_label = GroundTruthLabel(b, &f.ground_truth_votes, &f.ground_truth_no_class_votes);
  if (!extended) return f;
  // The lowest occupied voxel in the block's columns, down to 4 blocks below it.
  const int block_voxels = static_cast<int>(hi[0]) - static_cast<int>(lo[0]) + 1;
  double lowest_below = std::numeric_limits<double>::infinity();
  if (lo[2] > 0) {
    octomap::OcTreeKey below_lo = lo, below_hi = hi;
    below_lo[2] = static_cast<octomap::key_type>(std::max(0, static_cast<int>(lo[2]) - kGroundBlocksBelow * block_voxels));
    below_hi[2] = static_cast<octomap::key_type>(lo[2] - 1);
    t.ForEachLeafInBox(below_lo, below_hi, [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key,
                                               unsigned depth) {
      if (!t.isNodeOccupied(node) || node.count() == 0) return;
      const Eigen::Vector3d p(t.keyToCoord(key[0], depth), t.keyToCoord(key[1], depth), static_cast<double>(node.mean_elevation()));
      lowest_below = std::min(lowest_below, plane.Height(p));
    });
  }
  f.extended = ExtendedFeatures(positions, rgb, hsv, median, lowest_below, block_voxels);
  ComputeContextFeatures(b, median, &f.extended);
  return f;
}

}  // namespace octree
}  // namespace terrain
