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
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace octree {

namespace {

int Bin(float value01) {
  const int b = static_cast<int>(std::floor(value01 * kHistogramBins));
  return std::min(kHistogramBins - 1, std::max(0, b));
}

}  // namespace

std::optional<BlockFeatures> SemanticMap::ComputeBlockFeatures(const BlockKey& b) const {
  octomap::OcTreeKey lo, hi;
  BlockKeyRange(b, &lo, &hi);
  const SemanticOcTree& t = *tree_;
  const Plane plane = ground_plane_.value_or(Plane{});
  std::vector<float> rgb;          // 3 per voxel, 0..1
  std::vector<double> heights;     // [m]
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
  return f;
}

}  // namespace octree
}  // namespace terrain
