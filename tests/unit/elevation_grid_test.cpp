// Elevation grid model: cell update from voxel columns, unknown cells, tiles and
// versions, coarse cells (eq. 4) and their cache, spherical variance, footprint heights,
// raster / PCD / world-file export.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/export.h"
#include "terrain/raster/raster.h"

namespace fs = std::filesystem;
using terrain::grid::CellIndex;
using terrain::grid::CoarseCell;
using terrain::grid::CoarseIndex;
using terrain::grid::ElevationGrid;
using terrain::grid::ElevationGridOptions;
using terrain::grid::Footprint;
using terrain::grid::TileRaster;
using terrain::grid::kUnknownLabel;
using terrain::grid::RegionRaster;
using terrain::grid::TileApplyStatus;
using terrain::grid::TileIndex;
using terrain::grid::VoxelColumns;

namespace {

constexpr double kRes = 0.015;  // [m]

bool SameHeight(float a, float b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

// Columns of a region; voxels(cx, cy) gives (z index, label) pairs in ascending z.
template <typename Fn>
VoxelColumns MakeColumns(int32_t ox, int32_t oy, uint32_t sx, uint32_t sy, const Fn& voxels) {
  VoxelColumns c;
  c.resolution = kRes;
  c.origin_key_x = ox;
  c.origin_key_y = oy;
  c.size_x = sx;
  c.size_y = sy;
  c.column_start.push_back(0);
  for (uint32_t y = 0; y < sy; ++y) {
    for (uint32_t x = 0; x < sx; ++x) {
      for (const auto& v : voxels(x, y)) {
        c.z_index.push_back(v.first);
        c.labels.push_back(v.second);
      }
      c.column_start.push_back(static_cast<uint32_t>(c.z_index.size()));
    }
  }
  return c;
}

using Voxels = std::vector<std::pair<int32_t, uint8_t>>;

// Fills a rectangle of cells with heights h(ix, iy) [m] and label 0.
template <typename Fn>
void FillSurface(ElevationGrid& g, int32_t ix0, int32_t iy0, int32_t nx, int32_t ny, const Fn& h) {
  RegionRaster r;
  r.resolution = g.resolution();
  r.origin_x = ix0 * g.resolution();
  r.origin_y = iy0 * g.resolution();
  r.size_x = nx;
  r.size_y = ny;
  for (int32_t y = 0; y < ny; ++y) {
    for (int32_t x = 0; x < nx; ++x) {
      r.heights.push_back(static_cast<float>(h(ix0 + x, iy0 + y)));
      r.labels.push_back(0);
    }
  }
  g.WriteRegion(r);
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("terrain_grid_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

}  // namespace

TEST(ElevationGridOptions, DefaultsAndValidation) {
  ElevationGrid g;
  EXPECT_DOUBLE_EQ(g.resolution(), 0.015);
  EXPECT_EQ(g.tile_size(), 64);
  EXPECT_EQ(g.coarse_factor(), 6);
  EXPECT_NEAR(g.coarse_resolution(), 0.09, 1e-12);
  EXPECT_DOUBLE_EQ(g.max_robot_height(), 0.45);
  EXPECT_EQ(g.catalogue().name(), "outdoor");

  ElevationGridOptions bad;
  bad.set_resolution(0.0);
  EXPECT_THROW({ ElevationGrid x(bad); }, std::invalid_argument);
  ElevationGridOptions cat;
  cat.set_catalogue("underwater");
  EXPECT_THROW({ ElevationGrid x(cat); }, std::invalid_argument);
}

TEST(ElevationGrid, UnknownCellsAreExplicit) {
  ElevationGrid g;
  EXPECT_TRUE(std::isnan(g.Height({5, -7})));
  EXPECT_EQ(g.Label({5, -7}), kUnknownLabel);
  EXPECT_EQ(g.KnownCellCount(), 0u);
  // Writing an unknown cell where nothing is known creates no tile.
  EXPECT_FALSE(g.SetCell({5, -7}, terrain::grid::kUnknownHeight, kUnknownLabel));
  EXPECT_TRUE(g.TileKeys().empty());

  // A column batch with some empty columns: those cells are unknown, never 0.
  const VoxelColumns cols = MakeColumns(-3, -3, 6, 6, [](uint32_t x, uint32_t y) {
    return (x + y) % 2 ? Voxels{} : Voxels{{2, 5}};
  });
  const auto stats = g.UpdateFromColumns(cols);
  EXPECT_EQ(stats.columns, 36u);
  EXPECT_EQ(stats.cells_known, 18u);
  EXPECT_EQ(stats.cells_unknown, 18u);
  EXPECT_TRUE(std::isnan(g.Height({-2, -3})));
  EXPECT_EQ(g.Label({-2, -3}), kUnknownLabel);
  EXPECT_FLOAT_EQ(g.Height({-3, -3}), static_cast<float>(2.5 * kRes));
  EXPECT_EQ(g.Label({-3, -3}), 5);

  // A known cell whose column becomes empty turns unknown again.
  const VoxelColumns empty = MakeColumns(-3, -3, 1, 1, [](uint32_t, uint32_t) { return Voxels{}; });
  g.UpdateFromColumns(empty);
  EXPECT_TRUE(std::isnan(g.Height({-3, -3})));
  EXPECT_EQ(g.Label({-3, -3}), kUnknownLabel);

  const RegionRaster fine = g.Read().ExtractFine(-3 * kRes, -3 * kRes, 3 * kRes, 3 * kRes);
  ASSERT_EQ(fine.size_x, 6u);
  ASSERT_EQ(fine.size_y, 6u);
  EXPECT_TRUE(std::isnan(fine.heights[fine.Index(1, 0)]));
  EXPECT_EQ(fine.labels[fine.Index(1, 0)], kUnknownLabel);
  EXPECT_FLOAT_EQ(fine.heights[fine.Index(1, 1)], static_cast<float>(2.5 * kRes));
}

TEST(ElevationGrid, ContentDigestCoversCellsNotVersions) {
  const VoxelColumns cols = MakeColumns(-3, -3, 6, 6, [](uint32_t x, uint32_t y) {
    return (x + y) % 2 ? Voxels{} : Voxels{{2, 5}};
  });
  ElevationGrid a, b;
  EXPECT_EQ(a.ContentDigest(), b.ContentDigest());
  a.UpdateFromColumns(cols);
  b.UpdateFromColumns(cols);
  b.UpdateFromColumns(cols);  // no change, and a second update call
  EXPECT_EQ(a.ContentDigest(), b.ContentDigest());
  const uint64_t digest = a.ContentDigest();
  ASSERT_TRUE(a.SetCell({-3, -3}, static_cast<float>(2.5 * kRes), 6));  // another label
  EXPECT_NE(a.ContentDigest(), digest);
  ASSERT_TRUE(a.SetCell({-3, -3}, static_cast<float>(2.5 * kRes), 5));  // back: a newer version
  EXPECT_GT(a.TileVersion(a.TileKeys().front()), b.TileVersion(b.TileKeys().front()));
  EXPECT_EQ(a.ContentDigest(), digest);
  ASSERT_TRUE(a.SetCell({-3, -3}, static_cast<float>(3.5 * kRes), 5));  // another height
  EXPECT_NE(a.ContentDigest(), digest);
}

TEST(ElevationGrid, TopVoxelBelowMaxRobotHeight) {
  ElevationGrid g;  // max_robot_height 0.45 m
  // Ground voxel z=0 (grass), a bush voxel at 0.3 m, an overhanging branch at 0.6 m.
  const int32_t k03 = static_cast<int32_t>(std::floor(0.3 / kRes));
  const int32_t k06 = static_cast<int32_t>(std::floor(0.6 / kRes));
  VoxelColumns cols = MakeColumns(0, 0, 2, 1, [&](uint32_t x, uint32_t) {
    return x == 0 ? Voxels{{0, 0}, {k03, 1}, {k06, 2}} : Voxels{{k06, 2}};
  });
  const auto stats = g.UpdateFromColumns(cols);
  EXPECT_FLOAT_EQ(g.Height({0, 0}), static_cast<float>((k03 + 0.5) * kRes));
  EXPECT_EQ(g.Label({0, 0}), 1);  // the label of the voxel that set the height
  // Only voxels above the robot: unknown.
  EXPECT_TRUE(std::isnan(g.Height({1, 0})));
  EXPECT_EQ(g.Label({1, 0}), kUnknownLabel);
  EXPECT_EQ(stats.voxels_above_robot, 2u);

  // The local ground is the plane at the column: raised by 0.3 m the branch counts.
  cols.ground_plane.offset = 0.3;  // plane z = 0.3
  g.UpdateFromColumns(cols);
  EXPECT_FLOAT_EQ(g.Height({0, 0}), static_cast<float>((k06 + 0.5) * kRes));
  EXPECT_EQ(g.Label({0, 0}), 2);

  // A tilted plane: z = 0.5 x. Column at x = 0.6 m -> ground 0.3 m.
  VoxelColumns far = MakeColumns(40, 0, 1, 1, [&](uint32_t, uint32_t) {
    return Voxels{{k03, 3}, {k06 + 20, 4}};
  });
  const Eigen::Vector3d n = Eigen::Vector3d(-0.5, 0.0, 1.0).normalized();
  far.ground_plane.normal = n;
  far.ground_plane.offset = 0.0;
  g.UpdateFromColumns(far);
  // ground at x = 40.5 * r = 0.6075: 0.30375 m; limit 0.75375; voxel k06+20 = 0.9 m is above.
  EXPECT_FLOAT_EQ(g.Height({40, 0}), static_cast<float>((k03 + 0.5) * kRes));

  // A ground height function instead of the plane.
  g.UpdateFromColumns(far, [](double, double) { return 0.6; });
  EXPECT_FLOAT_EQ(g.Height({40, 0}), static_cast<float>((k06 + 20 + 0.5) * kRes));
  EXPECT_EQ(g.Label({40, 0}), 4);
}

TEST(ElevationGrid, HeightReferenceTopFace) {
  ElevationGridOptions o;
  o.set_height_reference(ElevationGridOptions::VOXEL_TOP);
  ElevationGrid g(o);
  g.UpdateFromColumns(MakeColumns(0, 0, 1, 1, [](uint32_t, uint32_t) { return Voxels{{-4, 0}}; }));
  EXPECT_FLOAT_EQ(g.Height({0, 0}), static_cast<float>(-3 * kRes));
}

TEST(ElevationGrid, MeanElevationIsTheDefaultHeightAndFallsBackToCentres) {
  ElevationGridOptions defaults;
  EXPECT_EQ(defaults.height_reference(), ElevationGridOptions::MEAN_ELEVATION);
  // Column 0: voxels 0 and 30 (0.46 m, above the robot's 0.45 m) with the octree's elevations;
  // column 1: voxel 2.
  VoxelColumns cols = MakeColumns(0, 0, 2, 1, [](uint32_t x, uint32_t) {
    return x == 0 ? Voxels{{0, 5}, {30, 1}} : Voxels{{2, 6}};
  });
  cols.elevations = {0.0031f, 0.4581f, 0.0377f};
  ElevationGrid g;
  g.UpdateFromColumns(cols);
  EXPECT_FLOAT_EQ(g.Height({0, 0}), 0.0031f);  // the top admissible voxel's elevation
  EXPECT_EQ(g.Label({0, 0}), 5);
  EXPECT_FLOAT_EQ(g.Height({1, 0}), 0.0377f);
  // The robot-height rule applies to the elevation: 0.4581 m is above 0.45 m, 0.449 is not.
  cols.elevations[1] = 0.449f;
  g.UpdateFromColumns(cols);
  EXPECT_FLOAT_EQ(g.Height({0, 0}), 0.449f);
  EXPECT_EQ(g.Label({0, 0}), 1);
  // Without elevations (a plain OctoMap): voxel centres.
  VoxelColumns plain = cols;
  plain.elevations.clear();
  ElevationGrid h;
  h.UpdateFromColumns(plain);
  EXPECT_FLOAT_EQ(h.Height({0, 0}), static_cast<float>(0.5 * kRes));
  EXPECT_FLOAT_EQ(h.Height({1, 0}), static_cast<float>(2.5 * kRes));
  // VOXEL_CENTRE ignores them.
  ElevationGridOptions centre;
  centre.set_height_reference(ElevationGridOptions::VOXEL_CENTRE);
  ElevationGrid c(centre);
  c.UpdateFromColumns(cols);
  EXPECT_FLOAT_EQ(c.Height({1, 0}), static_cast<float>(2.5 * kRes));
  // Malformed elevations: refused with the reason, grid unchanged.
  VoxelColumns short_list = cols;
  short_list.elevations.pop_back();
  try {
    g.UpdateFromColumns(short_list);
    FAIL() << "2 elevations for 3 voxels accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2 elevations for 3 voxels"), std::string::npos) << e.what();
  }
  VoxelColumns nan = cols;
  nan.elevations[2] = std::nanf("");
  try {
    g.UpdateFromColumns(nan);
    FAIL() << "NaN elevation accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("elevations must be finite"), std::string::npos) << e.what();
  }
  EXPECT_FLOAT_EQ(g.Height({1, 0}), 0.0377f);
}

TEST(ElevationGrid, BadColumnsAndUnknownClassLabels) {
  ElevationGrid g;
  VoxelColumns ok = MakeColumns(0, 0, 2, 2, [](uint32_t, uint32_t) { return Voxels{{1, 42}}; });
  const auto stats = g.UpdateFromColumns(ok);
  EXPECT_EQ(stats.unknown_class_labels, 4u);
  EXPECT_EQ(g.Label({1, 1}), kUnknownLabel);  // 42 is not an outdoor class
  EXPECT_FALSE(std::isnan(g.Height({1, 1})));  // the height stays

  VoxelColumns bad_res = ok;
  bad_res.resolution = 0.02;
  EXPECT_THROW(g.UpdateFromColumns(bad_res), std::invalid_argument);
  VoxelColumns bad_offsets = ok;
  bad_offsets.column_start.pop_back();
  EXPECT_THROW(g.UpdateFromColumns(bad_offsets), std::invalid_argument);
  VoxelColumns unsorted = MakeColumns(0, 0, 1, 1, [](uint32_t, uint32_t) {
    return Voxels{{5, 0}, {3, 0}};
  });
  EXPECT_THROW(g.UpdateFromColumns(unsorted), std::invalid_argument);
  VoxelColumns bad_plane = ok;
  bad_plane.ground_plane.normal = Eigen::Vector3d::UnitX();
  EXPECT_THROW(g.UpdateFromColumns(bad_plane), std::invalid_argument);
  try {
    g.UpdateFromColumns(bad_res);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("resolution"), std::string::npos);
  }
  // The grid kept its data.
  EXPECT_FLOAT_EQ(g.Height({1, 1}), static_cast<float>(1.5 * kRes));
  EXPECT_EQ(g.KnownCellCount(), 4u);
}

