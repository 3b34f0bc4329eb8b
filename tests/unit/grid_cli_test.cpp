// `terrain grid` and `terrain render` end to end: a simulator dataset mapped with `terrain map`
// and gridded with `terrain grid --map` is compared with the simulator's ground truth
// (gt/height.tiff, gt/classes.png); real OctoMaps (tests/data) go through `terrain grid
// --octomap`; `terrain render` draws the pictures with a plan path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "terrain/raster/raster.h"
#include "terrain/testing/process.h"

namespace terrain {
namespace {

namespace fs = std::filesystem;

std::string Terrain() { return testing::BinDir() + "/terrain"; }

int RunTool(const std::vector<std::string>& argv, std::string* out = nullptr, std::string* err = nullptr) {
  std::string o, e;
  const int code = testing::RunCommand(argv, &o, &e, std::chrono::seconds(600));
  if (out) *out = o;
  if (err) *err = e;
  if (code != 0) std::cerr << "command failed (" << code << "): " << argv[0] << " " << argv[1] << "\n" << o << e;
  return code;
}

class GridCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = ::testing::TempDir() + "/grid_cli_test";
    fs::remove_all(root_);
    fs::create_directories(root_);
    // Small campus world (6 x 6 m, 8 frames), seeded: the same run gives the same figures.
    ASSERT_EQ(RunTool({Terrain(), "sim", "--scene", "campus", "--seed", "5", "--frames", "8", "--size-x", "6",
                   "--size-y", "6", "--out", root_ + "/ds"}), 0);
    ASSERT_EQ(RunTool({Terrain(), "map", "--dataset", root_ + "/ds", "--out", root_ + "/map"}), 0);
    ASSERT_EQ(RunTool({Terrain(), "grid", "--map", root_ + "/map", "--out", root_ + "/grid"}), 0);
  }
  static std::string root_;
};
std::string GridCliTest::root_;

TEST_F(GridCliTest, FineGridMatchesSimulatorGroundTruth) {
  const raster::RasterGrid grid = raster::ReadRaster(root_ + "/grid");
  const raster::RasterGrid gt = raster::ReadRaster(root_ + "/ds/gt");
  ASSERT_NEAR(grid.resolution, gt.resolution, 1e-9);
  EXPECT_EQ(grid.classes, gt.classes);
  for (const char* f : {"grid.pcd", "height_geo.tiff", "height_geo.tfw"}) {
    EXPECT_TRUE(fs::exists(root_ + "/grid/" + f)) << f;
  }
  size_t observed = 0, within = 0, labelled = 0, agree = 0, outside = 0;
  size_t per_class[9][2] = {};  // gt class -> observed, within 2 cm
  double sq = 0.0;
  for (int row = 0; row < grid.height; ++row) {
    for (int col = 0; col < grid.width; ++col) {
      const raster::Cell c{row, col};
      const float h = grid.HeightAt(c);
      if (std::isnan(h)) continue;
      const raster::Cell g = gt.CellAt(grid.CentreX(col), grid.CentreY(row));
      if (!gt.Contains(g) || std::isnan(gt.HeightAt(g))) {
        ++outside;
        continue;
      }
      ++observed;
      const double d = h - gt.HeightAt(g);
      sq += d * d;
      if (std::abs(d) <= 0.02) ++within;
      const uint8_t k = gt.ClassAt(g) < 8 ? gt.ClassAt(g) : 8;
      ++per_class[k][0];
      if (std::abs(d) <= 0.02) ++per_class[k][1];
      // Labels came from ground-truth projection (terrain map's block majority labels).
      if (grid.ClassAt(c) != 255 && gt.ClassAt(g) != 255) {
        ++labelled;
        if (grid.ClassAt(c) == gt.ClassAt(g)) ++agree;
      }
    }
  }
  ASSERT_GT(observed, 10000u);
  const double rmse = std::sqrt(sq / observed);
  const double fraction = double(within) / observed;
  const double agreement = labelled ? double(agree) / labelled : 0.0;
  std::printf("ground truth: %zu observed cells (%zu outside gt), RMSE %.4f m, %.2f %% within 2 cm, "
              "%zu labelled, label agreement %.2f %%\n",
              observed, outside, rmse, 100 * fraction, labelled, 100 * agreement);
  for (int k = 0; k < 9; ++k) {
    if (per_class[k][0] == 0) continue;
    std::printf("  gt class %s: %zu cells, %.2f %% within 2 cm\n", k < 8 ? gt.classes[k].c_str() : "unknown",
                per_class[k][0], 100.0 * per_class[k][1] / per_class[k][0]);
  }
  ::testing::Test::RecordProperty("rmse_m", std::to_string(rmse));
  ::testing::Test::RecordProperty("within_2cm", std::to_string(fraction));
  ::testing::Test::RecordProperty("label_agreement", std::to_string(agreement));
  EXPECT_GE(fraction, 0.95);
  EXPECT_GT(labelled, observed / 4);
  EXPECT_GE(agreement, 0.80);
}

