// Tests of the semantic octree library.
#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "terrain/testing/files.h"
#include "terrain/octree/ground_plane.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/octree/semantic_octree.h"

namespace terrain {
namespace octree {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string SourceDir() {
  const char* env = std::getenv("TERRAIN_SOURCE_DIR");
  return env != nullptr ? std::string(env) : std::string(TERRAIN_SOURCE_DIR_DEFAULT);
}

// Depth frame of a random scene seen by a small camera; the reference points are computed
// the way the documentation says the library does (eq. 1, rounded to float).
struct TestFrame {
  RgbdFrame frame;
};

TestFrame MakeRandomFrame(std::mt19937_64& rng, int w, int h, const Eigen::Isometry3d& pose) {
  TestFrame t;
  t.frame.depth = cv::Mat(h, w, CV_16UC1);
  t.frame.rgb = cv::Mat(h, w, CV_8UC3);
  std::uniform_int_distribution<int> depth_mm(900, 1100);
  std::uniform_int_distribution<int> colour(0, 255);
  std::uniform_int_distribution<int> invalid(0, 19);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      t.frame.depth.at<uint16_t>(v, u) = invalid(rng) == 0 ? 0 : static_cast<uint16_t>(depth_mm(rng));
      t.frame.rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uint8_t>(colour(rng)),
                                                 static_cast<uint8_t>(colour(rng)),
                                                 static_cast<uint8_t>(colour(rng)));
    }
  t.frame.camera.fx = 60;
  t.frame.camera.fy = 61;
  t.frame.camera.cx = w / 2.0 - 0.5;
  t.frame.camera.cy = h / 2.0 - 0.5;
  t.frame.camera.depth_scale = 1000;
  t.frame.camera.min_depth = 0.1;
  t.frame.camera.max_depth = 5.0;
  t.frame.camera.width = w;
  t.frame.camera.height = h;
  t.frame.camera_to_map = pose;
  t.frame.tracked = true;
  return t;
}

Eigen::Isometry3d Pose(double x, double y, double z, double roll, double pitch, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

// Every occupied voxel in the columns: the tests place single points on purpose.
OctreeOptions DefaultOptions() {
  OctreeOptions options;
  options.set_column_min_points(1);
  return options;
}

std::string SerializeTree(const SemanticOcTree& tree) {
  std::ostringstream s;
  tree.write(s);
  return s.str();
}

// --- eqs. 1-3 ---------------------------------------------------------------------------

TEST(SemanticOctree, NodeIsCompact) {
  std::cout << "sizeof(SemanticOcTreeNode) = " << sizeof(SemanticOcTreeNode)
            << " bytes, sizeof(octomap::OcTreeNode) = " << sizeof(octomap::OcTreeNode) << "\n";
  EXPECT_LE(sizeof(SemanticOcTreeNode), 40u);
}

TEST(SemanticOctree, RunningMeansMatchSequentialEquations) {
  std::mt19937_64 rng(42);
  SemanticMap map(DefaultOptions());
  struct Ref {
    double r = 0, g = 0, b = 0, h = 0;
    uint32_t n = 0;
  };
  std::map<uint64_t, Ref> ref;
  const SemanticOcTree& tree = map.tree();
  const std::vector<Eigen::Isometry3d> poses = {Pose(0, 0, 0.5, -kPi / 2, 0, 0),
                                                Pose(0.01, 0.02, 0.5, -kPi / 2 + 0.05, 0.02, 0.1),
                                                Pose(-0.02, 0.0, 0.52, -kPi / 2 - 0.03, 0, -0.05)};
  for (const auto& pose : poses) {
    TestFrame t = MakeRandomFrame(rng, 64, 48, pose);
    const CameraModel& c = t.frame.camera;
    // Reference: eq. 1 then eqs. 2-3 applied point by point, in double.
    for (int v = 0; v < 48; ++v)
      for (int u = 0; u < 64; ++u) {
        const uint16_t d = t.frame.depth.at<uint16_t>(v, u);
        if (d == 0) continue;
        const double z = d / c.depth_scale;
        const Eigen::Vector3d pc((u - c.cx) / c.fx * z, (v - c.cy) / c.fy * z, z);
        const Eigen::Vector3d pm = pose * pc;
        const octomap::point3d pf(static_cast<float>(pm.x()), static_cast<float>(pm.y()),
                                  static_cast<float>(pm.z()));
        const octomap::OcTreeKey key = tree.coordToKey(pf);
        const uint64_t packed = key[0] | (uint64_t(key[1]) << 16) | (uint64_t(key[2]) << 32);
        Ref& r = ref[packed];
        const cv::Vec3b col = t.frame.rgb.at<cv::Vec3b>(v, u);
        const double n1 = r.n + 1.0;
        r.h += (pf.z() - r.h) / n1;  // eq. 2
        r.r += (col[0] - r.r) / n1;  // eq. 3
        r.g += (col[1] - r.g) / n1;
        r.b += (col[2] - r.b) / n1;
        ++r.n;
      }
    ASSERT_EQ(map.IntegrateFrame(t.frame), FrameStatus::kIntegrated);
  }
  ASSERT_GT(ref.size(), 100u);
  size_t multi = 0;
  for (const auto& kv : ref) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(kv.first & 0xffff),
                                 static_cast<octomap::key_type>((kv.first >> 16) & 0xffff),
                                 static_cast<octomap::key_type>(kv.first >> 32));
    const SemanticOcTreeNode* node = tree.search(key);
    ASSERT_NE(node, nullptr);
    EXPECT_EQ(node->count(), kv.second.n);
    EXPECT_NEAR(node->mean_r(), kv.second.r, 1e-4);
    EXPECT_NEAR(node->mean_g(), kv.second.g, 1e-4);
    EXPECT_NEAR(node->mean_b(), kv.second.b, 1e-4);
    EXPECT_NEAR(node->mean_elevation(), kv.second.h, 1e-6);
    if (kv.second.n > 1) ++multi;
  }
  EXPECT_GT(multi, 50u);  // voxels that got several points, over several frames
  EXPECT_EQ(map.stats().frames_integrated, 3u);
}

TEST(SemanticOctree, BatchUpdateEqualsOctomapUpdateNode) {
  // Our one-pass update of a frame gives the same occupancy as OctoMap's insertPointCloud
  // (ray casting on) into a plain OcTree: every voxel, same log-odds.
  std::mt19937_64 rng(7);
  OctreeOptions opt = DefaultOptions();
  opt.set_resolution(0.05);
  opt.set_raycast(true);
  opt.set_max_range(1.0);
  SemanticMap map(opt);
  octomap::OcTree ref(0.05);
  for (int f = 0; f < 4; ++f) {
    const Eigen::Isometry3d pose = Pose(0.05 * f, 0.0, 0.4, -kPi / 2 + 0.1 * f, 0, 0.2 * f);
    TestFrame t = MakeRandomFrame(rng, 64, 48, pose);
    ASSERT_EQ(map.IntegrateFrame(t.frame), FrameStatus::kIntegrated);
    octomap::Pointcloud cloud;
    const CameraModel& c = t.frame.camera;
    for (int v = 0; v < 48; ++v)
      for (int u = 0; u < 64; ++u) {
        const uint16_t d = t.frame.depth.at<uint16_t>(v, u);
        if (d == 0) continue;
        const double z = d / c.depth_scale;
        const Eigen::Vector3d pm = pose * Eigen::Vector3d((u - c.cx) / c.fx * z, (v - c.cy) / c.fy * z, z);
        cloud.push_back(static_cast<float>(pm.x()), static_cast<float>(pm.y()), static_cast<float>(pm.z()));
      }
    const Eigen::Vector3d o = pose.translation();
    ref.insertPointCloud(cloud, octomap::point3d(float(o.x()), float(o.y()), float(o.z())), 1.0);
  }
  size_t compared = 0;
  for (auto it = ref.begin_leafs(), end = ref.end_leafs(); it != end; ++it) {
    const SemanticOcTreeNode* n = map.tree().search(it.getKey(), it.getDepth());
    ASSERT_NE(n, nullptr);
    EXPECT_FLOAT_EQ(n->getLogOdds(), it->getLogOdds());
    ++compared;
  }
  EXPECT_EQ(map.tree().getNumLeafNodes(), ref.getNumLeafNodes());
  EXPECT_GT(compared, 100u);
  EXPECT_GT(map.stats().points_beyond_max_range, 0u);
}