TEST(CoarseGrid, Eq4ExactOnHandMadePatch) {
  ElevationGrid g;
  // Coarse cell (-1, 2): fine cells x in [-6, -1], y in [12, 17].
  // Layout: 20 grass (0), 9 wall (4), 1 asphalt (7), 4 unlabelled known, 2 unknown.
  int n = 0;
  for (int32_t y = 12; y < 18; ++y) {
    for (int32_t x = -6; x < 0; ++x, ++n) {
      const float h = 0.01f * n;
      if (n < 20) {
        g.SetCell({x, y}, h, 0);
      } else if (n < 29) {
        g.SetCell({x, y}, h, 4);
      } else if (n < 30) {
        g.SetCell({x, y}, h, 7);
      } else if (n < 34) {
        g.SetCell({x, y}, h, kUnknownLabel);
      }  // 34, 35 stay unknown
    }
  }
  const CoarseCell c = g.Coarse({-1, 2});
  EXPECT_EQ(c.cell_count, 36);
  EXPECT_EQ(c.known_count, 34);
  EXPECT_EQ(c.labelled_count, 30);
  EXPECT_EQ(c.class_count, 8);
  EXPECT_FLOAT_EQ(c.max_height, 0.33f);
  EXPECT_EQ(c.probabilities[0], static_cast<float>(20.0 / 30.0));
  EXPECT_EQ(c.probabilities[4], static_cast<float>(9.0 / 30.0));
  EXPECT_EQ(c.probabilities[7], static_cast<float>(1.0 / 30.0));
  for (int k : {1, 2, 3, 5, 6}) EXPECT_EQ(c.probabilities[k], 0.f);
  float sum = 0.f;
  for (int k = 0; k < 8; ++k) sum += c.probabilities[k];
  EXPECT_NEAR(sum, 1.0f, 1e-6);
  EXPECT_EQ(c.majority_label, 0);
  EXPECT_FLOAT_EQ(c.known_fraction(), 34.f / 36.f);
  // The paper's denominator i_max * j_max = 36.
  EXPECT_NEAR(c.PaperProbability(0), 20.0 / 36.0, 1e-6);
  EXPECT_NEAR(c.PaperProbability(4), 9.0 / 36.0, 1e-6);

  // A uniform patch of one class: P = 1 exactly; an unseen coarse cell: unknown.
  for (int32_t y = 0; y < 6; ++y)
    for (int32_t x = 0; x < 6; ++x) g.SetCell({x, y}, 0.0f, 6);
  EXPECT_EQ(g.Coarse({0, 0}).probabilities[6], 1.0f);
  EXPECT_EQ(g.Coarse({0, 0}).majority_label, 6);
  const CoarseCell none = g.Coarse({50, 50});
  EXPECT_TRUE(std::isnan(none.max_height));
  EXPECT_EQ(none.known_count, 0);
  EXPECT_EQ(none.majority_label, kUnknownLabel);
  EXPECT_EQ(none.probabilities[0], 0.f);

  // The coarse region carries the same values.
  const RegionRaster r = g.Read().ExtractCoarse(-0.09, 0.18, 0.0, 0.27);
  ASSERT_EQ(r.size_x, 1u);
  ASSERT_EQ(r.size_y, 1u);
  EXPECT_EQ(r.class_count, 8u);
  EXPECT_FLOAT_EQ(r.heights[0], 0.33f);
  EXPECT_EQ(r.class_probabilities[4], static_cast<float>(9.0 / 30.0));
}

