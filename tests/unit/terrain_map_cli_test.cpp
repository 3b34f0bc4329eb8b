// `terrain map` (services/cli/src/cmd_map.cpp) end to end: a small simulator dataset made with
// `terrain sim`, the real NYU frames of tests/data (as a TUM-layout copy) against the OctoMap
// their authors built, and the real TUM frame of tests/data with and without a trajectory.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <string>

#include <nlohmann/json.hpp>
#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include "terrain/dataset/reader.h"
#include "terrain/dataset/writer.h"
#include "terrain/octree/map_files.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/testing/process.h"

namespace terrain {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

std::string Terrain() { return testing::BinDir() + "/terrain"; }

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// Generated once per test binary: campus scene, seed 3, 20 frames of 128 x 106 px.
const std::string& SimDataset() {
  static const std::string dir = [] {
    const std::string d = ::testing::TempDir() + "/terrain_map_sim_campus";
    fs::remove_all(d);
    const std::string config = ::testing::TempDir() + "/terrain_map_sim.pbtxt";
    std::ofstream(config) << "camera { width: 128 height: 106 fx: 91.25 fy: 91.25 }\n";
    std::string out, err;
    const int code = testing::RunCommand({Terrain(), "sim", "--scene", "campus", "--seed", "3", "--frames", "20",
                                          "--size-x", "10", "--size-y", "10", "--config", config, "--out", d},
                                         &out, &err, 300s);
    EXPECT_EQ(code, 0) << err;
    size_t depth_frames = 0;  // the dataset is complete
    std::ifstream index(d + "/depth.txt");
    for (std::string line; std::getline(index, line);) depth_frames += !line.empty() && line[0] != '#';
    EXPECT_EQ(depth_frames, 20u) << err;
    return d;
  }();
  return dir;
}

std::set<std::array<int, 3>> OccupiedFinest(const octomap::OcTree& tree) {
  std::set<std::array<int, 3>> s;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const int level = static_cast<int>(tree.getTreeDepth()) - static_cast<int>(it.getDepth());
    const octomap::OcTreeKey k = it.getKey();
    const int n = 1 << level;
    const int half = level == 0 ? 0 : n / 2;
    for (int x = 0; x < n; ++x)
      for (int y = 0; y < n; ++y)
        for (int z = 0; z < n; ++z) s.insert({k[0] - half + x, k[1] - half + y, k[2] - half + z});
  }
  return s;
}