TEST_F(GridCliTest, RenderWritesPicturesWithPlanPath) {
  const std::string plan = root_ + "/plan.json";
  std::ofstream(plan) << R"({"path": [[0.8, 3.7, 0.0], [2.5, 3.0], [5.1, 3.8]],
                            "states": [{"feet": [[0.9, 3.8, 0.0], [0.7, 3.6, 0.0]]}]})";
  std::string out;
  ASSERT_EQ(RunTool({Terrain(), "render", "--grid", root_ + "/grid", "--path", plan, "--out", root_ + "/pics"}, &out), 0);
  for (const char* f : {"classes.png", "elevation.png", "spherical_variance.png"}) {
    ASSERT_TRUE(fs::exists(root_ + "/pics/" + f)) << f << "\n" << out;
    EXPECT_GT(fs::file_size(root_ + "/pics/" + f), 1000u) << f;
  }
  // The simulator's ground truth is the same format: it renders too.
  ASSERT_EQ(RunTool({Terrain(), "render", "--grid", root_ + "/ds/gt", "--out", root_ + "/gt_pics"}), 0);
  EXPECT_TRUE(fs::exists(root_ + "/gt_pics/classes.png"));
}

TEST_F(GridCliTest, BadInputIsAClearError) {
  std::string out, err;
  EXPECT_EQ(testing::RunCommand({Terrain(), "grid", "--map", root_ + "/nothing", "--out", root_ + "/x"}, &out, &err), 1);
  EXPECT_NE(err.find("map_state.pb"), std::string::npos) << err;
  EXPECT_EQ(testing::RunCommand({Terrain(), "grid", "--octomap", root_ + "/ds/gt/grid.json", "--out", root_ + "/x"}, &out, &err), 1);
  EXPECT_NE(err.find("grid.json"), std::string::npos) << err;
  const std::string bad_plan = root_ + "/bad_plan.json";
  std::ofstream(bad_plan) << R"({"path": [[1.0]]})";
  EXPECT_EQ(testing::RunCommand({Terrain(), "render", "--grid", root_ + "/grid", "--path", bad_plan, "--out", root_ + "/x"}, &out, &err), 1);
  EXPECT_NE(err.find("path[0]"), std::string::npos) << err;
}

void ExpectOctomapGrid(const std::string& file, const std::string& out_dir, double resolution) {
  std::string out;
  ASSERT_EQ(RunTool({Terrain(), "grid", "--octomap", file, "--out", out_dir}, &out), 0);
  std::cout << out;
  const raster::RasterGrid g = raster::ReadRaster(out_dir);
  EXPECT_NEAR(g.resolution, resolution, 1e-6);
  size_t known = 0;
  for (size_t i = 0; i < g.heights.size(); ++i) {
    if (std::isnan(g.heights[i])) continue;
    ++known;
    EXPECT_EQ(g.class_ids[i], 255) << "geometry-only maps have unknown labels";
  }
  EXPECT_GT(known, 100u);
}

TEST(GridOctomapTest, RealNyuSlambookOctomap) {
  const std::string file = testing::SourceDir() + "/tests/data/nyu_dining_5frames/octomap_slambook.bt";
  ExpectOctomapGrid(file, ::testing::TempDir() + "/grid_octomap_nyu", 0.05);
}

TEST(GridOctomapTest, RealFreiburg079Octomap) {
  const std::string file = testing::SourceDir() + "/tests/data/octomap_fr079/geb079.bt";
  const std::string dir = ::testing::TempDir() + "/grid_octomap_fr079";
  ExpectOctomapGrid(file, dir, 0.08);
  // The corridor floor, not the ceiling (2.8 m): the max-height rule removes the ceiling.
  const raster::RasterGrid g = raster::ReadRaster(dir);
  size_t low = 0, known = 0;
  for (float h : g.heights) {
    if (std::isnan(h)) continue;
    ++known;
    if (h < 0.6f) ++low;
  }
  EXPECT_GT(double(low) / known, 0.5);
}

}  // namespace
}  // namespace terrain