TEST(CoarseGrid, CacheInvalidation) {
  ElevationGrid g;
  FillSurface(g, 0, 0, 128, 128, [](int32_t, int32_t) { return 0.1; });
  const CoarseIndex a{1, 1};
  EXPECT_FLOAT_EQ(g.Coarse(a).max_height, 0.1f);
  auto s0 = g.cache_stats();
  EXPECT_EQ(s0.misses, 1u);
  EXPECT_FLOAT_EQ(g.Coarse(a).max_height, 0.1f);
  auto s1 = g.cache_stats();
  EXPECT_EQ(s1.hits, s0.hits + 1);

  // A fine update inside the coarse cell: the next query sees it.
  g.SetCell({7, 8}, 0.5f, 3);
  const CoarseCell updated = g.Coarse(a);
  EXPECT_FLOAT_EQ(updated.max_height, 0.5f);
  EXPECT_EQ(updated.probabilities[3], static_cast<float>(1.0 / 36.0));
  auto s2 = g.cache_stats();
  EXPECT_EQ(s2.invalidations, s1.invalidations + 1);
  EXPECT_EQ(s2.misses, s1.misses + 1);

  // Unrelated updates (same tile, other coarse cell; other tile; columns) keep the entry.
  g.SetCell({30, 30}, 0.9f, 1);
  g.UpdateFromColumns(MakeColumns(100, 100, 10, 10, [](uint32_t, uint32_t) { return Voxels{{3, 0}}; }));
  const auto s3 = g.cache_stats();
  EXPECT_FLOAT_EQ(g.Coarse(a).max_height, 0.5f);
  const auto s4 = g.cache_stats();
  EXPECT_EQ(s4.hits, s3.hits + 1);
  EXPECT_EQ(s4.misses, s3.misses);
  EXPECT_EQ(s4.invalidations, s2.invalidations);

  // An update by columns inside the cell, and a tile applied from the wire, invalidate it.
  g.UpdateFromColumns(MakeColumns(7, 8, 1, 1, [](uint32_t, uint32_t) { return Voxels{{25, 2}}; }));
  EXPECT_FLOAT_EQ(g.Coarse(a).max_height, static_cast<float>(25.5 * kRes));
  ElevationGrid other;
  other.SetCell({9, 9}, 2.0f, 0);
  TileRaster t = *other.ExportTile({0, 0});
  t.version = g.TileVersion({0, 0}) + 1;
  ASSERT_EQ(g.ApplyTile(t).status, TileApplyStatus::kApplied);
  EXPECT_FLOAT_EQ(g.Coarse(a).max_height, 2.0f);
  // A no-op update invalidates nothing.
  const auto s5 = g.cache_stats();
  EXPECT_FALSE(g.SetCell({9, 9}, 2.0f, 0));
  g.Coarse(a);
  EXPECT_EQ(g.cache_stats().hits, s5.hits + 1);
}

