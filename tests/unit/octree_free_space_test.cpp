// Free space by projection (FreeSpaceOptions::PROJECTION) in the semantic octree, on depth
// frames rendered analytically from a small scene: floor z = 0, a wall at x = 4 m, a pole
// (3 cm thick) and, while it stands there, a box (a person-sized obstacle). Checks that
//  - the box's voxels are cleared once the camera sees the floor and wall behind where it
//    stood, with their statistics, and its blocks leave the block features;
//  - under depth noise the static surfaces and the thin pole are kept (against the same frames
//    integrated without clearing);
//  - frames without valid depth, depth beyond the range, and a jumped pose clear nothing;
//  - a map restored from a snapshot clears exactly as the map that saved it (the pose-jump
//    guard's last pose travels in the snapshot).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "terrain/octree/semantic_map.h"
#include "terrain/testing/files.h"

namespace terrain {
namespace octree {
namespace {

constexpr int kWidth = 160, kHeight = 120;                              // [px]
constexpr double kFocal = 110.0;                                        // [px]
constexpr double kWallX = 4.0;                                          // [m]
const Eigen::Vector3d kBoxLo(1.8, -0.25, 0.0), kBoxHi(2.2, 0.25, 0.7);  // [m]
const Eigen::Vector2d kPole(2.6, 0.55);                                 // pole axis (x, y) [m]
constexpr double kPoleRadius = 0.015;                                   // [m]
constexpr double kPoleHeight = 1.2;                                     // [m]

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

// Camera at (0, y, 0.6) looking along +x, pitched down by 12 degrees.
Eigen::Isometry3d CameraPose(double y) {
  Eigen::Matrix3d to_map;  // camera x right, y down, z forward -> map x forward, y left, z up
  to_map << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::AngleAxisd(12.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix() * to_map;
  t.translation() = Eigen::Vector3d(0.0, y, 0.6);
  return t;
}

// Distance along the unit ray (o, d) to the first surface; +inf when none.
double CastRay(const Eigen::Vector3d& o, const Eigen::Vector3d& d, bool with_box) {
  double best = std::numeric_limits<double>::infinity();
  if (d.z() < -1e-9) best = std::min(best, -o.z() / d.z());  // floor
  if (d.x() > 1e-9) {                                        // wall
    const double t = (kWallX - o.x()) / d.x();
    const Eigen::Vector3d p = o + t * d;
    if (p.z() >= 0 && p.z() <= 3.0) best = std::min(best, t);
  }
  if (with_box) {  // slab test
    double t0 = 0, t1 = best;
    bool hit = true;
    for (int i = 0; i < 3 && hit; ++i) {
      if (std::abs(d[i]) < 1e-12) {
        hit = o[i] >= kBoxLo[i] && o[i] <= kBoxHi[i];
        continue;
      }
      double a = (kBoxLo[i] - o[i]) / d[i], b = (kBoxHi[i] - o[i]) / d[i];
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
      hit = t0 <= t1;
    }
    if (hit) best = std::min(best, t0);
  }
  {  // pole: vertical cylinder
    const Eigen::Vector2d oc(o.x() - kPole.x(), o.y() - kPole.y());
    const Eigen::Vector2d dd(d.x(), d.y());
    const double a = dd.squaredNorm(), b = 2 * oc.dot(dd),
                 c = oc.squaredNorm() - kPoleRadius * kPoleRadius;
    const double disc = b * b - 4 * a * c;
    if (a > 1e-12 && disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / (2 * a);
      const double z = o.z() + t * d.z();
      if (t > 0 && z >= 0 && z <= kPoleHeight) best = std::min(best, t);
    }
  }
  return best;
}

// A frame of the scene from CameraPose(y); depth noise sigma(z) = 1.5 mm + 1.2 mm z^2 when
// `rng` is given.
RgbdFrame Render(double y, bool with_box, std::mt19937_64* rng) {
  RgbdFrame f;
  f.camera = Camera();
  f.camera_to_map = CameraPose(y);
  f.tracked = true;
  f.depth = cv::Mat(kHeight, kWidth, CV_16UC1, cv::Scalar(0));
  f.rgb = cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar(120, 120, 120));
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d o = f.camera_to_map.translation();
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const Eigen::Vector3d ray_cam((u - f.camera.cx) / kFocal, (v - f.camera.cy) / kFocal, 1.0);
      const Eigen::Vector3d d = (f.camera_to_map.linear() * ray_cam).normalized();
      const double t = CastRay(o, d, with_box);
      if (!std::isfinite(t)) continue;
      double z = t / ray_cam.norm();  // depth along the optical axis
      if (rng != nullptr) z += (0.0015 + 0.0012 * z * z) * normal(*rng);
      f.depth.at<uint16_t>(v, u) = static_cast<uint16_t>(std::lround(z * 1000.0));
    }
  }
  return f;
}

OctreeOptions Options(bool clearing) {
  OctreeOptions o;
  o.set_resolution(0.02);
  if (clearing) o.mutable_free_space()->set_mode(FreeSpaceOptions::PROJECTION);
  return o;
}

// Occupied voxels whose centre satisfies `inside`.
template <typename Pred>
size_t CountOccupied(const SemanticMap& map, Pred inside) {
  size_t n = 0;
  for (const Eigen::Vector3d& c : map.OccupiedVoxelCentres()) n += inside(c) ? 1 : 0;
  return n;
}

bool InBox(const Eigen::Vector3d& c) {  // above the floor's voxels
  return c.x() > kBoxLo.x() - 0.01 && c.x() < kBoxHi.x() + 0.01 && c.y() > kBoxLo.y() - 0.01 &&
         c.y() < kBoxHi.y() + 0.01 && c.z() > 0.04 && c.z() < kBoxHi.z() + 0.01;
}

bool OnPole(const Eigen::Vector3d& c) {
  return std::hypot(c.x() - kPole.x(), c.y() - kPole.y()) < kPoleRadius + 0.03 && c.z() > 0.04 &&
         c.z() < kPoleHeight;
}

// Within one voxel of the floor or the wall (the static surfaces besides the pole).
bool OnStaticSurface(const Eigen::Vector3d& c) {
  return (std::abs(c.z()) < 0.02 || std::abs(c.x() - kWallX) < 0.02) && !InBox(c);
}

// The camera sweeps sideways: frame i of n at y in [-0.3, 0.3] m.
double SweepY(int i, int n) { return -0.3 + 0.6 * (i % n) / (n - 1); }

TEST(OctreeFreeSpace, AnObstacleThatLeftIsClearedWithItsStatisticsAndBlocks) {
  SemanticMap map(Options(true));
  for (int i = 0; i < 8; ++i)
    ASSERT_EQ(map.IntegrateFrame(Render(SweepY(i, 8), true, nullptr)), FrameStatus::kIntegrated);
  const size_t box_voxels = CountOccupied(map, InBox);
  ASSERT_GT(box_voxels, 300u);
  const BlockKey box_block =
      map.BlockOfPoint(Eigen::Vector3d(1.81, 0.0, 0.45));  // the box's front face
  ASSERT_TRUE(map.ComputeBlockFeatures(box_block).has_value());
  const uint64_t freed_before = map.stats().voxels_freed;
  ASSERT_GT(map.SetBlockLabel(box_block, 3), 0u);  // a classifier's label on the box

  for (int i = 0; i < 20; ++i) map.IntegrateFrame(Render(SweepY(i, 10), false, nullptr));
  EXPECT_EQ(CountOccupied(map, InBox), 0u) << "of " << box_voxels;
  EXPECT_GE(map.stats().voxels_freed - freed_before, box_voxels);
  EXPECT_GT(map.stats().voxels_seen_through, 0u);
  EXPECT_FALSE(map.ComputeBlockFeatures(box_block).has_value());  // the block left the features
  // Freed voxels keep neither statistics nor label (else the map would depend on when the last
  // label batch came).
  size_t freed_in_box = 0;
  for (auto it = map.tree().begin_leafs(), end = map.tree().end_leafs(); it != end; ++it) {
    const octomap::point3d c = it.getCoordinate();
    if (!InBox(Eigen::Vector3d(c.x(), c.y(), c.z())) || map.tree().isNodeOccupied(*it)) continue;
    ++freed_in_box;
    EXPECT_EQ(it->count(), 0u);
    EXPECT_EQ(it->label(), kUnknownLabel);
  }
  EXPECT_GT(freed_in_box, 0u);
  const RegionBlocks region = map.ExtractRegion(map.RegionOf(box_block));
  for (const BlockFeatures& b : region.blocks) EXPECT_NE(b.key, box_block);
  // The floor where the box stood is in the map now.
  EXPECT_GT(CountOccupied(map,
                          [](const Eigen::Vector3d& c) {
                            return c.x() > 1.85 && c.x() < 2.15 && std::abs(c.y()) < 0.2 &&
                                   std::abs(c.z()) < 0.02;
                          }),
            50u);
}

TEST(OctreeFreeSpace, StaticSurfacesAndAThinPoleSurviveDepthNoise) {
  SemanticMap clearing(Options(true)), endpoints(Options(false));
  std::mt19937_64 rng_a(7), rng_b(7);  // the same noisy frames for both maps
  for (int i = 0; i < 60; ++i) {
    clearing.IntegrateFrame(Render(SweepY(i, 15), false, &rng_a));
    endpoints.IntegrateFrame(Render(SweepY(i, 15), false, &rng_b));
  }
  const size_t pole_ref = CountOccupied(endpoints, OnPole);
  const size_t surface_ref = CountOccupied(endpoints, OnStaticSurface);
  ASSERT_GT(pole_ref, 40u);
  ASSERT_GT(surface_ref, 5000u);
  const size_t pole = CountOccupied(clearing, OnPole);
  const size_t surface = CountOccupied(clearing, OnStaticSurface);
  std::cout << "[ figures ] kept with clearing under noise: pole " << pole << " / " << pole_ref
            << " voxels, floor and wall " << surface << " / " << surface_ref << "; "
            << clearing.stats().voxels_freed << " voxels freed\n";
  EXPECT_GE(static_cast<double>(pole), 0.95 * static_cast<double>(pole_ref));
  EXPECT_GE(static_cast<double>(surface), 0.99 * static_cast<double>(surface_ref));
}

// The check above can fail: without margins, window and grazing rule the same noisy frames
// erode the floor (its voxels just behind the measured surface are "seen through").
TEST(OctreeFreeSpace, WithoutMarginsTheSameNoiseErodesTheFloor) {
  OctreeOptions bare = Options(true);
  bare.mutable_free_space()->set_margin(0);
  bare.mutable_free_space()->set_noise_sigmas(0);
  bare.mutable_free_space()->set_window_px(0);
  bare.mutable_free_space()->set_min_grazing_sine(1.0);
  SemanticMap clearing(bare), endpoints(Options(false));
  std::mt19937_64 rng_a(7), rng_b(7);
  for (int i = 0; i < 60; ++i) {
    clearing.IntegrateFrame(Render(SweepY(i, 15), false, &rng_a));
    endpoints.IntegrateFrame(Render(SweepY(i, 15), false, &rng_b));
  }
  const size_t surface_ref = CountOccupied(endpoints, OnStaticSurface);
  const size_t surface = CountOccupied(clearing, OnStaticSurface);
  std::cout << "[ figures ] without margins: floor and wall " << surface << " / " << surface_ref
            << "\n";
  EXPECT_LT(static_cast<double>(surface), 0.99 * static_cast<double>(surface_ref));
}

TEST(OctreeFreeSpace, WhatAFrameDidNotSeeIsNeverCleared) {
  SemanticMap map(Options(true));
  for (int i = 0; i < 8; ++i) map.IntegrateFrame(Render(SweepY(i, 8), true, nullptr));
  const size_t box_voxels = CountOccupied(map, InBox);
  ASSERT_GT(box_voxels, 300u);
  const uint64_t digest = map.ContentDigest();

  // No valid pixel: zero depth, and depth at or beyond max_depth.
  RgbdFrame empty = Render(0.0, false, nullptr);
  empty.depth.setTo(0);
  EXPECT_EQ(map.IntegrateFrame(empty), FrameStatus::kIntegrated);
  RgbdFrame far = Render(0.0, false, nullptr);
  far.depth.setTo(static_cast<uint16_t>(far.camera.max_depth * far.camera.depth_scale));
  EXPECT_EQ(map.IntegrateFrame(far), FrameStatus::kIntegrated);
  EXPECT_EQ(map.ContentDigest(), digest);

  // The box-free view with a pose that jumped 1 m sideways since the previous frame (beyond
  // max_pose_jump): integrated, but it clears nothing.
  const uint64_t skipped = map.stats().frames_clearing_skipped;
  RgbdFrame jumped = Render(SweepY(7, 8), false, nullptr);
  jumped.camera_to_map.translation().y() += 1.0;
  EXPECT_EQ(map.IntegrateFrame(jumped), FrameStatus::kIntegrated);
  EXPECT_EQ(map.stats().frames_clearing_skipped, skipped + 1);
  EXPECT_EQ(CountOccupied(map, InBox), box_voxels);
}

TEST(OctreeFreeSpace, ARestoredMapClearsExactlyAsTheMapThatSavedIt) {
  SemanticMap saved(Options(true));
  for (int i = 0; i < 8; ++i) saved.IntegrateFrame(Render(SweepY(i, 8), true, nullptr));
  const std::string dir = testing::FreshTempDir("octree_free_space_restore").string();
  saved.SaveSnapshot(dir);
  SemanticMap restored(Options(true));
  restored.RestoreSnapshot(dir);
  ASSERT_EQ(restored.ContentDigest(), saved.ContentDigest());
  // Next, a box-free view whose pose jumped since the last frame: the saving map skips its
  // clearing; so must the restored one (without the saved pose it would clear the box).
  RgbdFrame jumped = Render(SweepY(7, 8), false, nullptr);
  jumped.camera_to_map.translation().y() += 1.0;
  for (SemanticMap* map : {&saved, &restored}) {
    ASSERT_EQ(map->IntegrateFrame(jumped), FrameStatus::kIntegrated);
    EXPECT_EQ(map->stats().frames_clearing_skipped, 1u);
  }
  EXPECT_EQ(restored.ContentDigest(), saved.ContentDigest());
  // And the frames after it clear the same voxels in both.
  for (int i = 0; i < 6; ++i) {
    const RgbdFrame f = Render(SweepY(i, 6), false, nullptr);
    saved.IntegrateFrame(f);
    restored.IntegrateFrame(f);
  }
  EXPECT_GT(saved.stats().voxels_freed, 0u);
  EXPECT_EQ(restored.ContentDigest(), saved.ContentDigest());
}

}  // namespace
}  // namespace octree
}  // namespace terrain