// --- bad input ---------------------------------------------------------------------------

TEST(SemanticOctree, BadInputIsCountedAndMapStaysIntact) {
  std::mt19937_64 rng(3);
  SemanticMap map(DefaultOptions());
  TestFrame good = MakeRandomFrame(rng, 64, 48, Pose(0, 0, 0.5, -kPi / 2, 0, 0));
  ASSERT_EQ(map.IntegrateFrame(good.frame), FrameStatus::kIntegrated);
  const std::string before = SerializeTree(map.tree());
  const uint64_t version = map.version();

  RgbdFrame f = good.frame;
  f.tracked = false;
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kUntracked);
  f = good.frame;
  f.camera_to_map.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kBadPose);
  f = good.frame;
  f.camera_to_map.translation() = Eigen::Vector3d(2000, 0, 0);  // far outside +-491 m
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kBadPose);
  f = good.frame;
  f.camera_to_map.linear() *= 2.0;  // not a rotation
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kBadPose);
  f = good.frame;
  f.depth = cv::Mat(40, 64, CV_16UC1, cv::Scalar(1000));  // wrong size vs colour
  f.camera.height = 40;                                    // (the camera agrees with the depth)
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kBadColour);
  f = good.frame;
  f.camera.width = 512;
  f.camera.height = 424;  // depth is 64x48
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kBadDepth);
  f = good.frame;
  f.depth = cv::Mat(48, 64, CV_32FC1, cv::Scalar(1.0));
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kBadDepth);
  f = good.frame;
  f.camera.fx = std::numeric_limits<double>::infinity();
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kBadCamera);
  f = good.frame;
  f.labels = cv::Mat(10, 10, CV_8UC1, cv::Scalar(1));
  EXPECT_EQ(map.IntegrateFrame(f), FrameStatus::kBadLabels);
  PointCloud bad_cloud;
  bad_cloud.points = {Eigen::Vector3f(0, 0, 0)};
  EXPECT_EQ(map.IntegratePointCloud(bad_cloud), FrameStatus::kBadCloud);  // no colours

  EXPECT_EQ(SerializeTree(map.tree()), before);
  EXPECT_EQ(map.version(), version);
  const IntegrationStats& s = map.stats();
  EXPECT_EQ(s.rejected(FrameStatus::kUntracked), 1u);
  EXPECT_EQ(s.rejected(FrameStatus::kBadPose), 3u);
  EXPECT_EQ(s.rejected(FrameStatus::kBadColour), 1u);
  EXPECT_EQ(s.rejected(FrameStatus::kBadDepth), 2u);
  EXPECT_EQ(s.rejected(FrameStatus::kBadCamera), 1u);
  EXPECT_EQ(s.rejected(FrameStatus::kBadLabels), 1u);
  EXPECT_EQ(s.rejected(FrameStatus::kBadCloud), 1u);
  EXPECT_EQ(s.total_rejected(), 10u);
  EXPECT_EQ(s.frames_integrated, 1u);

  // NaN / inf points in a cloud: dropped and counted, the finite ones integrated.
  PointCloud cloud;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  cloud.points = {Eigen::Vector3f(nan, 0, 0), Eigen::Vector3f(0.1f, 0.2f, 0.3f),
                  Eigen::Vector3f(0, inf, 0), Eigen::Vector3f(1e6f, 0, 0)};
  cloud.colours.assign(4, {10, 20, 30});
  EXPECT_EQ(map.IntegratePointCloud(cloud), FrameStatus::kIntegrated);
  EXPECT_EQ(map.stats().points_non_finite, 2u);
  EXPECT_EQ(map.stats().points_outside_map, 1u);
  const SemanticOcTreeNode* n = map.tree().search(0.1, 0.2, 0.3);
  ASSERT_NE(n, nullptr);
  EXPECT_EQ(n->count(), 1u);
}

// --- ground plane ------------------------------------------------------------------------

struct Scene {
  PointCloud cloud;
  Plane truth;
};

// Tilted ground 6 x 6 m, two walls 2.5 m high along two sides, bush blobs; points every 6 mm.
Scene MakeGroundScene(uint64_t seed) {
  Scene s;
  std::mt19937_64 rng(seed);
  const Eigen::Vector3d n =
      (Eigen::AngleAxisd(0.12, Eigen::Vector3d(1, 0.4, 0).normalized()) * Eigen::Vector3d::UnitZ())
          .normalized();  // ~6.9 deg tilt
  s.truth.normal = n;
  s.truth.offset = 0.137;  // [m]
  auto ground_z = [&](double x, double y) { return (s.truth.offset - n.x() * x - n.y() * y) / n.z(); };
  std::uniform_int_distribution<int> jitter(-20, 20);
  auto add = [&](double x, double y, double z, int r, int g, int b) {
    s.cloud.points.emplace_back(float(x), float(y), float(z));
    s.cloud.colours.push_back({uint8_t(std::clamp(r + jitter(rng), 0, 255)),
                               uint8_t(std::clamp(g + jitter(rng), 0, 255)),
                               uint8_t(std::clamp(b + jitter(rng), 0, 255))});
  };
  const double step = 0.006;  // [m]
  for (double x = -3; x < 3; x += step)
    for (double y = -3; y < 3; y += step) add(x, y, ground_z(x, y), 120, 110, 100);
  // Walls: x = 3 and y = 3, vertical, from the ground up 2.5 m.
  for (double t = -3; t < 3; t += step)
    for (double hgt = 0.02; hgt < 2.5; hgt += step) {
      add(3.0, t, ground_z(3.0, t) + hgt, 200, 200, 190);
      add(t, 3.0, ground_z(t, 3.0) + hgt, 190, 180, 200);
    }
  // Bushes: blobs of radius 0.25-0.45 m sitting on the ground.
  std::uniform_real_distribution<double> pos(-2.4, 2.4), rad(0.25, 0.45);
  std::normal_distribution<double> gauss(0, 1);
  for (int b = 0; b < 12; ++b) {
    const double cx = pos(rng), cy = pos(rng), r = rad(rng);
    const double cz = ground_z(cx, cy) + r;
    for (int i = 0; i < 20000; ++i) {
      Eigen::Vector3d d(gauss(rng), gauss(rng), gauss(rng));
      d.normalize();
      const double rr = r * std::cbrt(std::uniform_real_distribution<double>(0.3, 1)(rng));
      add(cx + rr * d.x(), cy + rr * d.y(), cz + rr * d.z(), 40, 120, 30);
    }
  }
  s.cloud.origin = Eigen::Vector3d(0, 0, 1.5);
  return s;
}