TEST(Tiles, VersionsOutOfOrderAndDuplicates) {
  ElevationGrid server;
  server.SetCell({1, 2}, 0.25f, 1);
  const TileIndex key{0, 0};
  const TileRaster v1 = *server.ExportTile(key);
  EXPECT_EQ(v1.version, 1u);
  EXPECT_EQ(v1.size_x, 64u);
  EXPECT_EQ(v1.heights.size(), 64u * 64u);
  EXPECT_FLOAT_EQ(v1.heights[2 * 64 + 1], 0.25f);  // row-major, row = y
  EXPECT_EQ(v1.labels[2 * 64 + 1], 1);
  EXPECT_TRUE(std::isnan(v1.heights[0]));
  EXPECT_EQ(v1.labels[0], kUnknownLabel);
  EXPECT_EQ(v1.catalogue, "outdoor");
  server.SetCell({1, 2}, 0.30f, 2);
  const TileRaster v2 = *server.ExportTile(key);
  EXPECT_EQ(v2.version, 2u);
  // One version step per update call, however many cells change.
  server.UpdateFromColumns(MakeColumns(0, 0, 10, 10, [](uint32_t, uint32_t) { return Voxels{{1, 0}}; }));
  EXPECT_EQ(server.TileVersion(key), 3u);
  EXPECT_EQ(server.TakeChangedTiles(), std::vector<TileIndex>{key});
  EXPECT_TRUE(server.TakeChangedTiles().empty());

  ElevationGrid client;
  EXPECT_EQ(client.ApplyTile(v2).status, TileApplyStatus::kApplied);
  const auto stale = client.ApplyTile(v1);
  EXPECT_EQ(stale.status, TileApplyStatus::kStale);
  EXPECT_FLOAT_EQ(client.Height({1, 2}), 0.30f);
  EXPECT_EQ(client.Label({1, 2}), 2);
  EXPECT_EQ(client.ApplyTile(v2).status, TileApplyStatus::kDuplicate);
  EXPECT_EQ(client.TileVersion(key), 2u);

  // Malformed tiles are rejected without touching the stored one.
  TileRaster bad = v2;
  bad.version = 9;
  bad.heights.pop_back();
  EXPECT_EQ(client.ApplyTile(bad).status, TileApplyStatus::kInvalid);
  bad = v2;
  bad.version = 9;
  bad.resolution = 0.02;
  EXPECT_EQ(client.ApplyTile(bad).status, TileApplyStatus::kInvalid);
  bad = v2;
  bad.version = 9;
  bad.origin_x = 1.0;
  EXPECT_EQ(client.ApplyTile(bad).status, TileApplyStatus::kInvalid);
  bad = v2;
  bad.version = 9;
  bad.labels[5] = 77;
  const auto r = client.ApplyTile(bad);
  EXPECT_EQ(r.status, TileApplyStatus::kInvalid);
  EXPECT_NE(r.message.find("77"), std::string::npos);
  bad = v2;
  bad.version = 9;
  bad.catalogue = "indoor";
  EXPECT_EQ(client.ApplyTile(bad).status, TileApplyStatus::kInvalid);
  EXPECT_EQ(client.TileVersion(key), 2u);
  EXPECT_FLOAT_EQ(client.Height({1, 2}), 0.30f);
}

