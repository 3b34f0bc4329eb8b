// Incremental extraction in the semantic octree: ExtractRegion (cached block features) and
// ExtractColumns (cached per-block column voxels, elevations and refined labels) must give
// exactly what a fresh full extraction of the same map gives (ExtractRegionFull,
// ExtractColumnsFull), field by field, after every change of the map: frames with free-space
// clearing of an obstacle that moves, classifier labels on random blocks, ground-truth labels,
// a ground-plane change and a snapshot restore; with and without the extended descriptors. Regions that the map does not report changed
// must still equal what was last extracted for them (the published batch is the complete state
// of its region).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace octree {
namespace {

constexpr int kWidth = 160, kHeight = 120;  // [px]
constexpr double kFocal = 110.0;            // [px]
constexpr double kWallX = 3.0;              // [m]

CameraModel Camera() {
  CameraModel c;
  c.width = kWidth;
  c.height = kHeight;
  c.fx = c.fy = kFocal;
  c.cx = (kWidth - 1) / 2.0;
  c.cy = (kHeight - 1) / 2.0;
  c.depth_scale = 1000.0;
  c.min_depth = 0.1;
  c.max_depth = 10.0;
  return c;
}

double Ground(double x, double y) {  // [m]
  return 0.03 * std::sin(2.1 * x) * std::cos(1.7 * y) + (std::fmod(std::floor(x * 3) + 10, 2.0) == 0 ? 0.02 : 0.0);
}

// Camera at (x, y, 0.7) looking along +x (yaw `yaw`), pitched down by 25 degrees.
Eigen::Isometry3d CameraPose(double x, double y, double yaw) {
  Eigen::Matrix3d to_map;  // camera x right, y down, z forward -> map x forward, y left, z up
  to_map << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(25.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix() *
               to_map;
  t.translation() = Eigen::Vector3d(x, y, 0.7);
  return t;
}

struct Box {
  Eigen::Vector3d lo, hi;  // [m]
};

// First surface along the unit ray (o, d): bumpy ground, wall at x = kWallX, the box. Returns
// the distance (+inf for none) and the surface's class (0 ground, 1 other ground, 2 wall, 3 box).
double CastRay(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Box& box, int* cls) {
  double best = std::numeric_limits<double>::infinity();
  if (d.z() < -1e-6) {
    double t = -o.z() / d.z();
    for (int it = 0; it < 10; ++it) {  // fixed point on the height field
      const Eigen::Vector3d p = o + t * d;
      t = (Ground(p.x(), p.y()) - o.z()) / d.z();
    }
    if (t > 0) {
      best = t;
      const Eigen::Vector3d p = o + t * d;
      *cls = (static_cast<int>(std::floor(p.x() * 4) + std::floor(p.y() * 4)) & 1) ? 1 : 0;
    }
  }
  if (d.x() > 1e-9) {
    const double t = (kWallX - o.x()) / d.x();
    const Eigen::Vector3d p = o + t * d;
    if (t > 0 && t < best && p.z() > Ground(p.x(), p.y()) && p.z() < 2.0) {
      best = t;
      *cls = 2;
    }
  }
  double t0 = 0, t1 = best;
  bool hit = true;
  for (int i = 0; i < 3 && hit; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      hit = o[i] >= box.lo[i] && o[i] <= box.hi[i];
      continue;
    }
    double a = (box.lo[i] - o[i]) / d[i], b = (box.hi[i] - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    hit = t0 <= t1;
  }
  if (hit && t0 < best) {
    best = t0;
    *cls = 3;
  }
  return best;
}

// A frame with depth noise and colour noise from `rng`; labels per surface class.
RgbdFrame Render(const Eigen::Isometry3d& pose, const Box& box, std::mt19937_64* rng) {
  RgbdFrame f;
  f.camera = Camera();
  f.camera_to_map = pose;
  f.tracked = true;
  f.depth = cv::Mat(kHeight, kWidth, CV_16UC1, cv::Scalar(0));
  f.rgb = cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar(0, 0, 0));
  f.labels = cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(255));
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d o = pose.translation();
  const cv::Vec3b base[4] = {cv::Vec3b(70, 140, 60), cv::Vec3b(150, 140, 120), cv::Vec3b(180, 170, 160),
                             cv::Vec3b(200, 60, 50)};
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const Eigen::Vector3d ray_cam((u - f.camera.cx) / kFocal, (v - f.camera.cy) / kFocal, 1.0);
      const Eigen::Vector3d d = (pose.linear() * ray_cam).normalized();
      int cls = 0;
      const double t = CastRay(o, d, box, &cls);
      if (!std::isfinite(t)) continue;
      double z = t / ray_cam.norm();  // depth along the optical axis
      z += (0.0015 + 0.0012 * z * z) * normal(*rng);
      if (z <= 0.1 || z >= 9.9) continue;
      f.depth.at<uint16_t>(v, u) = static_cast<uint16_t>(std::lround(z * 1000.0));
      cv::Vec3b c = base[cls];
      for (int i = 0; i < 3; ++i) c[i] = cv::saturate_cast<uint8_t>(c[i] + 25.0 * normal(*rng));
      f.rgb.at<cv::Vec3b>(v, u) = c;
      f.labels.at<uint8_t>(v, u) = static_cast<uint8_t>(cls);
    }
  }
  return f;
}