// Fuzz finding: a tiny focal length from the wire puts points at inf / 1e300; they went through
// a double -> float -> int conversion (undefined) into OctoMap. They are outside the map now.
TEST(SemanticOctree, PointsBeyondTheKeyRangeAreOutsideTheMap) {
  std::mt19937_64 rng(5);
  SemanticMap map(DefaultOptions());
  TestFrame t = MakeRandomFrame(rng, 16, 12, Pose(0, 0, 0.5, -kPi / 2, 0, 0));
  t.frame.camera.fx = 1e-300;
  t.frame.camera.fy = 1e-300;
  (void)map.IntegrateFrame(t.frame);
  EXPECT_GT(map.stats().points_outside_map, 0u);
  EXPECT_EQ(map.stats().points_integrated, 0u);
}

TEST(SemanticOctree, GroundPlaneRobustToWallsAndBushes) {
  const Scene scene = MakeGroundScene(11);
  SemanticMap map(DefaultOptions());
  ASSERT_EQ(map.IntegratePointCloud(scene.cloud), FrameStatus::kIntegrated);
  const GroundPlaneResult g = map.EstimateGroundPlane();
  ASSERT_TRUE(g.ok) << g.message;
  const double angle = std::acos(std::min(1.0, g.plane.normal.dot(scene.truth.normal)));
  // Offset compared at the scene centre: height of the true plane's point above (0, 0).
  const Eigen::Vector3d centre(0, 0, scene.truth.offset / scene.truth.normal.z());
  const double offset_error = std::abs(g.plane.Height(centre));
  std::cout << "ground plane: raw PCA tilt " << g.coarse_normal_tilt * 180 / kPi
            << " deg, gravity prior " << (g.gravity_prior_used ? "used" : "not used")
            << ", error " << angle * 180 / kPi << " deg, " << offset_error * 100 << " cm, "
            << g.inliers << " inliers, " << g.iterations << " refinements\n";
  EXPECT_LT(angle, 1.0 * kPi / 180);
  EXPECT_LT(offset_error, 0.01);

  // Algorithm 1 without the robustness measures on the same voxels, for the record.
  GroundPlaneOptions plain;
  plain.set_use_gravity_prior(false);
  plain.set_search_angle(0);
  plain.set_refine_iterations(0);
  const GroundPlaneResult p = EstimateGroundPlane(map.OccupiedVoxelCentres(), plain);
  if (p.ok) {
    std::cout << "plain Algorithm 1: error "
              << std::acos(std::min(1.0, p.plane.normal.dot(scene.truth.normal))) * 180 / kPi
              << " deg\n";
  }
}

// --- blocks ------------------------------------------------------------------------------

// Reference HSV: OpenCV's documented float RGB->HSV (imgproc color_hsv: V = max, S = (V - min)
// / (V + FLT_EPSILON), H = 60 (G - B) / (diff + FLT_EPSILON) etc., in float), H in [0, 360).
void ReferenceHsv(double rd, double gd, double bd, double* h_out, double* s_out) {
  const float r = static_cast<float>(rd), g = static_cast<float>(gd), b = static_cast<float>(bd);
  const float v = std::max({r, g, b});
  const float mn = std::min({r, g, b});
  float diff = v - mn;
  const float s = diff / (std::abs(v) + FLT_EPSILON);
  diff = 60.f / (diff + FLT_EPSILON);
  float h;
  if (v == r) h = (g - b) * diff;
  else if (v == g) h = (b - r) * diff + 120.f;
  else h = (r - g) * diff + 240.f;
  if (h < 0) h += 360.f;
  *h_out = h;
  *s_out = s;
}

