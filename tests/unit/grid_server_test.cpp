// The grid stage's library (ColumnStore, GridCore, queries, snapshots, plan JSON) and the node's
// converters to the wire types, without DDS traffic.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_node/conversions.h"
#include "terrain/grid_node/map_announcement.h"
#include "terrain/grid_server/column_store.h"
#include "terrain/grid_server/grid_core.h"
#include "terrain/grid_server/grid_files.h"
#include "terrain/grid_server/grid_query.h"
#include "services/grid_server/lib/grid_snapshot.pb.h"

namespace terrain {
namespace {

using grid_server::ColumnStore;
using grid_server::OfferStatus;

constexpr double kRes = 0.015;  // [m]

// 2 x 1 columns: column 0 holds `z0` (ascending), column 1 holds `z1`.
grid::VoxelColumns Columns(uint64_t version, std::vector<int32_t> z0, std::vector<int32_t> z1,
                           uint8_t label = 4) {
  grid::VoxelColumns c;
  c.map_version = version;
  c.resolution = kRes;
  c.origin_key_x = 10;
  c.origin_key_y = -3;
  c.size_x = 2;
  c.size_y = 1;
  c.column_start = {0, static_cast<uint32_t>(z0.size()), static_cast<uint32_t>(z0.size() + z1.size())};
  c.z_index = z0;
  c.z_index.insert(c.z_index.end(), z1.begin(), z1.end());
  c.labels.assign(c.z_index.size(), label);
  return c;
}

grid::ElevationGridOptions Options() {
  grid::ElevationGridOptions o;
  o.set_max_robot_height(0.45);
  return o;
}

TEST(ColumnStoreTest, StackedRegionsMergeIntoWholeColumns) {
  grid::ElevationGrid grid(Options());
  ColumnStore store(kRes);
  // Region z = 0 holds the ground (z 0..2), region z = 1 a voxel at 0.3 m over column 0.
  ASSERT_EQ(store.Apply({0, 0, 0}, Columns(5, {0, 2}, {1}), grid).status, OfferStatus::kAccepted);
  EXPECT_FLOAT_EQ(grid.Height({10, -3}), 2.5 * kRes);
  ASSERT_EQ(store.Apply({0, 0, 1}, Columns(6, {20}, {}, 7), grid).status, OfferStatus::kAccepted);
  EXPECT_FLOAT_EQ(grid.Height({10, -3}), 20.5 * kRes);  // top of the whole column
  EXPECT_EQ(grid.Label({10, -3}), 7);
  EXPECT_FLOAT_EQ(grid.Height({11, -3}), 1.5 * kRes);   // region z = 1 does not erase column 1
  // A newer z = 0 sample keeps the z = 1 voxel on top.
  ASSERT_EQ(store.Apply({0, 0, 0}, Columns(7, {3}, {4}), grid).status, OfferStatus::kAccepted);
  EXPECT_FLOAT_EQ(grid.Height({10, -3}), 20.5 * kRes);
  EXPECT_FLOAT_EQ(grid.Height({11, -3}), 4.5 * kRes);
  const auto merged = store.Merged({0, 0, 0});
  ASSERT_TRUE(merged);
  EXPECT_EQ(merged->z_index, (std::vector<int32_t>{3, 20, 4}));
  EXPECT_EQ(merged->map_version, 7u);
}

TEST(ColumnStoreTest, ElevationsMergeAcrossTheStackAndLayersWithoutThemGetCentres) {
  grid::ElevationGrid grid(Options());
  ColumnStore store(kRes);
  grid::VoxelColumns ground = Columns(5, {0, 2}, {1});
  ground.elevations = {0.004f, 0.031f, 0.0262f};
  ASSERT_EQ(store.Apply({0, 0, 0}, ground, grid).status, OfferStatus::kAccepted);
  EXPECT_FLOAT_EQ(grid.Height({10, -3}), 0.031f);
  EXPECT_FLOAT_EQ(grid.Height({11, -3}), 0.0262f);
  // A layer from an older octree (no elevations) over column 0: its voxel centre.
  ASSERT_EQ(store.Apply({0, 0, 1}, Columns(6, {20}, {}, 7), grid).status, OfferStatus::kAccepted);
  const auto merged = store.Merged({0, 0, 0});
  ASSERT_TRUE(merged);
  EXPECT_EQ(merged->z_index, (std::vector<int32_t>{0, 2, 20, 1}));
  ASSERT_EQ(merged->elevations.size(), 4u);
  EXPECT_FLOAT_EQ(merged->elevations[1], 0.031f);
  EXPECT_FLOAT_EQ(merged->elevations[2], static_cast<float>(20.5 * kRes));
  EXPECT_FLOAT_EQ(grid.Height({10, -3}), static_cast<float>(20.5 * kRes));
  EXPECT_FLOAT_EQ(grid.Height({11, -3}), 0.0262f);
  // Malformed elevations are refused with the reason.
  grid::VoxelColumns bad = Columns(8, {0}, {1});
  bad.elevations = {0.01f};
  const auto r = store.Offer({0, 0, 0}, bad);
  EXPECT_EQ(r.status, OfferStatus::kInvalid);
  EXPECT_NE(r.message.find("1 elevations for 2 voxels"), std::string::npos) << r.message;
  bad.elevations = {0.01f, std::numeric_limits<float>::infinity()};
  EXPECT_EQ(store.Offer({0, 0, 0}, bad).message, "elevations must be finite");
}

TEST(ColumnStoreTest, StaleDuplicateAndMalformedSamplesAreIgnored) {
  grid::ElevationGrid grid(Options());
  ColumnStore store(kRes);
  ASSERT_EQ(store.Apply({1, 2, 0}, Columns(10, {5}, {6}), grid).status, OfferStatus::kAccepted);
  grid.TakeChangedTiles();
  const auto stale = store.Apply({1, 2, 0}, Columns(9, {1}, {1}), grid);
  EXPECT_EQ(stale.status, OfferStatus::kStale);
  EXPECT_NE(stale.message.find("older"), std::string::npos);
  EXPECT_EQ(store.Apply({1, 2, 0}, Columns(10, {1}, {1}), grid).status, OfferStatus::kDuplicate);
  EXPECT_FLOAT_EQ(grid.Height({10, -3}), 5.5 * kRes);
  EXPECT_TRUE(grid.TakeChangedTiles().empty());

  grid::VoxelColumns bad = Columns(11, {3, 2}, {});  // not ascending
  const auto r = store.Apply({1, 2, 0}, bad, grid);
  EXPECT_EQ(r.status, OfferStatus::kInvalid);
  EXPECT_NE(r.message.find("ascending"), std::string::npos);
  bad = Columns(11, {1}, {2});
  bad.resolution = 0.02;
  EXPECT_NE(store.Apply({1, 2, 0}, bad, grid).message.find("resolution"), std::string::npos);
  bad = Columns(11, {1}, {2});
  bad.ground_plane.normal = Eigen::Vector3d(1, 0, 0);
  EXPECT_EQ(store.Apply({1, 2, 0}, bad, grid).status, OfferStatus::kInvalid);
  EXPECT_EQ(store.Version({1, 2, 0}), 10u);
  EXPECT_FLOAT_EQ(grid.Height({10, -3}), 5.5 * kRes);  // nothing lost
  // Fuzz finding: a column offset beyond the voxels (ending at the right total) read past
  // z_index before it was refused.
  bad = Columns(12, {1, 2, 3}, {4});
  bad.column_start = {0, 100, 4};
  const auto beyond = store.Apply({1, 2, 0}, bad, grid);
  EXPECT_EQ(beyond.status, OfferStatus::kInvalid);
  EXPECT_NE(beyond.message.find("beyond"), std::string::npos) << beyond.message;
}

TEST(ColumnStoreTest, EmptyColumnsBecomeUnknownAndUnknownClassesUnlabelled) {
  grid::ElevationGrid grid(Options());
  ColumnStore store(kRes);
  ASSERT_EQ(store.Apply({0, 0, 0}, Columns(1, {5}, {6}, 3), grid).status, OfferStatus::kAccepted);
  grid::ColumnUpdateStats stats;
  // Column 0 loses its voxels; column 1 gets a label outside the catalogue (200).
  ASSERT_EQ(store.Apply({0, 0, 0}, Columns(2, {}, {6}, 200), grid, &stats).status, OfferStatus::kAccepted);
  EXPECT_TRUE(std::isnan(grid.Height({10, -3})));
  EXPECT_EQ(grid.Label({10, -3}), grid::kUnknownLabel);
  EXPECT_FLOAT_EQ(grid.Height({11, -3}), 6.5 * kRes);
  EXPECT_EQ(grid.Label({11, -3}), grid::kUnknownLabel);
  EXPECT_EQ(stats.unknown_class_labels, 1u);
  EXPECT_EQ(stats.cells_unknown, 1u);
  // Voxels above the robot (0.45 m over the ground z = 0) are ignored.
  ASSERT_EQ(store.Apply({0, 0, 0}, Columns(3, {1, 40}, {}), grid, &stats).status, OfferStatus::kAccepted);
  EXPECT_FLOAT_EQ(grid.Height({10, -3}), 1.5 * kRes);
  EXPECT_EQ(stats.voxels_above_robot, 1u);
}

grid::TileRaster RandomTile(std::mt19937_64& rng, uint64_t version) {
  grid::TileRaster t;
  t.key = {-2, 3};
  t.version = version;
  t.resolution = kRes;
  t.size_x = t.size_y = 64;
  t.origin_x = t.key.x * 64 * kRes;
  t.origin_y = t.key.y * 64 * kRes;
  std::uniform_real_distribution<float> h(-0.2f, 0.4f);
  std::uniform_int_distribution<int> l(0, 9);
  for (int i = 0; i < 64 * 64; ++i) {
    const int label = l(rng);
    t.heights.push_back(label == 9 ? grid::kUnknownHeight : h(rng));
    t.labels.push_back(label >= 8 ? grid::kUnknownLabel : static_cast<uint8_t>(label));
  }
  t.catalogue = "outdoor";
  return t;
}

// Fuzz finding: a finite but huge query box (1e300 m) made the cell count inf, and the error
// message cast it to an integer (undefined).
TEST(GridCoreTest, HugeQueryBoxIsInvalidWithAReadableMessage) {
  grid::GridServiceOptions options;
  options.set_robot_description("messor2.pbtxt");  // as deploy/config/grid.pbtxt
  grid_server::GridCore core(options);
  grid_server::GridQuery q;
  q.min_x = -1e300;
  q.min_y = -1e300;
  q.max_x = 1e300;
  q.max_y = 1e300;
  const grid_server::GridReply reply = core.Answer(q);
  EXPECT_EQ(reply.status, grid_server::QueryStatus::kInvalid);
  EXPECT_NE(reply.message.find("exceeds query.max_cells"), std::string::npos) << reply.message;
}

// Through the wire types and back (plain structs, no DDS traffic).
grid::TileRaster WireRoundTrip(const grid::TileRaster& tile) {
  msg::grid::GridTile m;
  grid_node::ToMessage(tile, 1, 2, &m);
  return grid_node::FromMessage(m);
}

grid::VoxelColumns WireRoundTrip(const grid::VoxelColumns& columns) {
  msg::blocks::VoxelColumns m;
  map_types::ToMessage(columns, 1, 2, &m);
  return map_types::FromMessage(m);
}

TEST(GridConversionsTest, TileColumnsAndReplyRoundTrip) {
  std::mt19937_64 rng(7);
  const grid::TileRaster tile = RandomTile(rng, 4);
  const grid::TileRaster back = WireRoundTrip(tile);
  EXPECT_EQ(back.key, tile.key);
  EXPECT_EQ(back.version, tile.version);
  EXPECT_EQ(back.origin_x, tile.origin_x);
  EXPECT_EQ(back.labels, tile.labels);
  ASSERT_EQ(back.heights.size(), tile.heights.size());
  for (size_t i = 0; i < tile.heights.size(); ++i) {
    EXPECT_TRUE(std::isnan(tile.heights[i]) ? std::isnan(back.heights[i]) : back.heights[i] == tile.heights[i]);
  }
  grid::VoxelColumns c = Columns(9, {1, 2}, {3});
  c.region.z = 4;
  c.ground_plane.normal = Eigen::Vector3d(0.1, 0.0, 0.995).normalized();
  c.ground_plane.offset = 0.25;
  const grid::VoxelColumns cb = WireRoundTrip(c);
  EXPECT_EQ(cb.region.z, 4);
  EXPECT_EQ(cb.column_start, c.column_start);
  EXPECT_EQ(cb.z_index, c.z_index);
  EXPECT_EQ(cb.labels, c.labels);
  EXPECT_TRUE(cb.elevations.empty());
  c.elevations = {0.011f, 0.034f, 0.049f};
  EXPECT_EQ(WireRoundTrip(c).elevations, c.elevations);
  EXPECT_EQ(cb.ground_plane.normal, c.ground_plane.normal);
  EXPECT_EQ(cb.ground_plane.offset, 0.25);

  grid::ElevationGrid grid(Options());
  ASSERT_EQ(grid.ApplyTile(tile).status, grid::TileApplyStatus::kApplied);
  const grid::RegionRaster coarse = grid.Read().ExtractCoarse(-1.9, 2.9, -1.0, 3.8);
  const grid_server::GridReply reply = grid_server::ToReply(coarse, 3, "me");
  EXPECT_EQ(reply.status, grid_server::QueryStatus::kOk);
  EXPECT_EQ(reply.level, grid_server::Level::kCoarse);
  EXPECT_EQ(reply.class_count, 8u);
  const grid::RegionRaster rb = grid_server::FromReply(reply);
  EXPECT_EQ(rb.class_probabilities, coarse.class_probabilities);
  EXPECT_TRUE(rb.labels.empty());  // IDL: labels travel for FINE only (majority = argmax P)
  EXPECT_EQ(rb.size_x, coarse.size_x);
  const grid::RegionRaster none = grid.Read().ExtractFine(10, 10, 11, 11);
  EXPECT_EQ(grid_server::ToReply(none, 1, "me").status, grid_server::QueryStatus::kEmpty);
}

TEST(GridClientLogicTest, OutOfOrderAndDuplicatedTilesKeepTheNewest) {
  std::mt19937_64 rng(11);
  const grid::TileRaster v2 = RandomTile(rng, 2), v5 = RandomTile(rng, 5);
  grid::ElevationGrid grid(Options());
  EXPECT_EQ(grid.ApplyTile(WireRoundTrip(v5)).status, grid::TileApplyStatus::kApplied);
  EXPECT_EQ(grid.ApplyTile(WireRoundTrip(v2)).status, grid::TileApplyStatus::kStale);
  EXPECT_EQ(grid.ApplyTile(WireRoundTrip(v5)).status, grid::TileApplyStatus::kDuplicate);
  grid::TileRaster bad = WireRoundTrip(v5);
  bad.version = 9;
  bad.labels.pop_back();
  EXPECT_EQ(grid.ApplyTile(bad).status, grid::TileApplyStatus::kInvalid);
  const auto held = grid_server::ExportTiles(grid);
  ASSERT_EQ(held.size(), 1u);
  EXPECT_EQ(held[0].version, 5u);
  EXPECT_EQ(held[0].labels, v5.labels);
}

TEST(MapAnnouncementTest, LedgerKeepsTheNewestVersionsAndCompletenessNeedsAllOfThem) {
  grid_node::TileVersionLedger ledger;
  EXPECT_TRUE(ledger.Note(0, 0, 3));
  EXPECT_TRUE(ledger.Note(1, 0, 2));
  EXPECT_FALSE(ledger.Note(0, 0, 3));  // duplicate
  EXPECT_FALSE(ledger.Note(0, 0, 1));  // older
  EXPECT_TRUE(ledger.Note(0, 0, 7));
  EXPECT_TRUE(ledger.Note(-4, 9, 1));
  EXPECT_EQ(ledger.tiles(), 3u);
  EXPECT_EQ(ledger.version_sum(), 7u + 2u + 1u);

  grid_node::MapCompleteness c;
  c.tiles = ledger.tiles();
  c.version_sum = ledger.version_sum();
  EXPECT_FALSE(c.complete());  // nothing announced yet
  c.announced = true;
  c.announced_tiles = 3;
  c.announced_version_sum = 10;
  EXPECT_TRUE(c.complete());
  c.announced_version_sum = 11;  // a tile changed again on the server: not here yet
  EXPECT_FALSE(c.complete());
  c.announced_version_sum = 10;
  c.announced_tiles = 4;  // a tile not here yet
  EXPECT_FALSE(c.complete());
}

TEST(GridFilesTest, SnapshotRoundTripKeepsVersionsAndRejectsOtherGeometry) {
  std::mt19937_64 rng(3);
  grid::ElevationGrid grid(Options());
  ASSERT_EQ(grid.ApplyTile(RandomTile(rng, 17)).status, grid::TileApplyStatus::kApplied);
  grid.SetCell({500, 500}, 0.25f, 6);
  const std::string path = ::testing::TempDir() + "/grid_server_test/grid_snapshot.pb";
  grid_server::WriteGridSnapshot(grid, path);
  grid::ElevationGrid restored(Options());
  EXPECT_EQ(grid_server::RestoreGridSnapshot(restored, path), 2u);
  const auto a = grid_server::ExportTiles(grid), b = grid_server::ExportTiles(restored);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].version, b[i].version);
    EXPECT_EQ(a[i].labels, b[i].labels);
    EXPECT_EQ(0, std::memcmp(a[i].heights.data(), b[i].heights.data(), a[i].heights.size() * sizeof(float)));
  }
  grid::ElevationGridOptions other = Options();
  other.set_tile_size(32);
  grid::ElevationGrid wrong(other);
  try {
    grid_server::RestoreGridSnapshot(wrong, path);
    FAIL() << "accepted another tile size";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
  EXPECT_EQ(wrong.KnownCellCount(), 0u);
  std::ofstream(path + ".bad") << "garbage";
  EXPECT_THROW(grid_server::RestoreGridSnapshot(restored, path + ".bad"), std::runtime_error);
}