TEST(TerrainMapCli, SimulatorDatasetWritesEveryFileWithGroundTruthLabels) {
  const std::string map_dir = ::testing::TempDir() + "/terrain_map_sim_out";
  fs::remove_all(map_dir);
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({Terrain(), "map", "--dataset", SimDataset(), "--out", map_dir}, &out, &err, 300s), 0)
      << out << err;
  EXPECT_NE(out.find("20 integrated, 0 rejected"), std::string::npos) << out;
  for (const char* f : {"octree.ot", "octree.bt", "map_state.pb", "ground_plane.json", "blocks.pb", "summary.json"}) {
    EXPECT_TRUE(fs::exists(fs::path(map_dir) / f)) << f;
  }
  // octree.ot reads with OctoMap's own factory, as a SemanticOcTree.
  std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(map_dir + "/octree.ot"));
  ASSERT_NE(tree, nullptr);
  EXPECT_EQ(tree->getTreeType(), "SemanticOcTree");
  EXPECT_NEAR(tree->getResolution(), 0.015, 1e-12);
  octomap::OcTree bt(map_dir + "/octree.bt");
  EXPECT_GT(bt.getNumLeafNodes(), 1000u);

  const nlohmann::json summary = ReadJson(map_dir + "/summary.json");
  EXPECT_EQ(summary["frames_integrated"].get<int>(), 20);
  EXPECT_EQ(summary["frames_rejected"].get<int>(), 0);
  EXPECT_GT(summary["points_per_second"].get<double>(), 1e5);
  const nlohmann::json plane = ReadJson(map_dir + "/ground_plane.json");
  ASSERT_TRUE(plane["ok"].get<bool>());
  EXPECT_LT(plane["tilt_deg"].get<double>(), 5.0);  // campus ground is near level

  const octree::BlockFile blocks = octree::ReadMapBlocks(map_dir);
  EXPECT_EQ(blocks.blocks.size(), summary["blocks"].get<size_t>());
  EXPECT_GT(blocks.blocks.size(), 100u);
  EXPECT_FALSE(blocks.class_names.empty());  // from gt/grid.json
  EXPECT_EQ(blocks.class_names.front(), "grass");
  // The simulator leaves part of the valid-depth pixels unlabelled (255) in some frames (about
  // half the blocks of this small 10 m world get no votes); the rest must carry votes.
  EXPECT_GT(blocks.LabelledCount(), blocks.blocks.size() / 3);
  for (const auto& b : blocks.blocks) {
    if (b.ground_truth_label != 255) {
      EXPECT_LT(b.ground_truth_label, blocks.class_names.size());
    }
  }

  // The map directory is a snapshot: restored, it gives the features of blocks.pb exactly.
  octree::OctreeOptions options;
  octree::SemanticMap restored(options);
  restored.RestoreSnapshot(map_dir);
  const octree::BlockFile again = octree::CollectBlocks(restored, blocks.source, blocks.class_names);
  ASSERT_EQ(again.blocks.size(), blocks.blocks.size());
  for (size_t i = 0; i < again.blocks.size(); ++i) {
    EXPECT_EQ(again.blocks[i].key, blocks.blocks[i].key);
    EXPECT_EQ(again.blocks[i].hue_histogram, blocks.blocks[i].hue_histogram);
    EXPECT_EQ(again.blocks[i].median_height, blocks.blocks[i].median_height);
    EXPECT_EQ(again.blocks[i].ground_truth_label, blocks.blocks[i].ground_truth_label);
  }
}

TEST(TerrainMapCli, FramesWithoutPoseAreSkippedAndCounted) {
  // A trajectory with only the first 8 poses of the ground truth: the rest are UNASSOCIATED.
  const std::string traj = ::testing::TempDir() + "/terrain_map_partial.txt";
  {
    std::ifstream in(SimDataset() + "/groundtruth.txt");
    std::ofstream o(traj);
    std::string line;
    int poses = 0;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] == '#') continue;
      if (poses++ < 8) o << line << "\n";
    }
  }
  const std::string map_dir = ::testing::TempDir() + "/terrain_map_partial_out";
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({Terrain(), "map", "--dataset", SimDataset(), "--out", map_dir, "--trajectory", traj,
                                 "--max-frames", "15", "--resolution", "0.03"},
                                &out, &err, 300s),
            0)
      << out << err;
  const nlohmann::json summary = ReadJson(map_dir + "/summary.json");
  EXPECT_EQ(summary["frames_considered"].get<int>(), 15);
  EXPECT_EQ(summary["frames_integrated"].get<int>(), 8);
  EXPECT_EQ(summary["frames_rejected"].get<int>(), 7);
  EXPECT_EQ(summary["rejected_reasons"]["no_pose_UNASSOCIATED"].get<int>(), 7) << summary.dump();
  EXPECT_NEAR(summary["resolution_m"].get<double>(), 0.03, 1e-12);
}