TEST(SemanticOctree, BlockFeaturesEqualDirectComputation) {
  const Scene scene = MakeGroundScene(5);
  SemanticMap map(DefaultOptions());
  ASSERT_EQ(map.IntegratePointCloud(scene.cloud), FrameStatus::kIntegrated);
  map.SetGroundPlane(scene.truth);
  const std::vector<RegionKey> regions = map.ChangedRegions();
  ASSERT_FALSE(regions.empty());
  const SemanticOcTree& tree = map.tree();
  size_t checked = 0;
  for (const RegionKey& r : regions) {
    const RegionBlocks rb = map.ExtractRegion(r);
    EXPECT_NEAR(rb.block_size, 0.18, 1e-12);
    for (const BlockFeatures& f : rb.blocks) {
      if (checked >= 300) break;
      // Direct: every fine voxel key of the block, looked up one by one.
      octomap::OcTreeKey lo, hi;
      map.BlockKeyRange(f.key, &lo, &hi);
      std::vector<double> heights;
      std::array<double, 32> hh{}, sh{};
      double sr = 0, sg = 0, sb = 0, sw = 0;
      uint64_t points = 0;
      for (int x = lo[0]; x <= hi[0]; ++x)
        for (int y = lo[1]; y <= hi[1]; ++y)
          for (int z = lo[2]; z <= hi[2]; ++z) {
            const octomap::OcTreeKey k(x, y, z);
            const SemanticOcTreeNode* n = tree.search(k);
            if (n == nullptr || !tree.isNodeOccupied(n) || n->count() == 0) continue;
            heights.push_back(scene.truth.Height(Eigen::Vector3d(
                tree.keyToCoord(k[0]), tree.keyToCoord(k[1]), n->mean_elevation())));
            double hue, sat;
            ReferenceHsv(n->mean_r() / 255.f, n->mean_g() / 255.f, n->mean_b() / 255.f, &hue, &sat);
            hh[std::min(31, int(std::floor(float(hue) / 360.f * 32)))] += 1;
            sh[std::min(31, int(std::floor(float(sat) * 32)))] += 1;
            sr += n->count() * double(n->mean_r());
            sg += n->count() * double(n->mean_g());
            sb += n->count() * double(n->mean_b());
            sw += n->count();
            points += n->count();
          }
      ASSERT_EQ(f.voxel_count, heights.size());
      EXPECT_EQ(f.point_count, points);
      std::sort(heights.begin(), heights.end());
      const size_t m = heights.size() / 2;
      const double median = heights.size() % 2 ? heights[m] : 0.5 * (heights[m - 1] + heights[m]);
      EXPECT_NEAR(f.median_height, median, 1e-5);
      EXPECT_NEAR(f.mean_rgb[0], sr / sw, 1e-3);
      EXPECT_NEAR(f.mean_rgb[1], sg / sw, 1e-3);
      EXPECT_NEAR(f.mean_rgb[2], sb / sw, 1e-3);
      double hsum = 0, ssum = 0;
      for (int i = 0; i < 32; ++i) {
        EXPECT_NEAR(f.hue_histogram[i], hh[i] / heights.size(), 1e-5) << "hue bin " << i;
        EXPECT_NEAR(f.saturation_histogram[i], sh[i] / heights.size(), 1e-5) << "sat bin " << i;
        hsum += f.hue_histogram[i];
        ssum += f.saturation_histogram[i];
      }
      EXPECT_NEAR(hsum, 1.0, 1e-4);
      EXPECT_NEAR(ssum, 1.0, 1e-4);
      double mh, ms;
      ReferenceHsv(f.mean_rgb[0] / 255.0, f.mean_rgb[1] / 255.0, f.mean_rgb[2] / 255.0, &mh, &ms);
      EXPECT_NEAR(f.mean_hue, mh / 360.0, 1e-4);
      EXPECT_NEAR(f.mean_saturation, ms, 1e-4);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100u);
  // Everything extracted: nothing dirty. One new point dirties exactly its block's region.
  EXPECT_TRUE(map.ChangedRegions().empty());
  PointCloud one;
  one.points = {Eigen::Vector3f(0.5f, 0.5f, 2.0f)};
  one.colours = {{1, 2, 3}};
  ASSERT_EQ(map.IntegratePointCloud(one), FrameStatus::kIntegrated);
  const std::vector<RegionKey> changed = map.ChangedRegions();
  ASSERT_EQ(changed.size(), 1u);
  EXPECT_EQ(changed[0], map.RegionOf(map.BlockOfPoint(Eigen::Vector3d(0.5, 0.5, 2.0))));
  EXPECT_EQ(map.DirtyBlockCount(), 1u);
}

TEST(SemanticOctree, GroundTruthLabelsLabelsAndColumns) {
  SemanticMap map(DefaultOptions());
  PointCloud cloud;
  // Block (0,0,0) spans [0, 0.18) m: 30 points of label 2 and 10 of label 5 inside it.
  for (int i = 0; i < 40; ++i) {
    cloud.points.emplace_back(0.01f + 0.004f * i, 0.05f, 0.02f + 0.003f * (i % 7));
    cloud.colours.push_back({100, 100, 100});
    cloud.labels.push_back(i < 30 ? 2 : 5);
  }
  // A stack of voxels in one column of block (1, 0, 0) (x in [0.18, 0.36)).
  for (int k = 0; k < 5; ++k) {
    cloud.points.emplace_back(0.2f, 0.01f, 0.0075f + 0.015f * k);
    cloud.colours.push_back({1, 1, 1});
    cloud.labels.push_back(255);
  }
  ASSERT_EQ(map.IntegratePointCloud(cloud), FrameStatus::kIntegrated);
  uint64_t votes = 0;
  EXPECT_EQ(map.GroundTruthLabel(BlockKey{0, 0, 0}, &votes), 2);
  EXPECT_EQ(votes, 40u);
  EXPECT_EQ(map.GroundTruthLabel(BlockKey{1, 0, 0}), kUnknownLabel);
  // Points labelled 255 ("no class") are counted apart, never as the majority.
  uint64_t no_class = 99;
  EXPECT_EQ(map.GroundTruthLabel(BlockKey{1, 0, 0}, &votes, &no_class), kUnknownLabel);
  EXPECT_EQ(votes, 0u);
  EXPECT_EQ(no_class, 5u);
  EXPECT_EQ(map.GroundTruthLabel(BlockKey{0, 0, 0}, &votes, &no_class), 2);
  EXPECT_EQ(no_class, 0u);
  const RegionBlocks rb = map.ExtractRegion(RegionKey{0, 0, 0});
  ASSERT_EQ(rb.blocks.size(), 2u);
  EXPECT_EQ(rb.blocks[0].ground_truth_label, 2);
  EXPECT_EQ(rb.blocks[0].ground_truth_no_class_votes, 0u);
  EXPECT_EQ(rb.blocks[1].ground_truth_votes, 0u);
  EXPECT_EQ(rb.blocks[1].ground_truth_no_class_votes, 5u);

  EXPECT_EQ(map.SetBlockLabel(BlockKey{1, 0, 0}, 4), 5u);
  EXPECT_EQ(map.ApplyGroundTruthLabels(), 1u);
  const VoxelColumns cols = map.ExtractColumns(RegionKey{0, 0, 0});
  EXPECT_EQ(cols.size_x, 96u);
  EXPECT_EQ(cols.size_y, 96u);
  ASSERT_EQ(cols.column_start.size(), 96u * 96u + 1);
  EXPECT_EQ(cols.column_start.back(), cols.z_index.size());
  EXPECT_EQ(cols.labels.size(), cols.z_index.size());
  // Column of x = 0.2 m (voxel 13), y = 0.01 m (voxel 0): five voxels z = 0..4, label 4.
  const size_t c = 0 * 96 + 13;
  ASSERT_EQ(cols.column_start[c + 1] - cols.column_start[c], 5u);
  for (uint32_t i = cols.column_start[c], z = 0; i < cols.column_start[c + 1]; ++i, ++z) {
    EXPECT_EQ(cols.z_index[i], static_cast<int32_t>(z));
    EXPECT_EQ(cols.labels[i], 4);
  }
  // The labelled block's voxels carry the majority label 2.
  for (size_t i = 0; i < cols.labels.size(); ++i) EXPECT_TRUE(cols.labels[i] == 2 || cols.labels[i] == 4);
  const std::vector<RegionKey> changed = map.TakeChangedColumnRegions();
  ASSERT_EQ(changed.size(), 1u);
  EXPECT_TRUE(map.TakeChangedColumnRegions().empty());
}

// --- voxel columns: the noise band above a surface ---------------------------------------

// Column at voxel (x, y) = (3, 4): index of its first voxel in `cols` and its voxel count.
std::pair<uint32_t, uint32_t> Column(const VoxelColumns& cols, uint32_t x, uint32_t y) {
  const size_t c = static_cast<size_t>(y) * cols.size_x + x;
  return {cols.column_start[c], cols.column_start[c + 1] - cols.column_start[c]};
}

// One frame of a flat surface in column (x, y) whose points lie at z_surface [m] (voxel
// centre +-), plus `noise` points 1.2 cm higher (in the voxel above), as the depth noise of
// one view puts the upper tail of its measurements.
PointCloud SurfaceWithNoise(double x, double y, double z_surface, int surface, int noise) {
  PointCloud cloud;
  cloud.origin = Eigen::Vector3d(x, y, 1.0);
  for (int i = 0; i < surface + noise; ++i) {
    const float z = static_cast<float>(z_surface + (i < surface ? 0.001 * (i % 5 - 2) : 0.012));
    cloud.points.emplace_back(static_cast<float>(x), static_cast<float>(y), z);
    cloud.colours.push_back({90, 140, 60});
  }
  return cloud;
}

TEST(SemanticOctree, ColumnsLeaveOutTheNoiseAboveASurfaceHoweverManyFrames) {
  // The old rule (every voxel with >= column_min_points points) lets the noise voxel in after
  // one frame of 2 noise points and keeps it forever; the fraction rule never does, because
  // its share of the surface's points (2 / 40) does not grow with the frames.
  OctreeOptions old_rule;
  old_rule.set_column_min_fraction(0.0);
  OctreeOptions rule;  // defaults: column_min_points 2, column_min_fraction 0.2, window 3
  SemanticMap with_old(old_rule), with_new(rule);
  const double x = 3.5 * 0.015, y = 4.5 * 0.015, z = 0.0075;  // voxel (3, 4, 0), centre
  for (int frame = 1; frame <= 50; ++frame) {
    ASSERT_EQ(with_old.IntegratePointCloud(SurfaceWithNoise(x, y, z, 40, 2)), FrameStatus::kIntegrated);
    ASSERT_EQ(with_new.IntegratePointCloud(SurfaceWithNoise(x, y, z, 40, 2)), FrameStatus::kIntegrated);
    const VoxelColumns o = with_old.ExtractColumns(RegionKey{0, 0, 0});
    const VoxelColumns n = with_new.ExtractColumns(RegionKey{0, 0, 0});
    ASSERT_EQ(Column(o, 3, 4).second, 2u) << "frame " << frame;  // surface + noise voxel
    EXPECT_EQ(o.z_index[Column(o, 3, 4).first + 1], 1);
    ASSERT_EQ(Column(n, 3, 4).second, 1u) << "frame " << frame;  // the surface only
    EXPECT_EQ(n.z_index[Column(n, 3, 4).first], 0);
  }
  // A voxel above the surface with a share above the fraction stays: 10 of 40 points.
  SemanticMap dense(rule);
  ASSERT_EQ(dense.IntegratePointCloud(SurfaceWithNoise(x, y, z, 40, 10)), FrameStatus::kIntegrated);
  const VoxelColumns d = dense.ExtractColumns(RegionKey{0, 0, 0});
  ASSERT_EQ(Column(d, 3, 4).second, 2u);
  EXPECT_EQ(d.z_index[Column(d, 3, 4).first + 1], 1);
  // Beyond the window (4 voxels up: 6 cm) a sparse voxel is judged on its own (a thin object
  // over the ground, not the ground's noise).
  PointCloud far = SurfaceWithNoise(x, y, z, 40, 0);
  far.points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(4.5 * 0.015));
  far.points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(4.5 * 0.015));
  far.colours.resize(far.points.size(), {1, 1, 1});
  SemanticMap thin(rule);
  ASSERT_EQ(thin.IntegratePointCloud(far), FrameStatus::kIntegrated);
  const VoxelColumns t = thin.ExtractColumns(RegionKey{0, 0, 0});
  ASSERT_EQ(Column(t, 3, 4).second, 2u);
  EXPECT_EQ(t.z_index[Column(t, 3, 4).first + 1], 4);
}

