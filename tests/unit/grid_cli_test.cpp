// `terrain grid` and `terrain render` end to end: simulator datasets (whole walks) mapped with
// `terrain map` and gridded with `terrain grid --map` are compared with the simulator's ground
// truth (gt/height.tiff, gt/classes.png); real OctoMaps (tests/data) go through `terrain grid
// --octomap`; `terrain render` draws the pictures with a plan path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>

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

// Whole default walks (not a few frames: the heights used to degrade as frames added up,
// before the column filter) of two small seeded worlds: campus (grass, leaves, pavement; 74 frames) and park
// (grass, leaves, pavement, asphalt under a tree; 103 frames), 6 x 6 m.
class GridCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = ::testing::TempDir() + "/grid_cli_test";
    fs::remove_all(root_);
    fs::create_directories(root_);
    for (const char* scene : {"campus", "park"}) {
      const std::string ds = root_ + "/ds_" + scene, map = root_ + "/map_" + scene;
      ASSERT_EQ(RunTool({Terrain(), "sim", "--scene", scene, "--seed", "5", "--size-x", "6", "--size-y", "6",
                         "--out", ds}), 0);
      ASSERT_EQ(RunTool({Terrain(), "map", "--dataset", ds, "--out", map}), 0);
      ASSERT_EQ(RunTool({Terrain(), "grid", "--map", map, "--out", root_ + "/grid_" + scene}), 0);
    }
    // The same campus grid with every voxel carrying its block's label (no refinement).
    std::ofstream(root_ + "/block_labels.pbtxt") << "label_refinement: BLOCK\n";
    ASSERT_EQ(RunTool({Terrain(), "grid", "--map", root_ + "/map_campus", "--octree-config",
                       root_ + "/block_labels.pbtxt", "--out", root_ + "/grid_campus_block"}),
              0);
  }
  static std::string root_;
};
std::string GridCliTest::root_;

struct HeightFigures {
  size_t observed = 0, within = 0, labelled = 0, agree = 0;
  size_t same_labelled = 0, same_agree = 0;  // labelled cells whose true surface is <= 0.15 m above the grid's
  double rmse = 0.0;
  std::map<std::string, std::pair<size_t, size_t>> ground;  // ground class -> observed, within 2 cm
};

HeightFigures CompareWithTruth(const raster::RasterGrid& grid, const raster::RasterGrid& gt) {
  HeightFigures f;
  const std::set<std::string> ground = {"grass", "leaves", "concrete", "pavement", "asphalt"};
  double sq = 0.0;
  for (int row = 0; row < grid.height; ++row) {
    for (int col = 0; col < grid.width; ++col) {
      const raster::Cell c{row, col};
      const float h = grid.HeightAt(c);
      if (std::isnan(h)) continue;
      const raster::Cell g = gt.CellAt(grid.CentreX(col), grid.CentreY(row));
      if (!gt.Contains(g) || std::isnan(gt.HeightAt(g))) continue;
      ++f.observed;
      const double d = h - gt.HeightAt(g);
      sq += d * d;
      const bool ok = std::abs(d) <= 0.02;
      f.within += ok;
      if (gt.ClassAt(g) < gt.classes.size() && ground.count(gt.classes[gt.ClassAt(g)]) > 0) {
        auto& n = f.ground[gt.classes[gt.ClassAt(g)]];
        ++n.first;
        n.second += ok;
      }
      // Labels came from ground-truth projection (terrain map's block majority labels).
      if (grid.ClassAt(c) != 255 && gt.ClassAt(g) != 255) {
        ++f.labelled;
        f.agree += grid.ClassAt(c) == gt.ClassAt(g);
        if (gt.HeightAt(g) - h <= 0.15) {
          ++f.same_labelled;
          f.same_agree += grid.ClassAt(c) == gt.ClassAt(g);
        }
      }
    }
  }
  f.rmse = f.observed ? std::sqrt(sq / f.observed) : 0.0;
  return f;
}

// Acceptance target: on a whole walk >= 95 % of the observed cells of every ground class lie within
// 2 cm of the true surface (trees, bushes and walls are cut at the robot's height, so only
// the ground classes are asserted). The same figures as `terrain compare --json` ("per_class").
TEST_F(GridCliTest, FineGridMatchesSimulatorGroundTruthOnWholeWalks) {
  for (const std::string scene : {"campus", "park"}) {
    const raster::RasterGrid grid = raster::ReadRaster(root_ + "/grid_" + scene);
    const raster::RasterGrid gt = raster::ReadRaster(root_ + "/ds_" + scene + "/gt");
    ASSERT_NEAR(grid.resolution, gt.resolution, 1e-9);
    EXPECT_EQ(grid.classes, gt.classes);
    for (const char* f : {"grid.pcd", "height_geo.tiff", "height_geo.tfw"}) {
      EXPECT_TRUE(fs::exists(root_ + "/grid_" + scene + "/" + f)) << f;
    }
    const HeightFigures f = CompareWithTruth(grid, gt);
    ASSERT_GT(f.observed, 100000u) << scene;
    const double agreement = f.labelled ? double(f.agree) / f.labelled : 0.0;
    std::printf("%s: %zu observed cells, RMSE %.4f m, %.2f %% within 2 cm, %zu labelled, label agreement %.2f %%\n",
                scene.c_str(), f.observed, f.rmse, 100.0 * f.within / f.observed, f.labelled, 100 * agreement);
    size_t ground_cells = 0;
    for (const auto& [name, n] : f.ground) {
      std::printf("  %s: %zu cells, %.2f %% within 2 cm\n", name.c_str(), n.first, 100.0 * n.second / n.first);
      ::testing::Test::RecordProperty(scene + "_" + name + "_within_2cm", std::to_string(double(n.second) / n.first));
      ground_cells += n.first;
      if (n.first < 1000) continue;  // too few cells for a percentage
      EXPECT_GE(double(n.second) / n.first, 0.95) << scene << " " << name;
    }
    EXPECT_GT(ground_cells, f.observed / 2) << scene;
    EXPECT_GT(f.labelled, f.observed / 4) << scene;
    if (scene == "campus") {
      EXPECT_GE(agreement, 0.80);
    }
  }
  // Both worlds have these ground classes with enough cells to be asserted.
  EXPECT_GE(CompareWithTruth(raster::ReadRaster(root_ + "/grid_park"), raster::ReadRaster(root_ + "/ds_park/gt"))
                .ground["asphalt"].first, 1000u);
}