TEST(TerrainMapCli, RealNyuFramesWithRaycastMatchAuthorsOctomap) {
  const std::string src = testing::SourceDir() + "/tests/data/nyu_dining_5frames";
  ASSERT_TRUE(fs::exists(src + "/pose.txt"));
  // The NYU copy as a TUM-layout dataset (camera.json with the authors' intrinsics).
  dataset::DatasetOptions nyu;
  nyu.set_layout(dataset::DatasetOptions::NYU);
  auto* cam = nyu.mutable_camera();
  cam->set_fx(518.0);
  cam->set_fy(519.0);
  cam->set_cx(325.5);
  cam->set_cy(253.5);
  cam->set_depth_scale(1000.0);
  cam->set_min_depth(0.0);
  cam->set_max_depth(7.0);  // the authors dropped d >= 7000 mm
  dataset::DatasetReader reader(src, nyu);
  ASSERT_EQ(reader.size(), 5u);
  const std::string tum = ::testing::TempDir() + "/terrain_map_nyu_tum";
  fs::remove_all(tum);
  {
    dataset::DatasetWriter writer(tum, reader.camera());
    for (size_t i = 0; i < reader.size(); ++i) writer.Write(reader.Read(i));
  }
  const std::string map_dir = ::testing::TempDir() + "/terrain_map_nyu_out";
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({Terrain(), "map", "--dataset", tum, "--out", map_dir, "--resolution", "0.05", "--raycast"},
                                &out, &err, 300s),
            0)
      << out << err;
  EXPECT_NE(out.find("5 integrated, 0 rejected"), std::string::npos) << out;
  octomap::OcTree ours(map_dir + "/octree.bt");
  octomap::OcTree ref(src + "/octomap_slambook.bt");
  const auto a = OccupiedFinest(ours);
  const auto b = OccupiedFinest(ref);
  size_t inter = 0;
  for (const auto& k : a) inter += b.count(k);
  const double iou = static_cast<double>(inter) / static_cast<double>(a.size() + b.size() - inter);
  std::cout << "[ figures ] real NYU frames via terrain map: " << a.size() << " occupied voxels, authors' OctoMap "
            << b.size() << ", IoU " << iou << "\n";
  EXPECT_GE(iou, 0.99);
}

TEST(TerrainMapCli, RealTumFrameNeedsAPose) {
  const std::string src = testing::SourceDir() + "/tests/data/open3d_tum_frame";
  const std::string map_dir = ::testing::TempDir() + "/terrain_map_tum_out";
  std::string out, err;
  // No groundtruth.txt and no --trajectory: a clear error.
  EXPECT_EQ(testing::RunCommand({Terrain(), "map", "--dataset", src, "--out", map_dir}, &out, &err), 2);
  EXPECT_NE(err.find("no poses"), std::string::npos) << err;
  // A trajectory that covers the frame (stamp 1.0 s) and one that does not.
  const std::string traj = ::testing::TempDir() + "/terrain_map_tum_traj.txt";
  std::ofstream(traj) << "# timestamp tx ty tz qx qy qz qw\n"
                      << "1.000000 0 0 1.2 -0.7071067811865476 0 0 0.7071067811865476\n";
  ASSERT_EQ(testing::RunCommand({Terrain(), "map", "--dataset", src, "--out", map_dir, "--trajectory", traj,
                                 "--resolution", "0.02"},
                                &out, &err),
            0)
      << out << err;
  nlohmann::json summary = ReadJson(map_dir + "/summary.json");
  EXPECT_EQ(summary["frames_integrated"].get<int>(), 1);
  EXPECT_GT(summary["occupied_voxels"].get<int>(), 10000);
  EXPECT_GT(summary["blocks"].get<int>(), 100);
  std::ofstream(traj) << "5.0 0 0 1.2 0 0 0 1\n6.0 0 0 1.2 0 0 0 1\n";
  ASSERT_EQ(testing::RunCommand({Terrain(), "map", "--dataset", src, "--out", map_dir, "--trajectory", traj}, &out, &err), 0)
      << err;
  summary = ReadJson(map_dir + "/summary.json");
  EXPECT_EQ(summary["frames_integrated"].get<int>(), 0);
  EXPECT_EQ(summary["rejected_reasons"]["no_pose_NOT_INITIALIZED"].get<int>(), 1) << summary.dump();
}

}  // namespace
}  // namespace terrain