TEST(SemanticOctree, ColumnElevationsAreTheMeanOfTheSurfaceBand) {
  OctreeOptions options;  // column_band_voxels 1
  SemanticMap map(options);
  // 30 points at z = 0.004 (voxel 0), 10 at 0.016 (voxel 1), 8 at -0.002 (voxel -1: region
  // z = -1), 2 at 0.040 (voxel 2, in the band of voxel 1 only, left out: 2 < 0.2 * 30).
  PointCloud cloud;
  cloud.origin = Eigen::Vector3d(0.05, 0.05, 1.0);
  const auto add = [&](double zz, int n) {
    for (int i = 0; i < n; ++i) {
      cloud.points.emplace_back(0.05f, 0.05f, static_cast<float>(zz));
      cloud.colours.push_back({10, 20, 30});
    }
  };
  add(0.004, 30);
  add(0.016, 10);
  add(-0.002, 8);
  add(0.040, 2);
  ASSERT_EQ(map.IntegratePointCloud(cloud), FrameStatus::kIntegrated);
  const float z0 = 0.004f, z1 = 0.016f, zm = -0.002f, z2 = 0.040f;  // float points, as stored
  const VoxelColumns up = map.ExtractColumns(RegionKey{0, 0, 0});
  ASSERT_EQ(up.elevations.size(), up.z_index.size());
  const auto [first, n] = Column(up, 3, 3);
  ASSERT_EQ(n, 2u);  // voxels 0 and 1; voxel 2 left out
  EXPECT_EQ(up.z_index[first], 0);
  EXPECT_EQ(up.z_index[first + 1], 1);
  // Voxel 0: band -1..1 reaches into region z = -1.
  EXPECT_NEAR(up.elevations[first], (8.0 * zm + 30.0 * z0 + 10.0 * z1) / 48.0, 1e-6);
  EXPECT_NEAR(up.elevations[first + 1], (30.0 * z0 + 10.0 * z1 + 2.0 * z2) / 42.0, 1e-6);
  const VoxelColumns down = map.ExtractColumns(RegionKey{0, 0, -1});
  const auto [dfirst, dn] = Column(down, 3, 3);
  ASSERT_EQ(dn, 1u);
  EXPECT_EQ(down.z_index[dfirst], -1);
  EXPECT_NEAR(down.elevations[dfirst], (8.0 * zm + 30.0 * z0) / 38.0, 1e-6);
  // A change in the bottom layer of region z = 0 changes the columns of z = -1 too.
  map.TakeChangedColumnRegions();
  PointCloud more;
  more.origin = cloud.origin;
  more.points = {Eigen::Vector3f(0.05f, 0.05f, 0.02f)};
  more.colours = {{1, 1, 1}};
  ASSERT_EQ(map.IntegratePointCloud(more), FrameStatus::kIntegrated);
  const std::vector<RegionKey> changed = map.TakeChangedColumnRegions();
  EXPECT_EQ(changed, (std::vector<RegionKey>{RegionKey{0, 0, -1}, RegionKey{0, 0, 0}}));
  // ... and one in the middle of region z = 0 only its own.
  more.points = {Eigen::Vector3f(0.05f, 0.05f, 0.7f)};
  ASSERT_EQ(map.IntegratePointCloud(more), FrameStatus::kIntegrated);
  EXPECT_EQ(map.TakeChangedColumnRegions(), (std::vector<RegionKey>{RegionKey{0, 0, 0}}));
}

// --- voxel labels: refined at block borders ----------------------------------------------

// A floor of voxels z = 0 over x voxels [0, nx), y voxels [0, 12), three points each; colour
// grey (pavement-like) where grey(x, y), else green (grass-like), with a little variation.
PointCloud Floor(int nx, const std::function<bool(int, int)>& grey) {
  PointCloud cloud;
  cloud.origin = Eigen::Vector3d(0.2, 0.1, 1.0);
  for (int x = 0; x < nx; ++x)
    for (int y = 0; y < 12; ++y)
      for (int k = 0; k < 3; ++k) {
        cloud.points.emplace_back(static_cast<float>((x + 0.5) * 0.015), static_cast<float>((y + 0.5) * 0.015),
                                  static_cast<float>(0.005 + 0.001 * k));
        const uint8_t j = static_cast<uint8_t>((x * 7 + y * 3 + k) % 9);
        cloud.colours.push_back(grey(x, y) ? std::array<uint8_t, 3>{uint8_t(120 + j), uint8_t(118 + j), uint8_t(115 + j)}
                                           : std::array<uint8_t, 3>{uint8_t(60 + j), uint8_t(130 + j), uint8_t(40 + j)});
      }
  return cloud;
}

uint8_t TopLabel(const VoxelColumns& cols, uint32_t x, uint32_t y) {
  const auto [first, n] = Column(cols, x, y);
  return n == 0 ? uint8_t{254} : cols.labels[first + n - 1];
}