// A restarted server restores the column store with the tiles: the samples DDS replays to it
// are recognised (duplicate, stale) instead of being applied over newer data, and a later
// update of one layer of a stacked footprint still merges with the saved other layer.
TEST(GridFilesTest, SnapshotSavesTheColumnStore) {
  grid::ElevationGrid grid(Options());
  ColumnStore store(kRes);
  ASSERT_EQ(store.Apply({0, 0, 0}, Columns(5, {0, 2}, {1}), grid).status, OfferStatus::kAccepted);
  ASSERT_EQ(store.Apply({0, 0, 1}, Columns(6, {20}, {}, 7), grid).status, OfferStatus::kAccepted);
  grid::VoxelColumns with_elevations = Columns(9, {3}, {4});
  with_elevations.elevations = {0.051f, 0.0702f};
  ASSERT_EQ(store.Apply({0, 0, 0}, with_elevations, grid).status, OfferStatus::kAccepted);
  const std::string path = ::testing::TempDir() + "/grid_server_test/store_snapshot.pb";
  grid_server::WriteGridSnapshot(grid, path, &store);

  grid::ElevationGrid restored(Options());
  ColumnStore restored_store(kRes);
  grid_server::RestoreGridSnapshot(restored, path, &restored_store);
  EXPECT_EQ(restored_store.region_count(), 2u);
  EXPECT_EQ(restored_store.Version({0, 0, 0}), 9u);
  EXPECT_EQ(restored_store.Version({0, 0, 1}), 6u);
  const uint64_t tile_version = restored.TileVersion(grid::TileIndex{0, -1});
  ASSERT_GT(tile_version, 0u);
  EXPECT_EQ(tile_version, grid.TileVersion(grid::TileIndex{0, -1}));
  // The replayed samples: the stale version 5 and the current 9 and 6 change nothing.
  EXPECT_EQ(restored_store.Apply({0, 0, 0}, Columns(5, {0, 2}, {1}), restored).status, OfferStatus::kStale);
  EXPECT_EQ(restored_store.Apply({0, 0, 0}, Columns(9, {3}, {4}), restored).status, OfferStatus::kDuplicate);
  EXPECT_EQ(restored_store.Apply({0, 0, 1}, Columns(6, {20}, {}, 7), restored).status, OfferStatus::kDuplicate);
  EXPECT_EQ(restored.TileVersion(grid::TileIndex{0, -1}), tile_version);
  EXPECT_FLOAT_EQ(restored.Height({11, -3}), 0.0702f);
  ASSERT_TRUE(restored_store.Merged({0, 0, 0}));
  EXPECT_EQ(restored_store.regions().at({0, 0, 0}).elevations, with_elevations.elevations);
  // A new ground sample merges with the saved overhang layer: column 0 keeps its top at 20.
  ASSERT_EQ(restored_store.Apply({0, 0, 0}, Columns(10, {1}, {8}), restored).status, OfferStatus::kAccepted);
  EXPECT_FLOAT_EQ(restored.Height({10, -3}), 20.5 * kRes);
  EXPECT_EQ(restored.Label({10, -3}), 7);
  EXPECT_FLOAT_EQ(restored.Height({11, -3}), 8.5 * kRes);

  // A malformed saved region is refused with the file and region named; grid and store are
  // left untouched.
  grid::GridSnapshot file;
  {
    std::ifstream in(path, std::ios::binary);
    ASSERT_TRUE(file.ParseFromIstream(&in));
  }
  ASSERT_EQ(file.regions_size(), 2);
  file.mutable_regions(1)->mutable_z_index()->pop_back();  // 3 bytes of the last int32
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    ASSERT_TRUE(file.SerializeToOstream(&out));
  }
  grid::ElevationGrid untouched(Options());
  ColumnStore untouched_store(kRes);
  try {
    grid_server::RestoreGridSnapshot(untouched, path, &untouched_store);
    FAIL() << "accepted a truncated region";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": region (0, 0, 1)"), std::string::npos) << e.what();
  }
  EXPECT_EQ(untouched_store.region_count(), 0u);
  EXPECT_EQ(untouched.KnownCellCount(), 0u);
}

TEST(GridFilesTest, PlanJsonPathsAndFeet) {
  const std::string path = ::testing::TempDir() + "/grid_server_test_plan.json";
  std::ofstream(path) << R"({"path": [[0, 1], [2, 3, 0.5]], "states": [{"feet": [[1, 1, 0], [2, 2, 0]]}, {}]})";
  grid_server::PlanOverlay overlay;
  grid_server::ReadPlanJson(path, &overlay);
  ASSERT_EQ(overlay.paths.size(), 1u);
  EXPECT_EQ(overlay.paths[0].points.size(), 2u);
  EXPECT_EQ(overlay.paths[0].points[1][1], 3.0);
  EXPECT_EQ(overlay.footholds.size(), 2u);
  std::ofstream(path) << R"({"nopath": 1})";
  EXPECT_THROW(grid_server::ReadPlanJson(path, &overlay), std::runtime_error);
}

}  // namespace
}  // namespace terrain