// A restarted service raises its versions above anything its previous run published: the
// raised tiles count as changed (published again) and new tiles start above the floor.
TEST(Tiles, AdvanceVersionsRaisesEveryTileAndNewTilesStartAboveIt) {
  ElevationGrid server;
  server.SetCell({1, 2}, 0.25f, 1);       // tile (0, 0), version 1
  server.SetCell({64 * 3, 0}, 0.5f, 1);   // tile (3, 0), version 1
  server.SetCell({64 * 3, 0}, 0.75f, 1);  // version 2
  server.TakeChangedTiles();
  server.AdvanceVersions(1000);
  EXPECT_EQ(server.TileVersion({0, 0}), 1000u);
  EXPECT_EQ(server.TileVersion({3, 0}), 1000u);
  EXPECT_EQ(server.TakeChangedTiles(), (std::vector<TileIndex>{{0, 0}, {3, 0}}));
  server.SetCell({1, 2}, 0.30f, 2);
  EXPECT_EQ(server.TileVersion({0, 0}), 1001u);
  server.SetCell({0, 64 * 5}, 0.1f, 1);  // a new tile
  EXPECT_EQ(server.TileVersion({0, 5}), 1001u);
  server.AdvanceVersions(10);  // never lowers
  EXPECT_EQ(server.TileVersion({0, 0}), 1001u);
  EXPECT_TRUE(server.TakeChangedTiles() == (std::vector<TileIndex>{{0, 0}, {0, 5}}));

  // A client that held the previous run's tiles takes the raised ones.
  ElevationGrid client;
  TileRaster old = *server.ExportTile({3, 0});
  old.version = 999;
  ASSERT_EQ(client.ApplyTile(old).status, TileApplyStatus::kApplied);
  EXPECT_EQ(client.ApplyTile(*server.ExportTile({3, 0})).status, TileApplyStatus::kApplied);
  EXPECT_EQ(client.TileVersion({3, 0}), 1000u);
}