// Acceptance target: cell labels as good as block labels. The blocks here carry their ground-truth
// majority label (terrain map), so every cell lost is lost between blocks and cells: at class
// borders and in the leaf litter scattered over grass and paving. The octree's colour
// refinement (OctreeOptions.label_refinement COLOUR) re-decides each voxel's label among the
// labels of the blocks around it; it must gain on the block labels and reach 90 %.
TEST_F(GridCliTest, CellLabelsRefinedBeyondTheirBlockLabels) {
  const raster::RasterGrid gt = raster::ReadRaster(root_ + "/ds_campus/gt");
  const HeightFigures refined = CompareWithTruth(raster::ReadRaster(root_ + "/grid_campus"), gt);
  const HeightFigures block = CompareWithTruth(raster::ReadRaster(root_ + "/grid_campus_block"), gt);
  const double a_refined = double(refined.agree) / refined.labelled;
  const double a_block = double(block.agree) / block.labelled;
  std::printf("campus cell labels: %.2f %% refined, %.2f %% with block labels (%zu labelled cells)\n",
              100 * a_refined, 100 * a_block, refined.labelled);
  EXPECT_EQ(refined.labelled, block.labelled);
  EXPECT_GE(a_refined, 0.90);
  EXPECT_GE(a_refined, a_block + 0.03);
  // Park: a tree's canopy covers a fifth of the scene; the grid, cut at the robot's height,
  // shows the ground under it, which the top-down truth calls "trees". Where the grid shows
  // the truth's surface, the labels agree.
  const HeightFigures park = CompareWithTruth(raster::ReadRaster(root_ + "/grid_park"), raster::ReadRaster(root_ + "/ds_park/gt"));
  const double a_park = double(park.same_agree) / park.same_labelled;
  std::printf("park cell labels on the truth's surface: %.2f %% of %zu\n", 100 * a_park, park.same_labelled);
  EXPECT_GT(park.same_labelled, park.labelled / 2);
  EXPECT_GE(a_park, 0.95);
}

TEST_F(GridCliTest, RenderWritesPicturesWithPlanPath) {
  const std::string plan = root_ + "/plan.json";
  std::ofstream(plan) << R"({"path": [[0.8, 3.7, 0.0], [2.5, 3.0], [5.1, 3.8]],
                            "states": [{"feet": [[0.9, 3.8, 0.0], [0.7, 3.6, 0.0]]}]})";
  std::string out;
  ASSERT_EQ(RunTool({Terrain(), "render", "--grid", root_ + "/grid_campus", "--path", plan, "--out", root_ + "/pics"}, &out), 0);
  for (const char* f : {"classes.png", "elevation.png", "spherical_variance.png"}) {
    ASSERT_TRUE(fs::exists(root_ + "/pics/" + f)) << f << "\n" << out;
    EXPECT_GT(fs::file_size(root_ + "/pics/" + f), 1000u) << f;
  }
  // The simulator's ground truth is the same format: it renders too.
  ASSERT_EQ(RunTool({Terrain(), "render", "--grid", root_ + "/ds_campus/gt", "--out", root_ + "/gt_pics"}), 0);
  EXPECT_TRUE(fs::exists(root_ + "/gt_pics/classes.png"));
}

TEST_F(GridCliTest, BadInputIsAClearError) {
  std::string out, err;
  EXPECT_EQ(testing::RunCommand({Terrain(), "grid", "--map", root_ + "/nothing", "--out", root_ + "/x"}, &out, &err), 1);
  EXPECT_NE(err.find("map_state.pb"), std::string::npos) << err;
  EXPECT_EQ(testing::RunCommand({Terrain(), "grid", "--octomap", root_ + "/ds_campus/gt/grid.json", "--out", root_ + "/x"}, &out, &err), 1);
  EXPECT_NE(err.find("grid.json"), std::string::npos) << err;
  const std::string bad_plan = root_ + "/bad_plan.json";
  std::ofstream(bad_plan) << R"({"path": [[1.0]]})";
  EXPECT_EQ(testing::RunCommand({Terrain(), "render", "--grid", root_ + "/grid_campus", "--path", bad_plan, "--out", root_ + "/x"}, &out, &err), 1);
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
