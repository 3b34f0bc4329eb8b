// Converters between the semantic octree library and the wire types (services/octree/
// node/conversions.h), and the map-directory files of terrain/octree/map_files.h.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <utility>

#include "services/octree/map_io/block_file.pb.h"
#include "terrain/map_types/shard.h"
#include "terrain/octree/map_files.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/octree_node/conversions.h"

namespace terrain {
namespace octree {
namespace {

// A ground patch (z in [0, 5 cm), labels 1 / 2 by x) and a box on it, with seeded colours.
// (The ground spans several voxel layers: with all voxels in one layer Algorithm 1's bin centre
// d* lies half a bin above them and the library finds no inliers.)
PointCloud TestCloud() {
  PointCloud cloud;
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> colour(0, 255);
  std::uniform_real_distribution<float> ground_z(0.f, 0.05f);
  for (double x = -0.4; x < 0.4; x += 0.01) {
    for (double y = -0.3; y < 0.3; y += 0.01) {
      cloud.points.emplace_back(static_cast<float>(x), static_cast<float>(y), ground_z(rng));
      cloud.colours.push_back({static_cast<uint8_t>(colour(rng)), static_cast<uint8_t>(colour(rng)), 40});
      cloud.labels.push_back(x < 0 ? 1 : 2);
    }
  }
  for (double x = 0.1; x < 0.2; x += 0.01)
    for (double z = 0.0; z < 0.25; z += 0.01) {
      cloud.points.emplace_back(static_cast<float>(x), 0.1f, static_cast<float>(z));
      cloud.colours.push_back({200, 30, static_cast<uint8_t>(colour(rng))});
      cloud.labels.push_back(4);
    }
  cloud.origin = Eigen::Vector3d(0, 0, 1.0);
  return cloud;
}

OctreeOptions SmallOptions() {
  OctreeOptions o;
  o.set_resolution(0.02);
  o.set_block_size_voxels(6);
  o.set_region_size_blocks(4);
  o.mutable_ground_plane()->set_min_inliers(10);
  return o;
}

// SmallOptions with the extended descriptors on (OctreeOptions.extended_features).
OctreeOptions ExtendedOptions() {
  OctreeOptions o = SmallOptions();
  o.set_extended_features(true);
  return o;
}

void ExpectSameFeatures(const BlockFeatures& a, const BlockFeatures& b) {
  EXPECT_EQ(a.key, b.key);
  EXPECT_EQ(a.point_count, b.point_count);
  EXPECT_EQ(a.voxel_count, b.voxel_count);
  EXPECT_EQ(a.mean_rgb, b.mean_rgb);
  EXPECT_EQ(a.median_height, b.median_height);
  EXPECT_EQ(a.mean_hue, b.mean_hue);
  EXPECT_EQ(a.mean_saturation, b.mean_saturation);
  EXPECT_EQ(a.hue_histogram, b.hue_histogram);
  EXPECT_EQ(a.saturation_histogram, b.saturation_histogram);
  EXPECT_EQ(a.extended, b.extended);
}

TEST(OctreeConversions, RegionBlocksAndColumnsRoundTripExactly) {
  SemanticMap map(SmallOptions());
  ASSERT_EQ(map.IntegratePointCloud(TestCloud()), FrameStatus::kIntegrated);
  ASSERT_TRUE(map.EstimateGroundPlane().ok);
  ASSERT_GT(map.ApplyGroundTruthLabels(), 0u);
  const auto regions = map.AllRegions();
  ASSERT_GT(regions.size(), 1u);
  for (const RegionKey& r : regions) {
    const RegionBlocks blocks = map.ExtractRegion(r);
    ASSERT_FALSE(blocks.blocks.empty());
    msg::blocks::BlockFeatureBatch msg;
    ToMessage(blocks, 1234, 7, &msg);
    EXPECT_EQ(msg.header().stamp_ns(), 1234);
    EXPECT_EQ(msg.header().sequence_number(), 7u);
    EXPECT_EQ(msg.header().frame_id(), "map");
    EXPECT_EQ(msg.shard(), map_types::ShardOf(r));
    EXPECT_EQ(msg.map_version(), map.version());
    EXPECT_EQ(msg.blocks().size(), blocks.blocks.size());
    const RegionBlocks back = FromMessage(msg);
    EXPECT_EQ(back.region, r);
    EXPECT_EQ(back.map_version, blocks.map_version);
    EXPECT_EQ(back.block_size, blocks.block_size);
    EXPECT_EQ(back.ground_plane.normal, blocks.ground_plane.normal);
    EXPECT_EQ(back.ground_plane.offset, blocks.ground_plane.offset);
    ASSERT_EQ(back.blocks.size(), blocks.blocks.size());
    for (size_t i = 0; i < back.blocks.size(); ++i) ExpectSameFeatures(back.blocks[i], blocks.blocks[i]);

    const VoxelColumns cols = map.ExtractColumns(r);
    ASSERT_FALSE(cols.z_index.empty());
    msg::blocks::VoxelColumns cmsg;
    ToMessage(cols, 99, 3, &cmsg);
    const VoxelColumns cback = FromMessage(cmsg);
    EXPECT_EQ(cback.region, cols.region);
    EXPECT_EQ(cback.map_version, cols.map_version);
    EXPECT_EQ(cback.resolution, cols.resolution);
    EXPECT_EQ(cback.origin_key_x, cols.origin_key_x);
    EXPECT_EQ(cback.origin_key_y, cols.origin_key_y);
    EXPECT_EQ(cback.size_x, cols.size_x);
    EXPECT_EQ(cback.size_y, cols.size_y);
    EXPECT_EQ(cback.column_start, cols.column_start);
    EXPECT_EQ(cback.z_index, cols.z_index);
    EXPECT_EQ(cback.labels, cols.labels);
    EXPECT_EQ(cback.ground_plane.normal, cols.ground_plane.normal);
  }
}

msg::sensor::RgbdFrame WireFrame(uint32_t w, uint32_t h) {
  msg::sensor::RgbdFrame m;
  m.frame_index(5);
  m.header().stamp_ns(42);
  m.intrinsics().fx(100);
  m.intrinsics().fy(101);
  m.intrinsics().cx(w / 2.0);
  m.intrinsics().cy(h / 2.0);
  m.intrinsics().width(w);
  m.intrinsics().height(h);
  m.intrinsics().depth_scale(5000);
  m.intrinsics().min_depth(0.1);
  m.intrinsics().max_depth(8);
  std::vector<uint16_t> depth(w * h);
  std::vector<uint8_t> rgb(3 * w * h);
  for (size_t i = 0; i < depth.size(); ++i) depth[i] = static_cast<uint16_t>(1000 + i);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>(i * 7);
  m.depth(depth);
  m.rgb(rgb);
  return m;
}

TEST(OctreeConversions, FrameFromMessageCopiesImagesAndCamera) {
  const msg::sensor::RgbdFrame m = WireFrame(6, 4);
  RgbdFrame f;
  std::string why;
  ASSERT_EQ(DecodeFrame(m, &f, &why), FrameStatus::kIntegrated) << why;
  EXPECT_EQ(f.stamp_ns, 42);
  ASSERT_EQ(f.depth.type(), CV_16UC1);
  ASSERT_EQ(f.depth.cols, 6);
  ASSERT_EQ(f.depth.rows, 4);
  EXPECT_EQ(f.depth.at<uint16_t>(1, 2), m.depth()[1 * 6 + 2]);
  ASSERT_EQ(f.rgb.type(), CV_8UC3);
  EXPECT_EQ(f.rgb.at<cv::Vec3b>(3, 5)[1], m.rgb()[3 * (3 * 6 + 5) + 1]);
  EXPECT_EQ(f.camera.fx, 100);
  EXPECT_EQ(f.camera.fy, 101);
  EXPECT_EQ(f.camera.depth_scale, 5000);
  EXPECT_EQ(f.camera.min_depth, 0.1);
  EXPECT_EQ(f.camera.max_depth, 8);
  EXPECT_EQ(f.camera.width, 6);
  EXPECT_TRUE(f.labels.empty());
}

TEST(OctreeConversions, BadFramesGiveReasons) {
  RgbdFrame f;
  std::string why;
  msg::sensor::RgbdFrame m = WireFrame(6, 4);
  m.depth().pop_back();
  EXPECT_EQ(DecodeFrame(m, &f, &why), FrameStatus::kBadDepth);
  EXPECT_NE(why.find("depth has 23 values, expected 24"), std::string::npos) << why;
  m = WireFrame(6, 4);
  m.rgb().resize(10);
  EXPECT_EQ(DecodeFrame(m, &f, &why), FrameStatus::kBadColour);
  m = WireFrame(6, 4);
  m.intrinsics().width(0);
  EXPECT_EQ(DecodeFrame(m, &f, &why), FrameStatus::kBadCamera);
}

TEST(OctreeConversions, PoseFromMessage) {
  msg::slam::CameraPose p;
  p.frame_index(3);
  p.state(msg::slam::TRACKING);
  const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  p.camera_to_map().orientation().x(q.x());
  p.camera_to_map().orientation().y(q.y());
  p.camera_to_map().orientation().z(q.z());
  p.camera_to_map().orientation().w(q.w());
  p.camera_to_map().position().x(1.5);
  p.camera_to_map().position().y(-2);
  p.camera_to_map().position().z(0.25);
  Eigen::Isometry3d t;
  std::string why;
  ASSERT_EQ(FromMessage(p, &t, &why), FrameStatus::kIntegrated) << why;
  EXPECT_LT((t.linear() - q.toRotationMatrix()).norm(), 1e-15);
  EXPECT_EQ(t.translation(), Eigen::Vector3d(1.5, -2, 0.25));

  for (auto state : {msg::slam::LOST, msg::slam::NOT_INITIALIZED, msg::slam::UNASSOCIATED}) {
    msg::slam::CameraPose lost = p;
    lost.state(state);
    EXPECT_EQ(FromMessage(lost, &t, &why), FrameStatus::kUntracked);
    EXPECT_NE(why.find(TrackingStateName(state)), std::string::npos) << why;
  }
  msg::slam::CameraPose nan = p;
  nan.camera_to_map().position().y(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(FromMessage(nan, &t, &why), FrameStatus::kBadPose);
  msg::slam::CameraPose scaled = p;
  scaled.camera_to_map().orientation().w(2.0);
  EXPECT_EQ(FromMessage(scaled, &t, &why), FrameStatus::kBadPose);
  EXPECT_NE(why.find("quaternion norm"), std::string::npos) << why;
}

TEST(OctreeMapFiles, BlockFileRoundTripWithGroundTruth) {
  SemanticMap map(SmallOptions());
  ASSERT_EQ(map.IntegratePointCloud(TestCloud()), FrameStatus::kIntegrated);
  ASSERT_TRUE(map.EstimateGroundPlane().ok);
  const BlockFile file = CollectBlocks(map, "/data/x", {"grass", "bushes", "trees", "leaves", "wall"});
  ASSERT_GT(file.blocks.size(), 10u);
  EXPECT_EQ(file.LabelledCount(), file.blocks.size());  // every point was labelled
  const std::string dir = ::testing::TempDir() + "/octree_map_files";
  std::filesystem::create_directories(dir);
  WriteBlockFile(dir + "/blocks.pb", file);
  const BlockFile back = ReadMapBlocks(dir);
  EXPECT_EQ(back.source, "/data/x");
  EXPECT_EQ(back.resolution, 0.02);
  EXPECT_EQ(back.block_size_voxels, 6);
  EXPECT_EQ(back.block_size, map.block_size());
  EXPECT_EQ(back.map_version, map.version());
  EXPECT_EQ(back.class_names, file.class_names);
  ASSERT_TRUE(back.ground_plane.has_value());
  EXPECT_EQ(back.ground_plane->normal, map.ground_plane()->normal);
  ASSERT_EQ(back.blocks.size(), file.blocks.size());
  bool saw_wall = false;
  for (size_t i = 0; i < back.blocks.size(); ++i) {
    ExpectSameFeatures(back.blocks[i], file.blocks[i]);
    EXPECT_EQ(back.blocks[i].ground_truth_label, file.blocks[i].ground_truth_label);
    EXPECT_EQ(back.blocks[i].ground_truth_votes, file.blocks[i].ground_truth_votes);
    EXPECT_EQ(back.blocks[i].ground_truth_no_class_votes, file.blocks[i].ground_truth_no_class_votes);
    EXPECT_EQ(back.blocks[i].ground_truth_label, map.GroundTruthLabel(back.blocks[i].key));
    saw_wall |= back.blocks[i].ground_truth_label == 4;
  }
  EXPECT_TRUE(saw_wall);

  // A block with a short histogram is a clear error naming the file and the block.
  BlockFeatureFile bad;
  {
    std::ifstream in(dir + "/blocks.pb", std::ios::binary);
    ASSERT_TRUE(bad.ParseFromIstream(&in));
  }
  bad.mutable_blocks(2)->mutable_hue_histogram()->RemoveLast();
  {
    std::ofstream out(dir + "/bad.pb", std::ios::binary);
    ASSERT_TRUE(bad.SerializeToOstream(&out));
  }
  try {
    ReadBlockFile(dir + "/bad.pb");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(dir + "/bad.pb: block 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadBlockFile(dir + "/missing.pb"), std::runtime_error);
}

// The descriptors beyond the paper (BlockFeatures::extended) say what they claim on a ground
// block and a block of the wall standing on the ground.
TEST(OctreeBlockFeatures, ExtendedDescribeGroundAndWall) {
  SemanticMap map(ExtendedOptions());
  ASSERT_EQ(map.IntegratePointCloud(TestCloud()), FrameStatus::kIntegrated);
  ASSERT_TRUE(map.EstimateGroundPlane().ok);
  const auto ground = map.ComputeBlockFeatures(map.BlockOfPoint(Eigen::Vector3d(-0.3, -0.2, 0.02)));
  const auto wall = map.ComputeBlockFeatures(map.BlockOfPoint(Eigen::Vector3d(0.15, 0.1, 0.18)));
  ASSERT_TRUE(ground.has_value());
  ASSERT_TRUE(wall.has_value());
  for (const auto* f : {&*ground, &*wall}) {
    ASSERT_EQ(f->extended.size(), static_cast<size_t>(kExtendedFeatureCount));
    for (float v : f->extended) EXPECT_TRUE(std::isfinite(v));
    EXPECT_NEAR(f->extended[kLinearity] + f->extended[kPlanarity] + f->extended[kScattering], 1.0, 1e-4);
    EXPECT_LE(f->extended[kMeanChromaR] + f->extended[kMeanChromaG], 1.0f + 1e-5f);
  }
  const auto& g = ground->extended;
  const auto& w = wall->extended;
  EXPECT_LT(g[kVerticality], 0.2) << "a ground block is horizontal";
  EXPECT_GT(w[kVerticality], 0.8) << "a wall block is vertical";
  EXPECT_GT(g[kPlanarity], g[kScattering]);
  EXPECT_GT(g[kColumnFill], 0.9) << "every column of a ground block is occupied";
  EXPECT_LT(w[kColumnFill], 0.5) << "the wall (1 voxel thick) occupies few columns";
  EXPECT_LT(g[kHeightAboveLocalGround], 0.05);
  EXPECT_GT(w[kHeightAboveLocalGround], 0.1) << "the wall block stands on ground voxels below it";
  EXPECT_GT(w[kVerticalExtent], 0.08);
  EXPECT_LT(g[kVerticalExtent], 0.07);
  EXPECT_GT(w[kMeanChromaR], 0.5) << "the wall is red (200, 30, x)";
  EXPECT_GT(g[kHueSpread], w[kHueSpread]) << "random ground colours against a red wall";
  // Context: the ground block lies inside the ground patch, far from the wall; the wall block
  // stands on the block at its foot and has one wall block beside it.
  const auto foot = map.ComputeBlockFeatures(map.BlockOfPoint(Eigen::Vector3d(0.15, 0.1, 0.02)));
  ASSERT_TRUE(foot.has_value());
  const auto& f = foot->extended;
  EXPECT_EQ(g[kNeighbourFill], 1.0f) << "8 ground blocks around a ground block";
  EXPECT_LE(w[kNeighbourFill], 3.0f / 8.0f) << "a 10 cm wide wall has at most 3 blocks beside a wall block";
  EXPECT_GT(w[kNeighbourFill], 0.0f);
  EXPECT_EQ(g[kFillAbove], 0.0f);
  EXPECT_EQ(g[kHighestAboveInColumn], 0.0f);
  EXPECT_LT(g[kHighestAboveAround], 0.05f) << "nothing stands near the ground block (its neighbours: the 5 cm of ground noise)";
  EXPECT_GT(f[kFillAbove], 0.0f) << "the wall stands on its foot block";
  EXPECT_GT(f[kHighestAboveInColumn], 0.15f) << "the wall's top (0.24 m) above the foot block";
  EXPECT_GT(f[kHighestAboveAround], 0.15f);
  EXPECT_GT(w[kFillBelow], 0.0f) << "the wall block stands on occupied voxels";
  EXPECT_LT(std::abs(w[kNeighbourChromaRDiff]), 0.05f) << "the wall block's neighbour is wall";
  EXPECT_LT(std::abs(g[kNeighbourHeightDiff]), 0.03f) << "ground among ground";
  EXPECT_LT(std::abs(g[kNeighbourChromaRDiff]), 0.05f) << "ground among ground";
  // Off (the default): no descriptors, and the paper's features are the same.
  SemanticMap plain(SmallOptions());
  ASSERT_EQ(plain.IntegratePointCloud(TestCloud()), FrameStatus::kIntegrated);
  ASSERT_TRUE(plain.EstimateGroundPlane().ok);
  const auto plain_wall = plain.ComputeBlockFeatures(plain.BlockOfPoint(Eigen::Vector3d(0.15, 0.1, 0.18)));
  ASSERT_TRUE(plain_wall.has_value());
  EXPECT_TRUE(plain_wall->extended.empty());
  BlockFeatures wall_without = *wall;
  wall_without.extended.clear();
  ExpectSameFeatures(*plain_wall, wall_without);
}

TEST(OctreeMapFiles, BlockFilesWithoutExtendedFeaturesStillLoad) {
  SemanticMap map(ExtendedOptions());
  ASSERT_EQ(map.IntegratePointCloud(TestCloud()), FrameStatus::kIntegrated);
  ASSERT_TRUE(map.EstimateGroundPlane().ok);
  const BlockFile file = CollectBlocks(map, "/data/x", {});
  const std::string dir = ::testing::TempDir() + "/octree_map_files_old";
  std::filesystem::create_directories(dir);
  WriteBlockFile(dir + "/blocks.pb", file);
  BlockFeatureFile old;
  {
    std::ifstream in(dir + "/blocks.pb", std::ios::binary);
    ASSERT_TRUE(old.ParseFromIstream(&in));
  }
  ASSERT_EQ(old.blocks(0).extended_size(), kExtendedFeatureCount);
  for (auto& b : *old.mutable_blocks()) b.clear_extended();  // as written before the field existed
  {
    std::ofstream out(dir + "/old.pb", std::ios::binary);
    ASSERT_TRUE(old.SerializeToOstream(&out));
  }
  const BlockFile back = ReadBlockFile(dir + "/old.pb");
  ASSERT_EQ(back.blocks.size(), file.blocks.size());
  for (size_t i = 0; i < back.blocks.size(); ++i) {
    EXPECT_TRUE(back.blocks[i].extended.empty());
    EXPECT_EQ(back.blocks[i].hue_histogram, file.blocks[i].hue_histogram);
  }
  old.mutable_blocks(1)->add_extended(0.5f);
  {
    std::ofstream out(dir + "/short.pb", std::ios::binary);
    ASSERT_TRUE(old.SerializeToOstream(&out));
  }
  try {
    ReadBlockFile(dir + "/short.pb");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("block 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("extended has 1 values, expected 29 (or 19 before the context group, or none)"),
              std::string::npos)
        << e.what();
  }
  // Files written before the context group (19 values) still load, with their 19 values.
  for (auto& b : *old.mutable_blocks()) {
    b.clear_extended();
    for (int i = 0; i < kExtendedFeatureCountBeforeContext; ++i) b.add_extended(0.25f);
  }
  {
    std::ofstream out(dir + "/first_slice.pb", std::ios::binary);
    ASSERT_TRUE(old.SerializeToOstream(&out));
  }
  const BlockFile first = ReadBlockFile(dir + "/first_slice.pb");
  ASSERT_EQ(first.blocks.size(), file.blocks.size());
  EXPECT_EQ(first.blocks[0].extended.size(), static_cast<size_t>(kExtendedFeatureCountBeforeContext));
}

TEST(OctreeMapFiles, GroundPlaneJsonRoundTrip) {
  Plane p;
  p.normal = Eigen::Vector3d(0.01, -0.02, 1).normalized();
  p.offset = -0.125;
  GroundPlaneResult r;
  r.ok = true;
  r.inliers = 123;
  const std::string path = ::testing::TempDir() + "/ground_plane.json";
  WriteGroundPlaneJson(path, p, r);
  const auto back = ReadGroundPlaneJson(path);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->normal, p.normal);  // 17 significant digits: exact
  EXPECT_EQ(back->offset, p.offset);
  WriteGroundPlaneJson(path, std::nullopt, GroundPlaneResult{});
  EXPECT_FALSE(ReadGroundPlaneJson(path).has_value());
}

}  // namespace
}  // namespace octree
}  // namespace terrain