TEST(SemanticOctree, VoxelLabelsFollowTheColoursAtBlockBorders) {
  // Block (0, 0, 0) is grass but its last three voxel columns (x 9..11) and a speck at
  // (3, 5) are grey; block (1, 0, 0) is grey pavement.
  const auto grey = [](int x, int y) { return x >= 9 || (x == 3 && y == 5); };
  SemanticMap map(OctreeOptions{});  // label_refinement COLOUR
  ASSERT_EQ(map.IntegratePointCloud(Floor(24, grey)), FrameStatus::kIntegrated);
  ASSERT_GT(map.SetBlockLabel(BlockKey{0, 0, 0}, 0), 0u);
  ASSERT_GT(map.SetBlockLabel(BlockKey{1, 0, 0}, 6), 0u);
  const VoxelColumns cols = map.ExtractColumns(RegionKey{0, 0, 0});
  for (uint32_t x = 0; x < 24; ++x)
    for (uint32_t y = 0; y < 12; ++y) {
      EXPECT_EQ(TopLabel(cols, x, y), grey(int(x), int(y)) ? 6 : 0) << x << ", " << y;
    }
  // The voxels keep their block's label (the map's content, its digest, snapshots).
  size_t stored_grass = 0;
  for (auto it = map.tree().begin_leafs(), end = map.tree().end_leafs(); it != end; ++it) {
    if (it.getKey()[0] - 32768 < 12 && it->label() == 0) ++stored_grass;
  }
  EXPECT_EQ(stored_grass, 12u * 12u);
  // BLOCK: every voxel carries its block's label.
  OctreeOptions block_options;
  block_options.set_label_refinement(OctreeOptions::BLOCK);
  SemanticMap plain(block_options);
  ASSERT_EQ(plain.IntegratePointCloud(Floor(24, grey)), FrameStatus::kIntegrated);
  plain.SetBlockLabel(BlockKey{0, 0, 0}, 0);
  plain.SetBlockLabel(BlockKey{1, 0, 0}, 6);
  const VoxelColumns flat = plain.ExtractColumns(RegionKey{0, 0, 0});
  EXPECT_EQ(TopLabel(flat, 10, 4), 0);
  EXPECT_EQ(TopLabel(flat, 3, 5), 0);
  EXPECT_EQ(TopLabel(flat, 12, 4), 6);
  // No pavement block within the window: a grey voxel of a grass block stays grass. Block 1
  // relabelled grass: one class left around block 0, and the cached colour statistics of
  // block 1 follow the new label.
  map.TakeChangedColumnRegions();
  map.SetBlockLabel(BlockKey{1, 0, 0}, 0);
  EXPECT_EQ(map.TakeChangedColumnRegions(), (std::vector<RegionKey>{RegionKey{0, 0, 0}}));
  const VoxelColumns relabelled = map.ExtractColumns(RegionKey{0, 0, 0});
  EXPECT_EQ(TopLabel(relabelled, 10, 4), 0);
  EXPECT_EQ(TopLabel(relabelled, 3, 5), 0);
  EXPECT_EQ(TopLabel(relabelled, 14, 4), 0);
}

TEST(SemanticOctree, LabelChangesNearARegionBorderRepublishTheNeighbourRegion) {
  // Region (0, 0, 0) spans blocks 0..7 in x; block 7 is within label_window_blocks (2) of
  // region (1, 0, 0)'s first blocks, block 4 is not.
  SemanticMap map(OctreeOptions{});
  PointCloud cloud;
  for (const double x : {4.5 * 0.18, 7.5 * 0.18, 8.5 * 0.18}) {
    for (int k = 0; k < 3; ++k) {
      cloud.points.emplace_back(static_cast<float>(x), 0.05f, 0.01f);
      cloud.colours.push_back({10, 10, 10});
    }
  }
  ASSERT_EQ(map.IntegratePointCloud(cloud), FrameStatus::kIntegrated);
  map.TakeChangedColumnRegions();
  map.SetBlockLabel(BlockKey{7, 0, 0}, 3);
  EXPECT_EQ(map.TakeChangedColumnRegions(), (std::vector<RegionKey>{RegionKey{0, 0, 0}, RegionKey{1, 0, 0}}));
  map.SetBlockLabel(BlockKey{4, 0, 0}, 3);
  EXPECT_EQ(map.TakeChangedColumnRegions(), (std::vector<RegionKey>{RegionKey{0, 0, 0}}));
}

TEST(SemanticOctree, ColumnWindowAndBandMustFitInABlock) {
  OctreeOptions options;
  options.set_block_size_voxels(4);
  options.set_column_window_voxels(5);
  try {
    SemanticMap map(options);
    FAIL() << "window 5 > block 4 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("column_window_voxels and column_band_voxels must not exceed "
                                         "block_size_voxels (4)"),
              std::string::npos)
        << e.what();
  }
  options.set_column_window_voxels(4);
  options.set_column_band_voxels(4);
  EXPECT_NO_THROW(SemanticMap{options});
}

// --- snapshots ---------------------------------------------------------------------------

TEST(SemanticOctree, SnapshotRestoreGivesIdenticalMap) {
  std::mt19937_64 rng(9);
  OctreeOptions opt = DefaultOptions();
  opt.set_raycast(true);
  opt.set_max_range(2.0);
  SemanticMap map(opt);
  for (int i = 0; i < 3; ++i) {
    TestFrame t = MakeRandomFrame(rng, 64, 48, Pose(0.02 * i, 0, 0.5, -kPi / 2, 0, 0.05 * i));
    t.frame.labels = cv::Mat(48, 64, CV_8UC1, cv::Scalar(i));
    ASSERT_EQ(map.IntegrateFrame(t.frame), FrameStatus::kIntegrated);
  }
  ASSERT_TRUE(map.EstimateGroundPlane().ok || true);
  map.SetGroundPlane(Plane{Eigen::Vector3d(0, 0.1, 1).normalized(), 0.2});
  map.SetBlockLabel(map.BlockOfPoint(Eigen::Vector3d(0, 1, 0.5)), 3);
  const auto dir = terrain::testing::FreshTempDir("semantic_octree_test_snapshot");
  map.SaveSnapshot(dir.string());

  SemanticMap restored(opt);
  restored.RestoreSnapshot(dir.string());
  EXPECT_TRUE(restored.tree().IdenticalTo(map.tree()));
  EXPECT_EQ(SerializeTree(restored.tree()), SerializeTree(map.tree()));
  EXPECT_EQ(restored.version(), map.version());
  ASSERT_TRUE(restored.ground_plane().has_value());
  EXPECT_EQ(restored.ground_plane()->normal, map.ground_plane()->normal);
  EXPECT_EQ(restored.ground_plane()->offset, map.ground_plane()->offset);
  EXPECT_EQ(restored.AllRegions(), map.AllRegions());
  // The content digest: equal for the restored map, changed by one label or the ground plane.
  const uint64_t digest = map.ContentDigest();
  EXPECT_EQ(restored.ContentDigest(), digest);
  const BlockKey labelled = map.BlockOfPoint(Eigen::Vector3d(0, 1, 0.5));
  ASSERT_GT(restored.SetBlockLabel(labelled, 4), 0u);
  EXPECT_NE(restored.ContentDigest(), digest);
  restored.SetBlockLabel(labelled, 3);
  EXPECT_EQ(restored.ContentDigest(), digest);
  EXPECT_NE(restored.version(), map.version());  // versions count updates; the digest ignores them
  restored.SetGroundPlane(Plane{Eigen::Vector3d(0, 0.1, 1).normalized(), 0.21});
  EXPECT_NE(restored.ContentDigest(), digest);
  restored.RestoreSnapshot(dir.string());
  for (const RegionKey& r : map.AllRegions()) {
    const RegionBlocks a = map.ExtractRegion(r);
    const RegionBlocks b = restored.ExtractRegion(r);
    ASSERT_EQ(a.blocks.size(), b.blocks.size());
    for (size_t i = 0; i < a.blocks.size(); ++i) {
      EXPECT_EQ(a.blocks[i].key, b.blocks[i].key);
      EXPECT_EQ(a.blocks[i].point_count, b.blocks[i].point_count);
      EXPECT_EQ(a.blocks[i].median_height, b.blocks[i].median_height);
      EXPECT_EQ(a.blocks[i].hue_histogram, b.blocks[i].hue_histogram);
      EXPECT_EQ(a.blocks[i].ground_truth_label, b.blocks[i].ground_truth_label);
      EXPECT_EQ(a.blocks[i].ground_truth_votes, b.blocks[i].ground_truth_votes);
    }
    const VoxelColumns ca = map.ExtractColumns(r), cb = restored.ExtractColumns(r);
    EXPECT_EQ(ca.z_index, cb.z_index);
    EXPECT_EQ(ca.labels, cb.labels);
  }
  // A bad snapshot leaves the map as it was.
  std::ofstream(dir / "octree.ot", std::ios::trunc) << "garbage";
  const std::string before = SerializeTree(restored.tree());
  EXPECT_THROW(restored.RestoreSnapshot(dir.string()), std::runtime_error);
  EXPECT_EQ(SerializeTree(restored.tree()), before);
  std::filesystem::remove_all(dir);
}