void ExpectSameColumns(const VoxelColumns& a, const VoxelColumns& b, bool header, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.region, b.region);
  if (header) {
    EXPECT_EQ(a.map_version, b.map_version);
    EXPECT_EQ(a.ground_plane.normal, b.ground_plane.normal);
    EXPECT_EQ(a.ground_plane.offset, b.ground_plane.offset);
  }
  EXPECT_EQ(a.resolution, b.resolution);
  EXPECT_EQ(a.origin_key_x, b.origin_key_x);
  EXPECT_EQ(a.origin_key_y, b.origin_key_y);
  EXPECT_EQ(a.size_x, b.size_x);
  EXPECT_EQ(a.size_y, b.size_y);
  EXPECT_EQ(a.column_start, b.column_start);
  EXPECT_EQ(a.z_index, b.z_index);
  EXPECT_EQ(a.labels, b.labels);
  ASSERT_EQ(a.elevations.size(), b.elevations.size());
  for (size_t i = 0; i < a.elevations.size(); ++i) {
    // Bit for bit (the same sums in the same order).
    ASSERT_EQ(std::memcmp(&a.elevations[i], &b.elevations[i], sizeof(float)), 0) << "voxel " << i;
  }
}

void ExpectSameBlocks(const RegionBlocks& a, const RegionBlocks& b, bool header, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.region, b.region);
  if (header) {
    EXPECT_EQ(a.map_version, b.map_version);
    EXPECT_EQ(a.ground_plane.normal, b.ground_plane.normal);
    EXPECT_EQ(a.ground_plane.offset, b.ground_plane.offset);
  }
  EXPECT_EQ(a.block_size, b.block_size);
  ASSERT_EQ(a.blocks.size(), b.blocks.size());
  for (size_t i = 0; i < a.blocks.size(); ++i) {
    const BlockFeatures& x = a.blocks[i];
    const BlockFeatures& y = b.blocks[i];
    EXPECT_EQ(x.key, y.key);
    EXPECT_EQ(x.point_count, y.point_count);
    EXPECT_EQ(x.voxel_count, y.voxel_count);
    EXPECT_EQ(x.mean_rgb, y.mean_rgb);
    EXPECT_EQ(x.median_height, y.median_height);
    EXPECT_EQ(x.mean_hue, y.mean_hue);
    EXPECT_EQ(x.mean_saturation, y.mean_saturation);
    EXPECT_EQ(x.hue_histogram, y.hue_histogram);
    EXPECT_EQ(x.saturation_histogram, y.saturation_histogram);
    EXPECT_EQ(x.extended, y.extended) << "block " << map_types::ToString(x.key);
    EXPECT_EQ(x.ground_truth_label, y.ground_truth_label);
    EXPECT_EQ(x.ground_truth_votes, y.ground_truth_votes);
    EXPECT_EQ(x.ground_truth_no_class_votes, y.ground_truth_no_class_votes);
  }
}

// What a consumer holds: the last extraction of every region (the node publishes them).
struct Published {
  std::map<RegionKey, VoxelColumns> columns;
  std::map<RegionKey, RegionBlocks> blocks;
};

