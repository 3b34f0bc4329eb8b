// Raster exchange format: round trip, NaN heights, row order, errors naming the file.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "terrain/testing/files.h"
#include "terrain/raster/raster.h"

namespace fs = std::filesystem;
using terrain::raster::Cell;
using terrain::raster::RasterError;
using terrain::raster::RasterGrid;

namespace {

RasterGrid Sample() {
  RasterGrid g;
  g.origin_x = -1.0;
  g.origin_y = 2.0;
  g.resolution = 0.5;
  g.classes = {"grass", "bushes"};
  g.Resize(4, 3);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      g.heights[g.Index({r, c})] = static_cast<float>(r * 10 + c) * 0.01f;
      g.class_ids[g.Index({r, c})] = static_cast<uint8_t>((r + c) % 2);
    }
  }
  g.heights[g.Index({1, 2})] = std::nanf("");
  g.class_ids[g.Index({1, 2})] = 255;
  g.start = terrain::raster::Pose2D{0.1, 2.2, 0.5};
  g.goal = terrain::raster::Pose2D{0.9, 3.1, -1.0};
  return g;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace

TEST(Raster, CellIndexingIsNorthUp) {
  const RasterGrid g = Sample();
  // Lower-left cell is the last row, first column.
  const Cell ll = g.CellAt(-0.99, 2.01);
  EXPECT_EQ(ll.row, 2);
  EXPECT_EQ(ll.col, 0);
  const Cell ur = g.CellAt(0.99, 3.49);
  EXPECT_EQ(ur.row, 0);
  EXPECT_EQ(ur.col, 3);
  EXPECT_DOUBLE_EQ(g.CentreY(0), 3.25);
  EXPECT_DOUBLE_EQ(g.CentreX(3), 0.75);
  EXPECT_FALSE(g.Contains(g.CellAt(-1.01, 2.5)));
}

TEST(Raster, RoundTripKeepsValuesNaNAndPoses) {
  const fs::path dir = terrain::testing::FreshTempDir("terrain_raster_test_roundtrip", false);
  const RasterGrid g = Sample();
  terrain::raster::WriteRaster(dir.string(), g);
  const RasterGrid r = terrain::raster::ReadRaster(dir.string());
  ASSERT_EQ(r.width, 4);
  ASSERT_EQ(r.height, 3);
  EXPECT_EQ(r.classes, g.classes);
  EXPECT_DOUBLE_EQ(r.origin_x, -1.0);
  EXPECT_DOUBLE_EQ(r.resolution, 0.5);
  for (size_t i = 0; i < g.heights.size(); ++i) {
    if (std::isnan(g.heights[i])) {
      EXPECT_TRUE(std::isnan(r.heights[i]));
    } else {
      EXPECT_EQ(r.heights[i], g.heights[i]);
    }
    EXPECT_EQ(r.class_ids[i], g.class_ids[i]);
  }
  ASSERT_TRUE(r.start && r.goal);
  EXPECT_DOUBLE_EQ(r.start->yaw, 0.5);
  EXPECT_DOUBLE_EQ(r.goal->y, 3.1);
  // Writing twice gives identical bytes.
  const fs::path dir2 = terrain::testing::FreshTempDir("terrain_raster_test_roundtrip2", false);
  terrain::raster::WriteRaster(dir2.string(), g);
  for (const char* f : {"height.tiff", "classes.png", "grid.json"}) {
    EXPECT_EQ(ReadAll(dir / f), ReadAll(dir2 / f)) << f;
  }
}

TEST(Raster, ErrorsNameTheFile) {
  const fs::path dir = terrain::testing::FreshTempDir("terrain_raster_test_errors", false);
  terrain::raster::WriteRaster(dir.string(), Sample());
  {
    std::ofstream out(dir / "grid.json");
    out << R"({"origin_x": 0, "origin_y": 0, "resolution": 0.5, "width": 5, "height": 3, "classes": []})";
  }
  try {
    terrain::raster::ReadRaster(dir.string());
    FAIL() << "size mismatch accepted";
  } catch (const RasterError& e) {
    EXPECT_NE(std::string(e.what()).find("height.tiff"), std::string::npos) << e.what();
  }
  {
    std::ofstream out(dir / "grid.json");
    out << R"({"origin_x": 0, "resolution": 0.5})";
  }
  try {
    terrain::raster::ReadRaster(dir.string());
    FAIL() << "missing field accepted";
  } catch (const RasterError& e) {
    EXPECT_NE(std::string(e.what()).find("grid.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("origin_y"), std::string::npos) << e.what();
  }
  fs::remove(dir / "classes.png");
  EXPECT_THROW(terrain::raster::ReadRaster((dir / "nowhere").string()), RasterError);
}