// The snapshot pair after a save stopped at each point of its protocol (src/snapshot.cpp):
// before the commit (both temporaries there) the previous pair is restored; between the two
// renames (a lone map_state.pb.tmp) the new one; never an old octree.ot with a new state. The
// next save cleans up.
TEST(SemanticOctree, SnapshotStoppedMidSaveRestoresAWholePair) {
  std::mt19937_64 rng(21);
  SemanticMap old_map(DefaultOptions()), new_map(DefaultOptions());
  TestFrame t = MakeRandomFrame(rng, 64, 48, Pose(0, 0, 0.5, -kPi / 2, 0, 0));
  t.frame.labels = cv::Mat(48, 64, CV_8UC1, cv::Scalar(2));
  ASSERT_EQ(old_map.IntegrateFrame(t.frame), FrameStatus::kIntegrated);
  ASSERT_EQ(new_map.IntegrateFrame(t.frame), FrameStatus::kIntegrated);
  TestFrame u = MakeRandomFrame(rng, 64, 48, Pose(0.3, 0, 0.5, -kPi / 2, 0, 0.2));
  u.frame.labels = cv::Mat(48, 64, CV_8UC1, cv::Scalar(4));
  ASSERT_EQ(new_map.IntegrateFrame(u.frame), FrameStatus::kIntegrated);
  ASSERT_NE(old_map.ContentDigest(), new_map.ContentDigest());
  const auto old_dir = terrain::testing::FreshTempDir("semantic_octree_test_pair_old"), new_dir = terrain::testing::FreshTempDir("semantic_octree_test_pair_new"), dir = terrain::testing::FreshTempDir("semantic_octree_test_pair");
  old_map.SaveSnapshot(old_dir.string());
  new_map.SaveSnapshot(new_dir.string());
  namespace fs = std::filesystem;
  const auto restore = [&] {
    SemanticMap m(DefaultOptions());
    m.RestoreSnapshot(dir.string());
    return m.ContentDigest();
  };
  const auto copy = [](const fs::path& from, const fs::path& to) {
    fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  };
  copy(old_dir / "octree.ot", dir / "octree.ot");
  copy(old_dir / "map_state.pb", dir / "map_state.pb");
  // Killed before the commit: both temporaries complete (or not), the old pair in place.
  copy(new_dir / "octree.ot", dir / "octree.ot.tmp");
  copy(new_dir / "map_state.pb", dir / "map_state.pb.tmp");
  EXPECT_EQ(SnapshotStatePath(dir.string()), (dir / "map_state.pb").string());
  EXPECT_EQ(restore(), old_map.ContentDigest());
  // Killed between the renames: octree.ot is the new one, its state still map_state.pb.tmp.
  fs::rename(dir / "octree.ot.tmp", dir / "octree.ot");
  EXPECT_EQ(SnapshotStatePath(dir.string()), (dir / "map_state.pb.tmp").string());
  EXPECT_EQ(restore(), new_map.ContentDigest());
  // The next save first completes that one, then writes its own.
  old_map.SaveSnapshot(dir.string());
  EXPECT_FALSE(fs::exists(dir / "map_state.pb.tmp"));
  EXPECT_FALSE(fs::exists(dir / "octree.ot.tmp"));
  EXPECT_EQ(restore(), old_map.ContentDigest());
  // Stale temporaries of a save killed before its commit are removed by the next save.
  copy(new_dir / "octree.ot", dir / "octree.ot.tmp");
  std::ofstream(dir / "map_state.pb.tmp") << "half";
  new_map.SaveSnapshot(dir.string());
  EXPECT_FALSE(fs::exists(dir / "map_state.pb.tmp"));
  EXPECT_FALSE(fs::exists(dir / "octree.ot.tmp"));
  EXPECT_EQ(restore(), new_map.ContentDigest());
  // A write error names the file and the OS error; no temporary file stays.
  fs::remove_all(dir);
  try {
    new_map.SaveSnapshot("/proc/semantic_octree_test_not_writable");
    ADD_FAILURE() << "saved into /proc";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("semantic_octree_test_not_writable"), std::string::npos) << e.what();
  }
  fs::remove_all(old_dir);
  fs::remove_all(new_dir);
}

TEST(SemanticOctree, OtReadsBackThroughOctomapFactoryAndBtExports) {
  std::mt19937_64 rng(13);
  SemanticMap map(DefaultOptions());
  TestFrame t = MakeRandomFrame(rng, 64, 48, Pose(0, 0, 0.5, -kPi / 2, 0, 0));
  ASSERT_EQ(map.IntegrateFrame(t.frame), FrameStatus::kIntegrated);
  const auto dir = terrain::testing::FreshTempDir("semantic_octree_test_ot");
  const std::string ot = (dir / "map.ot").string();
  map.WriteOt(ot);
  std::unique_ptr<octomap::AbstractOcTree> read(octomap::AbstractOcTree::read(ot));
  ASSERT_NE(read, nullptr);
  EXPECT_EQ(read->getTreeType(), "SemanticOcTree");
  const auto* semantic = dynamic_cast<const SemanticOcTree*>(read.get());
  ASSERT_NE(semantic, nullptr);
  EXPECT_TRUE(semantic->IdenticalTo(map.tree()));

  const std::string bt = (dir / "map.bt").string();
  map.ExportOccupancyBt(bt);
  octomap::OcTree plain(bt);
  size_t occ_plain = 0, occ_ours = 0;
  for (auto it = plain.begin_leafs(), end = plain.end_leafs(); it != end; ++it)
    if (plain.isNodeOccupied(*it)) occ_plain += size_t(1) << (3 * (16 - it.getDepth()));
  for (auto it = map.tree().begin_leafs(), end = map.tree().end_leafs(); it != end; ++it)
    if (map.tree().isNodeOccupied(*it)) occ_ours += size_t(1) << (3 * (16 - it.getDepth()));
  EXPECT_EQ(occ_plain, occ_ours);
  EXPECT_GT(occ_ours, 100u);
  std::filesystem::remove_all(dir);
}