// One publication as the node does it (changed features, then changed columns), each checked
// against the fresh full extraction; then every region the map did not report changed is
// checked against what was published for it before.
void PublishAndCheck(SemanticMap& map, Published* published, const std::string& step) {
  for (const RegionBlocks& region : map.ExtractChangedRegions()) {
    ExpectSameBlocks(region, map.ExtractRegionFull(region.region), true, step + ": features (changed region)");
    published->blocks[region.region] = region;
  }
  // The changed regions' columns extracted together, as the node does (the blocks to recompute
  // are shared out over extraction_threads threads).
  const std::vector<RegionKey> changed = map.TakeChangedColumnRegions();
  const std::vector<VoxelColumns> extracted = map.ExtractColumns(changed);
  ASSERT_EQ(extracted.size(), changed.size());
  for (size_t i = 0; i < changed.size(); ++i) {
    const RegionKey& r = changed[i];
    const VoxelColumns& c = extracted[i];
    ExpectSameColumns(c, map.ExtractColumnsFull(r), true, step + ": columns (changed region)");
    // The full extraction reading the cached colour statistics (the previous path) agrees too.
    ExpectSameColumns(c, map.ExtractColumnsFull(r, false), true, step + ": columns, cached colours");
    published->columns[r] = c;
  }
  for (const RegionKey& r : map.AllRegions()) {
    auto c = published->columns.find(r);
    ASSERT_NE(c, published->columns.end()) << step << ": a region never published";
    ExpectSameColumns(c->second, map.ExtractColumnsFull(r), false, step + ": columns (unchanged region)");
    auto b = published->blocks.find(r);
    ASSERT_NE(b, published->blocks.end()) << step << ": a region's features never published";
    ExpectSameBlocks(b->second, map.ExtractRegionFull(r), false, step + ": features (unchanged region)");
  }
}