TEST(Tiles, LateJoinerReconstructsGridFromShuffledDuplicatedTiles) {
  ElevationGrid server;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<float> h(-0.2f, 0.4f);
  std::uniform_int_distribution<int> label(0, 8);  // 8 -> unknown label
  // Three rounds of updates over a region spanning negative indices and 9 tiles.
  std::vector<TileRaster> published;
  for (int round = 0; round < 3; ++round) {
    const VoxelColumns cols = MakeColumns(-70 + round * 5, -70, 150, 150, [&](uint32_t, uint32_t) {
      const int l = label(rng);
      if (l == 8 && rng() % 3 == 0) return Voxels{};
      return Voxels{{static_cast<int32_t>(h(rng) / kRes), static_cast<uint8_t>(l == 8 ? 255 : l)}};
    });
    server.UpdateFromColumns(cols);
    for (const TileIndex& k : server.TakeChangedTiles()) published.push_back(*server.ExportTile(k));
  }
  std::vector<TileRaster> delivered = published;
  delivered.insert(delivered.end(), published.begin(), published.end());  // duplicates
  std::shuffle(delivered.begin(), delivered.end(), rng);                    // out of order
  ElevationGrid client;
  for (const TileRaster& t : delivered) {
    const auto r = client.ApplyTile(t);
    EXPECT_NE(r.status, TileApplyStatus::kInvalid) << r.message;
  }
  ASSERT_EQ(client.TileKeys(), server.TileKeys());
  for (const TileIndex& k : server.TileKeys()) {
    const TileRaster a = *server.ExportTile(k), b = *client.ExportTile(k);
    EXPECT_EQ(a.version, b.version);
    ASSERT_EQ(a.heights.size(), b.heights.size());
    for (size_t i = 0; i < a.heights.size(); ++i) {
      ASSERT_TRUE(SameHeight(a.heights[i], b.heights[i]));
      ASSERT_EQ(a.labels[i], b.labels[i]);
    }
  }
}

TEST(SphericalVariance, ZeroOnPlanes) {
  ElevationGrid g;
  FillSurface(g, 0, 0, 200, 200, [](int32_t, int32_t) { return 0.12; });
  const Footprint patch{1.0, 1.0, 0.0, 0.3, 0.2};
  const auto flat = g.SphericalVariance(patch);
  ASSERT_TRUE(flat.valid());
  EXPECT_EQ(flat.omega, 0.0);
  EXPECT_EQ(flat.triangle_count, flat.possible_triangles);
  EXPECT_EQ(flat.triangle_count, 2 * 19 * 12);  // 20 x 13 cell centres inside

  ElevationGrid tilted;
  FillSurface(tilted, 0, 0, 200, 200, [](int32_t ix, int32_t iy) {
    return 0.05 + 0.3 * (ix + 0.5) * kRes - 0.2 * (iy + 0.5) * kRes;
  });
  const auto t = tilted.SphericalVariance(patch);
  ASSERT_TRUE(t.valid());
  EXPECT_NEAR(t.omega, 0.0, 1e-9);
  // Rotated patch on the tilted plane: still a plane.
  EXPECT_NEAR(tilted.SphericalVariance(Footprint{1.2, 0.9, 0.7, 0.3, 0.2}).omega, 0.0, 1e-9);

  // No known cell: invalid (NaN), not 0.
  const auto none = g.SphericalVariance(Footprint{10.0, 10.0, 0.0, 0.3, 0.2});
  EXPECT_FALSE(none.valid());
  EXPECT_TRUE(std::isnan(none.omega));
}