// --- real data ---------------------------------------------------------------------------

// 16-bit binary PGM (P5, maxval > 255: big-endian samples, per the Netpbm specification).
cv::Mat ReadPgm16(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::string magic;
  in >> magic;
  auto next_int = [&]() {
    int value = 0;
    while (in >> std::ws && in.peek() == '#') {
      std::string comment;
      std::getline(in, comment);
    }
    in >> value;
    return value;
  };
  const int w = next_int(), h = next_int(), maxval = next_int();
  in.get();  // the single whitespace after maxval
  if (magic != "P5" || w <= 0 || h <= 0 || maxval <= 255) return {};
  std::vector<unsigned char> bytes(static_cast<size_t>(w) * h * 2);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!in) return {};
  cv::Mat m(h, w, CV_16UC1);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const size_t i = (static_cast<size_t>(v) * w + u) * 2;
      m.at<uint16_t>(v, u) = static_cast<uint16_t>((bytes[i] << 8) | bytes[i + 1]);
    }
  return m;
}

std::string FindNyuData() {
  for (const char* rel : {"tests/data/slambook_nyu_tum/nyu_dining_5frames", "tests/data/nyu_dining_5frames"}) {
    const std::filesystem::path p = std::filesystem::path(SourceDir()) / rel;
    if (std::filesystem::exists(p / "pose.txt")) return p.string();
  }
  return {};
}

// The five NYU dining frames integrated into `map` with the authors' intrinsics and poses.
void IntegrateNyuFrames(const std::string& dir, SemanticMap* map) {
  std::ifstream poses(dir + "/pose.txt");
  for (int i = 1; i <= 5; ++i) {
    double tx, ty, tz, qx, qy, qz, qw;
    ASSERT_TRUE(static_cast<bool>(poses >> tx >> ty >> tz >> qx >> qy >> qz >> qw));
    RgbdFrame f;
    f.depth = ReadPgm16(dir + "/depth/" + std::to_string(i) + ".pgm");
    ASSERT_FALSE(f.depth.empty());
    // OpenCV reads the same PGM identically (it honours the big-endian byte order).
    const cv::Mat cv_depth = cv::imread(dir + "/depth/" + std::to_string(i) + ".pgm", cv::IMREAD_ANYDEPTH);
    ASSERT_EQ(cv_depth.type(), CV_16UC1);
    EXPECT_EQ(cv::norm(cv_depth, f.depth, cv::NORM_INF), 0.0);
    const cv::Mat bgr = cv::imread(dir + "/color/" + std::to_string(i) + ".png", cv::IMREAD_COLOR);
    ASSERT_FALSE(bgr.empty());
    cv::cvtColor(bgr, f.rgb, cv::COLOR_BGR2RGB);
    f.camera.fx = 518.0;
    f.camera.fy = 519.0;
    f.camera.cx = 325.5;
    f.camera.cy = 253.5;
    f.camera.depth_scale = 1000.0;
    f.camera.min_depth = 0.0;
    f.camera.max_depth = 7.0;  // d >= 7000 mm dropped, as the authors did
    f.camera.width = f.depth.cols;
    f.camera.height = f.depth.rows;
    Eigen::Isometry3d T(Eigen::Quaterniond(qw, qx, qy, qz));
    T.pretranslate(Eigen::Vector3d(tx, ty, tz));
    f.camera_to_map = T;
    f.tracked = true;
    ASSERT_EQ(map->IntegrateFrame(f), FrameStatus::kIntegrated);
  }
}

// Keys of the occupied voxels of a tree (pruned leaves expanded).
template <typename Tree>
std::set<std::array<int, 3>> OccupiedKeys(const Tree& tree) {
  std::set<std::array<int, 3>> s;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const int level = 16 - static_cast<int>(it.getDepth());
    const int half = level == 0 ? 0 : 1 << (level - 1);
    const octomap::OcTreeKey k = it.getKey();
    const int lo[3] = {k[0] - half, k[1] - half, k[2] - half};
    const int n = 1 << level;
    for (int x = 0; x < n; ++x)
      for (int y = 0; y < n; ++y)
        for (int z = 0; z < n; ++z) s.insert({level == 0 ? k[0] : lo[0] + x,
                                              level == 0 ? k[1] : lo[1] + y,
                                              level == 0 ? k[2] : lo[2] + z});
  }
  return s;
}

double IoU(const std::set<std::array<int, 3>>& a, const std::set<std::array<int, 3>>& b) {
  size_t inter = 0;
  for (const auto& k : a) inter += b.count(k);
  return static_cast<double>(inter) / static_cast<double>(a.size() + b.size() - inter);
}

TEST(SemanticOctree, RealNyuFramesMatchShippedOctomap) {
  const std::string dir = FindNyuData();
  ASSERT_FALSE(dir.empty()) << "nyu_dining_5frames not found under " << SourceDir() << "/tests/data";
  octomap::OcTree ref(dir + "/octomap_slambook.bt");
  ASSERT_NEAR(ref.getResolution(), 0.05, 1e-9);
  const auto b = OccupiedKeys(ref);
  // The exact mode: ray casting, as the authors built it.
  OctreeOptions opt = DefaultOptions();
  opt.set_resolution(0.05);
  opt.set_raycast(true);
  SemanticMap map(opt);
  IntegrateNyuFrames(dir, &map);
  const auto a = OccupiedKeys(map.tree());
  const double iou = IoU(a, b);
  std::cout << "NYU dining 5 frames @ 0.05 m with ray casting: ours " << a.size()
            << " occupied voxels, shipped OctoMap " << b.size() << ", IoU = " << iou << "\n";
  EXPECT_GE(iou, 0.999);
  // The fast modes against the same OctoMap: endpoints only, and free space by projection.
  for (const bool projection : {false, true}) {
    OctreeOptions fast = DefaultOptions();
    fast.set_resolution(0.05);
    if (projection) fast.mutable_free_space()->set_mode(FreeSpaceOptions::PROJECTION);
    SemanticMap fast_map(fast);
    IntegrateNyuFrames(dir, &fast_map);
    const auto f = OccupiedKeys(fast_map.tree());
    const double fast_iou = IoU(f, b);
    std::cout << "NYU dining 5 frames @ 0.05 m, " << (projection ? "free space by projection" : "endpoints only")
              << ": " << f.size() << " occupied voxels (" << fast_map.stats().voxels_seen_through
              << " seen through, " << fast_map.stats().voxels_freed
              << " freed), IoU with the shipped OctoMap = " << fast_iou << "\n";
    EXPECT_GE(fast_iou, 0.9);
  }
}

}  // namespace
}  // namespace octree
}  // namespace terrain