void RunScenario(const OctreeOptions& options) {
  SemanticMap map(options);
  std::mt19937_64 rng(20261221);
  std::uniform_int_distribution<int> label(0, 3);
  Published published;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("octree_incremental_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  size_t kept_segments = 0;  // column blocks still cached after a frame's changes
  constexpr int kSteps = 18;
  for (int step = 0; step < kSteps; ++step) {
    const std::string name = "step " + std::to_string(step);
    // The camera walks along y with a little yaw; the box moves in steps of 15 cm (its old
    // place is cleared by free space once the floor behind it is seen).
    const Eigen::Isometry3d pose = CameraPose(0.1 * std::sin(0.5 * step), 0.06 * step, 0.08 * std::sin(0.7 * step));
    const double bx = 1.4 + 0.15 * (step % 4), by = 0.3 + 0.05 * step;
    const Box box{Eigen::Vector3d(bx, by - 0.15, 0.0), Eigen::Vector3d(bx + 0.3, by + 0.15, 0.45)};
    ASSERT_EQ(map.IntegrateFrame(Render(pose, box, &rng)), FrameStatus::kIntegrated) << name;
    if (step > 0) kept_segments += map.CachedColumnBlockCount();
    if (step % 3 == 1) {
      // Classifier labels on a random third of the blocks.
      for (const RegionKey& r : map.AllRegions()) {
        for (const BlockFeatures& b : map.ExtractRegionFull(r).blocks) {
          if (rng() % 3 == 0) map.SetBlockLabel(b.key, static_cast<uint8_t>(label(rng)));
        }
      }
    }
    if (step == 5) {
      EXPECT_GT(map.ApplyGroundTruthLabels(), 0u);
    }
    if (step == 7) {
      // A ground plane far from the estimate: every block's median height changes.
      Plane p;
      p.normal = Eigen::Vector3d(0.05, -0.03, 1.0).normalized();
      p.offset = 0.04;
      map.SetGroundPlane(p);
      ASSERT_EQ(map.ground_plane()->offset, 0.04);
    }
    if (step == 10) {
      ASSERT_TRUE(map.EstimateGroundPlane().ok);
    }
    if (step == 13) {
      map.SaveSnapshot(dir.string());
      map.RestoreSnapshot(dir.string());
      EXPECT_EQ(map.CachedColumnBlockCount(), 0u) << "a restore drops every cached block";
    }
    PublishAndCheck(map, &published, name);
    if (::testing::Test::HasFailure()) break;
  }
  std::filesystem::remove_all(dir);
  EXPECT_GT(map.stats().voxels_freed, 0u) << "the scenario must clear free space";
  // The incremental path was taken: after the first frame, blocks stayed cached over a change.
  EXPECT_GT(kept_segments, 0u);
  // The refinement had something to decide: several labels in the columns.
  std::vector<bool> seen(256, false);
  size_t distinct = 0;
  for (const auto& kv : published.columns)
    for (uint8_t l : kv.second.labels) distinct += !seen[l] ? (seen[l] = true, 1) : 0;
  EXPECT_GE(distinct, 3u);
}

TEST(OctreeIncremental, ColourRefinementEqualsFullExtractionAfterEveryChange) {
  OctreeOptions o;
  o.set_resolution(0.02);
  o.mutable_free_space()->set_mode(FreeSpaceOptions::PROJECTION);
  ASSERT_EQ(o.label_refinement(), OctreeOptions::COLOUR);
  o.set_extraction_threads(3);
  RunScenario(o);
}

TEST(OctreeIncremental, BlockLabelsAndNoWindowEqualFullExtraction) {
  OctreeOptions o;
  o.set_resolution(0.02);
  o.mutable_free_space()->set_mode(FreeSpaceOptions::PROJECTION);
  o.set_label_refinement(OctreeOptions::BLOCK);
  o.set_column_window_voxels(0);
  o.set_column_band_voxels(0);
  o.set_extraction_threads(1);
  RunScenario(o);
}

TEST(OctreeIncremental, ExtractionThreadsOutsideTheirRangeAreRefused) {
  for (const int threads : {0, -1, 65}) {
    OctreeOptions o;
    o.set_extraction_threads(threads);
    try {
      SemanticMap map(o);
      ADD_FAILURE() << threads << " threads accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "octree: extraction_threads must be in [1, 64], got " + std::to_string(threads));
    }
  }
}

// The extended descriptors, whose context group and height above the local ground read the
// neighbouring blocks: a block must be recomputed when one of them changes (MarkContextDirty).
TEST(OctreeIncremental, ExtendedFeaturesWithContextEqualFullExtraction) {
  OctreeOptions o;
  o.set_resolution(0.02);
  o.mutable_free_space()->set_mode(FreeSpaceOptions::PROJECTION);
  o.set_extended_features(true);
  RunScenario(o);
}

// A change below a block that leaves the block itself alone: its fill below and its height
// above the local ground read the blocks under it, so it must be recomputed too.
TEST(OctreeIncremental, ExtendedFeaturesFollowAChangeInTheBlockBelow) {
  OctreeOptions o;
  o.set_resolution(0.02);
  o.set_extended_features(true);
  SemanticMap map(o);
  map.SetGroundPlane(Plane{});  // z = 0, estimated never
  const auto cloud = [](double z_lo, double z_hi) {
    PointCloud c;
    for (double y = 0.01; y < 0.47; y += 0.01)
      for (double z = z_lo; z < z_hi; z += 0.01) {
        c.points.emplace_back(0.5f, static_cast<float>(y), static_cast<float>(z));
        c.colours.push_back({180, 170, 160});
      }
    c.origin = Eigen::Vector3d(2.0, 0.25, 0.4);
    return c;
  };
  ASSERT_EQ(map.IntegratePointCloud(cloud(0.29, 0.7)), FrameStatus::kIntegrated);  // a wall from 0.29 m up
  Published published;
  PublishAndCheck(map, &published, "the wall");
  const BlockKey wall = map.BlockOfPoint(Eigen::Vector3d(0.5, 0.1, 0.3));
  const BlockKey below{wall.x, wall.y, wall.z - 1};
  const auto before = map.ComputeBlockFeatures(wall);
  ASSERT_TRUE(before.has_value());
  // Its foot, only in the block below the wall block (0.24 m blocks).
  ASSERT_EQ(map.IntegratePointCloud(cloud(0.05, 0.2)), FrameStatus::kIntegrated);
  ASSERT_TRUE(map.ComputeBlockFeatures(below).has_value());
  const auto after = map.ComputeBlockFeatures(wall);
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->voxel_count, before->voxel_count) << "the wall block itself is unchanged";
  EXPECT_GT(after->extended[kFillBelow], before->extended[kFillBelow]);
  EXPECT_GT(after->extended[kHeightAboveLocalGround], before->extended[kHeightAboveLocalGround]);
  PublishAndCheck(map, &published, "after the foot");
}

TEST(OctreeIncremental, ARegionWithoutBlocksHasEmptyColumns) {
  OctreeOptions o;
  SemanticMap map(o);
  const RegionKey r{3, -2, 0};
  const VoxelColumns c = map.ExtractColumns(r);
  ExpectSameColumns(c, map.ExtractColumnsFull(r), true, "empty map");
  EXPECT_TRUE(c.z_index.empty());
  EXPECT_EQ(c.column_start.size(), static_cast<size_t>(c.size_x) * c.size_y + 1);
}

}  // namespace
}  // namespace octree
}  // namespace terrain