TEST(SphericalVariance, IncreasesWithRoughness) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> pattern(100 * 100);
  for (double& p : pattern) p = noise(rng);
  double previous = -1.0;
  for (const double amplitude : {0.0, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05}) {
    ElevationGrid g;
    FillSurface(g, 0, 0, 100, 100, [&](int32_t ix, int32_t iy) {
      return 0.1 + 0.2 * ix * kRes + amplitude * pattern[iy * 100 + ix];
    });
    const auto sv = g.SphericalVariance(Footprint{0.75, 0.75, 0.0, 0.3, 0.2});
    ASSERT_TRUE(sv.valid());
    EXPECT_GT(sv.omega, previous) << "amplitude " << amplitude;
    EXPECT_LE(sv.omega, 1.0);
    previous = sv.omega;
  }
  EXPECT_GT(previous, 0.1);

  // Spherical-variance map over coarse cells.
  ElevationGrid g;
  FillSurface(g, 0, 0, 60, 60, [](int32_t, int32_t) { return 0.0; });
  const RegionRaster map = g.Read().SphericalVarianceMap(0.0, 0.0, 0.9, 0.9, 0.3, 0.2);
  EXPECT_EQ(map.size_x, 10u);
  EXPECT_EQ(map.size_y, 10u);
  EXPECT_EQ(map.heights[map.Index(5, 5)], 0.0f);
}

TEST(Footprint, MaxHeightUnderRotatedFootprint) {
  ElevationGrid g;
  FillSurface(g, 0, 0, 140, 140, [](int32_t, int32_t) { return 0.0; });
  // Spike A on the 45-degree diagonal (inside the rotated footprint only), spike B on the
  // x axis (inside the axis-aligned footprint only).
  const CellIndex a = g.CellOf(1.0 + 0.127, 1.0 + 0.127);
  const CellIndex b = g.CellOf(1.19, 1.0);
  g.SetCell(a, 0.5f, 0);
  g.SetCell(b, 0.8f, 0);
  const double ax = g.CellCentreX(a.x) - 1.0, ay = g.CellCentreY(a.y) - 1.0;
  ASSERT_LT(std::abs((ax + ay) / std::sqrt(2.0)), 0.2);
  ASSERT_LT(std::abs((ay - ax) / std::sqrt(2.0)), 0.05);

  const auto aligned = g.MaxHeightUnder(Footprint{1.0, 1.0, 0.0, 0.4, 0.1});
  EXPECT_FLOAT_EQ(aligned.max_height, 0.8f);
  const auto rotated = g.MaxHeightUnder(Footprint{1.0, 1.0, M_PI / 4, 0.4, 0.1});
  EXPECT_FLOAT_EQ(rotated.max_height, 0.5f);
  EXPECT_EQ(rotated.known_cells, rotated.total_cells);
  EXPECT_GT(rotated.total_cells, 100);
  const auto neither = g.MaxHeightUnder(Footprint{1.0, 1.0, -M_PI / 4, 0.4, 0.1});
  EXPECT_FLOAT_EQ(neither.max_height, 0.0f);
  // 90 degrees: the long axis along y, spike B (0.19 m along x) is outside.
  EXPECT_FLOAT_EQ(g.MaxHeightUnder(Footprint{1.0, 1.0, M_PI / 2, 0.4, 0.1}).max_height, 0.0f);
  // Over unknown terrain: NaN with the cell count.
  const auto unknown = g.MaxHeightUnder(Footprint{5.0, 5.0, 0.3, 0.299, 0.205});
  EXPECT_TRUE(std::isnan(unknown.max_height));
  EXPECT_EQ(unknown.known_cells, 0);
  EXPECT_GT(unknown.total_cells, 0);
  EXPECT_THROW(g.MaxHeightUnder(Footprint{1.0, 1.0, 0.0, -1.0, 0.1}), std::invalid_argument);
}

