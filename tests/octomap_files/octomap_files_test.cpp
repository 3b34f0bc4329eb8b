// The map files of `terrain map` opened by OctoMap alone, as octovis or another OctoMap program
// would: terrain-octomap-only-reader links nothing of the project. On a small simulator walk:
//  - octree_colour.ot reads as OctoMap's ColorOcTree with every occupied voxel of our map, each
//    with its mean colour (the mean over the map equals our own map's, read with this library);
//  - octree.bt reads as a plain OcTree with the same occupied space (OctoMap prunes it on write);
//  - octree.ot (tree id SemanticOcTree) is refused by OctoMap alone: the reason octree_colour.ot
//    is written.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "terrain/octree/semantic_map.h"
#include "terrain/testing/files.h"
#include "terrain/testing/process.h"

namespace terrain {
namespace {

std::string Bin(const std::string& name) { return testing::BinDir() + "/" + name; }

class OctomapFilesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::FreshTempDir("octomap_files").string());
    std::string out, err;
    ASSERT_EQ(testing::RunCommand({Bin("terrain"), "sim", "--scene", "lab", "--seed", "2",
                                   "--frames", "6", "--out", *dir_ + "/dataset"},
                                  &out, &err),
              0)
        << err;
    ASSERT_EQ(testing::RunCommand({Bin("terrain"), "map", "--dataset", *dir_ + "/dataset", "--out",
                                   *dir_ + "/map", "--progress-period", "0"},
                                  &out, &err),
              0)
        << err;
  }
  static void TearDownTestSuite() { delete dir_; }

  // The reader's JSON line, or a null value when it failed (its stderr in *error).
  static nlohmann::json Read(const std::string& file, std::string* error) {
    std::string out;
    if (testing::RunCommand(
            {testing::BinDir() + "/../tests/terrain-octomap-only-reader", *dir_ + "/map/" + file},
            &out, error) != 0) {
      return nullptr;
    }
    return nlohmann::json::parse(out);
  }

  static std::string* dir_;
};
std::string* OctomapFilesTest::dir_ = nullptr;

TEST_F(OctomapFilesTest, TheColourOtAndTheBtOpenInOctomapAloneTheOwnOtDoesNot) {
  // Our map, read with this library: occupied voxels and their mean colour.
  octree::SemanticMap map{octree::OctreeOptions()};
  map.RestoreSnapshot(*dir_ + "/map");
  size_t occupied = 0, leaves = 0, occupied_voxels = 0;
  double sum[3] = {0, 0, 0};
  for (auto it = map.tree().begin_leafs(), end = map.tree().end_leafs(); it != end; ++it) {
    ++leaves;
    if (!map.tree().isNodeOccupied(*it)) continue;
    ++occupied;
    occupied_voxels += size_t{1} << (3 * (map.tree().getTreeDepth() - it.getDepth()));
    sum[0] += std::lround(it->mean_r());
    sum[1] += std::lround(it->mean_g());
    sum[2] += std::lround(it->mean_b());
  }
  ASSERT_GT(occupied, 1000u);

  std::string error;
  const nlohmann::json colour = Read("octree_colour.ot", &error);
  ASSERT_FALSE(colour.is_null()) << error;
  EXPECT_EQ(colour["type"], "ColorOcTree");
  EXPECT_DOUBLE_EQ(colour["resolution"].get<double>(), map.resolution());
  EXPECT_EQ(colour["leaves"].get<size_t>(), leaves);
  EXPECT_EQ(colour["occupied"].get<size_t>(), occupied);
  EXPECT_EQ(colour["occupied_voxels"].get<size_t>(), occupied_voxels);
  EXPECT_GT(colour["coloured"].get<size_t>(), occupied * 99 / 100);  // not OctoMap's default white
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(colour["mean_rgb"][c].get<double>(), sum[c] / static_cast<double>(occupied), 1e-6)
        << c;
  }

  const nlohmann::json bt = Read("octree.bt", &error);
  ASSERT_FALSE(bt.is_null()) << error;
  EXPECT_EQ(bt["type"], "OcTree");
  EXPECT_EQ(bt["occupied_voxels"].get<size_t>(),
            occupied_voxels);  // .bt is pruned: fewer, larger leaves

  const nlohmann::json own = Read("octree.ot", &error);
  EXPECT_TRUE(own.is_null()) << "OctoMap alone should not know the tree id SemanticOcTree";
  EXPECT_NE(error.find("cannot read"), std::string::npos) << error;
}

}  // namespace
}  // namespace terrain