TEST(Export, RasterRoundTripExact) {
  ElevationGrid g;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> h(-1.0f, 1.0f);
  for (int32_t y = -80; y < 50; ++y) {
    for (int32_t x = -20; x < 90; ++x) {
      if (rng() % 5 == 0) continue;  // holes
      g.SetCell({x, y}, h(rng), static_cast<uint8_t>(rng() % 9 == 8 ? 255 : rng() % 8));
    }
  }
  const fs::path dir = TempDir("raster");
  terrain::grid::ExportRasterDir(g, dir.string());
  const terrain::raster::RasterGrid r = terrain::raster::ReadRaster(dir.string());
  CellIndex lo, hi;
  ASSERT_TRUE(g.Read().KnownBounds(&lo, &hi));
  EXPECT_EQ(r.width, hi.x - lo.x + 1);
  EXPECT_EQ(r.height, hi.y - lo.y + 1);
  EXPECT_DOUBLE_EQ(r.origin_x, lo.x * kRes);
  EXPECT_DOUBLE_EQ(r.origin_y, lo.y * kRes);
  EXPECT_EQ(r.classes, g.catalogue().Names());
  // Row 0 is the row of largest y.
  EXPECT_TRUE(SameHeight(r.HeightAt({0, 0}), g.Height({lo.x, hi.y})));
  EXPECT_TRUE(SameHeight(r.HeightAt({r.height - 1, 0}), g.Height({lo.x, lo.y})));

  ElevationGrid back;
  terrain::grid::ImportRaster(back, r);
  EXPECT_EQ(back.KnownCellCount(), g.KnownCellCount());
  for (int32_t y = lo.y; y <= hi.y; ++y) {
    for (int32_t x = lo.x; x <= hi.x; ++x) {
      ASSERT_TRUE(SameHeight(back.Height({x, y}), g.Height({x, y}))) << x << "," << y;
      ASSERT_EQ(back.Label({x, y}), g.Label({x, y}));
    }
  }
  // Wrong class names are refused.
  terrain::raster::RasterGrid indoor = r;
  indoor.classes = {"floor"};
  EXPECT_THROW(terrain::grid::ImportRaster(back, indoor), std::invalid_argument);
  terrain::raster::RasterGrid shifted = r;
  shifted.origin_x += 0.004;
  EXPECT_THROW(terrain::grid::ImportRaster(back, shifted), std::invalid_argument);
  fs::remove_all(dir);
}

TEST(Export, PcdAndWorldFile) {
  ElevationGrid g;
  g.SetCell({-1, 2}, 0.25f, 3);
  g.SetCell({10, 20}, 0.5f, kUnknownLabel);
  const fs::path dir = TempDir("pcd");
  const std::string pcd = (dir / "grid.pcd").string();
  EXPECT_EQ(terrain::grid::WritePcd(g, pcd), 2u);
  pcl::PointCloud<pcl::PointXYZL> cloud;
  ASSERT_EQ(pcl::io::loadPCDFile(pcd, cloud), 0);
  ASSERT_EQ(cloud.size(), 2u);
  bool found = false;
  for (const auto& p : cloud) {
    if (p.label == 3) {
      found = true;
      EXPECT_FLOAT_EQ(p.x, static_cast<float>(-0.5 * kRes));
      EXPECT_FLOAT_EQ(p.y, static_cast<float>(2.5 * kRes));
      EXPECT_FLOAT_EQ(p.z, 0.25f);
    } else {
      EXPECT_EQ(p.label, 255u);
    }
  }
  EXPECT_TRUE(found);
  EXPECT_EQ(terrain::grid::WritePcd(g, (dir / "ascii.pcd").string(), false), 2u);

  const terrain::raster::RasterGrid r = terrain::grid::ToRaster(g);
  const std::string tif = (dir / "dem.tif").string();
  terrain::grid::WriteWorldFileTiff(r, tif);
  std::ifstream tfw(terrain::grid::WorldFilePath(tif));
  std::vector<double> v(6);
  for (double& x : v) tfw >> x;
  ASSERT_TRUE(tfw);
  EXPECT_DOUBLE_EQ(v[0], kRes);
  EXPECT_DOUBLE_EQ(v[3], -kRes);
  EXPECT_NEAR(v[4], -0.5 * kRes, 1e-12);            // centre of the upper-left pixel (x)
  EXPECT_NEAR(v[5], 20.5 * kRes, 1e-12);            // centre of the upper-left pixel (y)
  fs::remove_all(dir);
}

TEST(ElevationGrid, ConcurrentReaderAndWriter) {
  ElevationGrid g;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int i = 0; i < 40; ++i) {
      g.UpdateFromColumns(MakeColumns(0, 0, 96, 96, [&](uint32_t, uint32_t) {
        return Voxels{{i % 7, static_cast<uint8_t>(i % 8)}};
      }));
    }
    done = true;
  });
  size_t queries = 0;
  do {
    const auto view = g.Read();
    const CoarseCell c = view.Coarse({3, 3});
    if (c.known()) {
      EXPECT_EQ(c.known_count, 36);
      EXPECT_EQ(c.labelled_count, 36);
      EXPECT_FLOAT_EQ(c.probabilities[c.majority_label], 1.0f);  // one batch = one label
    }
    ++queries;
  } while (!done);
  writer.join();
  const CoarseCell last = g.Coarse({3, 3});
  EXPECT_FLOAT_EQ(last.max_height, static_cast<float>((39 % 7 + 0.5) * kRes));
  EXPECT_EQ(last.majority_label, 39 % 8);
  EXPECT_GT(queries, 0u);
}
