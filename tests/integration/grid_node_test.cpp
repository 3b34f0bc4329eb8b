// terrain-grid as a separate process over real DDS: this test publishes VoxelColumns (stacked
// 3-D regions, a stale sample, a malformed one, empty columns, labels outside the catalogue); a
// client that starts after all updates reconstructs exactly the grid the server holds (compared
// tile by tile with the server's shutdown snapshot); fine / coarse query replies equal a direct
// library extraction; invalid queries get QUERY_INVALID and the service keeps answering; a
// client ignores out-of-order and duplicated tiles.
#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <thread>

#include "terrain/grid_node/grid_client.h"
#include "terrain/grid_node/conversions.h"
#include "terrain/grid_server/grid_query.h"
#include "terrain/testing/grid_samples.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using ColumnsData = map_types::VoxelColumns;
using grid_server::Level;
using grid_server::QueryStatus;
using ReplyData = grid_server::GridReply;
using TileData = grid::TileRaster;

using testing::ExpectSameReply;
using testing::ExpectSameTiles;
using testing::GridOptions;
using testing::Region;
using testing::SameFloat;
using testing::Tile;
constexpr double kRes = testing::kGridTestResolution;

class GridNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    participant_ = std::make_unique<transport::Participant>(options);
    snapshot_dir_ = ::testing::TempDir() + "/grid_node_test_snapshot";
    std::filesystem::remove_all(snapshot_dir_);
  }
  std::vector<std::string> Server() {
    return {testing::BinDir() + "/terrain-grid", "--domain", std::to_string(testing::TestDomain()),
            "--snapshot", snapshot_dir_, "--pictures", snapshot_dir_ + "/pictures"};
  }
  std::unique_ptr<transport::Participant> participant_;
  std::string snapshot_dir_;
};

TEST_F(GridNodeTest, LateJoinerReconstructsServerGridAndQueriesMatchLibrary) {
  testing::ChildProcess server(Server());
  ASSERT_TRUE(server.WaitForOutput("terrain-grid ready", 30s)) << server.ErrorOutput();
  transport::Publisher<msg::blocks::VoxelColumns> columns(*participant_, transport::topics::kVoxelColumns);
  ASSERT_TRUE(columns.WaitForSubscribers(1, 20s)) << server.ErrorOutput();
  uint64_t seq = 0;
  auto publish = [&](const ColumnsData& d) {
    msg::blocks::VoxelColumns m;
    grid_node::ToMessage(d, 0, seq++, &m);
    columns.Write(m);
    // One sample at a time: back to back, keep-last-1 history may replace a sample of a
    // region by the next one before it is sent, and the stale sample would never be tested.
    ASSERT_TRUE(columns.WaitForAcknowledgments(10s)) << server.ErrorOutput();
  };
  // 2 x 2 regions, region (0, 0) stacked with z = 1, then updates: a newer (0, 0, 0) with a
  // bump, a stale (1, 1, 0), a malformed one.
  publish(Region(0, 0, 0, 10));
  publish(Region(0, 0, 1, 11));
  publish(Region(1, 0, 0, 12));
  publish(Region(0, 1, 0, 13));
  publish(Region(1, 1, 0, 20, 1));
  publish(Region(0, 0, 0, 30, 2));
  publish(Region(1, 1, 0, 15, 5));  // older than version 20: must be ignored
  ColumnsData bad = Region(-1, 0, 0, 40);
  bad.column_start.pop_back();  // malformed
  publish(bad);
  ASSERT_TRUE(columns.WaitForAcknowledgments(10s));

  // The service has applied everything once a query over region (0, 0) shows the bump.
  grid_node::GridQueryClient queries(*participant_, "grid-node-test");
  ASSERT_TRUE(queries.WaitForService(20s));
  const int gx = 40, gy = 50;  // a cell of region (0, 0) that has voxels
  ASSERT_NE((gx * 31 + gy * 17) % 7, 0);
  const float expected = static_cast<float>(
      (std::lround(3 * std::sin(gx * 0.05) + 2 * std::cos(gy * 0.07)) + 2 + 0.5) * kRes);
  bool applied = false;
  for (int i = 0; i < 100 && !applied; ++i) {
    const auto r = queries.Query(Level::kFine, gx * kRes + 0.001, gy * kRes + 0.001, (gx + 1) * kRes - 0.001,
                                 (gy + 1) * kRes - 0.001, 5s);
    applied = r && r->status == QueryStatus::kOk && r->heights.size() == 1 && SameFloat(r->heights[0], expected);
    if (!applied) std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(applied) << server.ErrorOutput();
  std::this_thread::sleep_for(500ms);  // the tiles of the last update are published

  // A client that starts now gets every tile at its latest version (transient local).
  grid_node::GridClient client(*participant_, GridOptions());
  const size_t expected_tiles = 9;  // 2 x 2 regions of 96 cells = 192 cells = 3 x 3 tiles of 64
  ASSERT_TRUE(client.WaitUntil([&] { return grid_server::ExportTiles(client.grid()).size() >= expected_tiles; }, 30s))
      << client.stats().applied;
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(client.stats().invalid, 0u);
  EXPECT_GT(client.grid().KnownCellCount(), 30000u);
  // The server announces the map in its heartbeat (1 s period): all 9 tiles at the versions
  // the client holds.
  ASSERT_TRUE(client.WaitUntil([&] { return client.Completeness().announced; }, 10s));
  const grid_node::MapCompleteness announced = client.Completeness();
  EXPECT_TRUE(announced.complete());
  EXPECT_EQ(announced.announced_tiles, expected_tiles);
  uint64_t held_versions = 0;
  for (const TileData& t : grid_server::ExportTiles(client.grid())) held_versions += t.version;
  EXPECT_EQ(announced.announced_version_sum, held_versions);
  EXPECT_EQ(announced.version_sum, held_versions);
  // A client whose grid options do not match the tiles holds none of them: announced, not
  // complete.
  grid::ElevationGridOptions other = GridOptions();
  other.set_tile_size(other.tile_size() * 2);
  grid_node::GridClient mismatched(*participant_, other);
  ASSERT_TRUE(mismatched.WaitUntil([&] { return mismatched.Completeness().announced && mismatched.stats().invalid > 0; }, 10s));
  EXPECT_FALSE(mismatched.Completeness().complete());
  EXPECT_EQ(mismatched.Completeness().tiles, 0u);

  // Queries: fine and coarse replies equal the library's extraction of the same grid.
  for (Level level : {Level::kFine, Level::kCoarse}) {
    grid_server::GridQuery q;
    q.level = level;
    q.min_x = 0.3;
    q.min_y = 0.2;
    q.max_x = 2.1;
    q.max_y = 1.7;
    const auto reply = queries.Query(q, 10s);
    ASSERT_TRUE(reply);
    ASSERT_EQ(reply->status, QueryStatus::kOk) << reply->message;
    EXPECT_EQ(reply->client_id, "grid-node-test");
    ExpectSameReply(*reply, grid_server::ExtractReply(client.grid(), q));
    if (level == Level::kCoarse) {
      EXPECT_EQ(reply->class_count, 8u);
    }
  }
  // Outside the map: QUERY_EMPTY.
  const auto empty = queries.Query(Level::kFine, 50, 50, 51, 51, 10s);
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->status, QueryStatus::kEmpty);
  // Invalid regions: NaN, inverted, huge -> QUERY_INVALID with a message; the service lives on.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double bad_boxes[][4] = {{nan, 0, 1, 1}, {1, 1, 0, 0}, {0, 0, 0, 1}, {-1e6, -1e6, 1e6, 1e6},
                                 {0, 0, std::numeric_limits<double>::infinity(), 1}};
  for (const auto& b : bad_boxes) {
    const auto r = queries.Query(Level::kCoarse, b[0], b[1], b[2], b[3], 10s);
    ASSERT_TRUE(r) << "no reply";
    EXPECT_EQ(r->status, QueryStatus::kInvalid);
    EXPECT_FALSE(r->message.empty());
  }
  const auto after = queries.Query(Level::kFine, 0.3, 0.2, 0.6, 0.5, 10s);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, QueryStatus::kOk);
  EXPECT_TRUE(server.Running());

  // The server's grid at shutdown (its snapshot) equals the late client's, tile by tile.
  server.Signal(SIGTERM);
  ASSERT_EQ(server.Wait(30s), 0) << server.ErrorOutput();
  const std::vector<TileData> server_tiles =
      grid_server::ReadSnapshotTiles(snapshot_dir_ + "/grid_snapshot.pb", GridOptions());
  ExpectSameTiles(server_tiles, grid_server::ExportTiles(client.grid()));
  EXPECT_TRUE(std::filesystem::exists(snapshot_dir_ + "/pictures/classes.png"));

  // Restart from the snapshot: a fresh client receives the same cells, every tile at one version
  // above the snapshot's (a restarted grid's versions continue above its previous run's, which
  // may have published after its last snapshot: GridNode, AdvanceVersions).
  // The columns our writer replays to the new server (transient local: the latest sample of
  // each region, for (1, 1, 0) the stale version 15) are duplicates or stale to the column
  // store saved in the snapshot, so nothing is applied again.
  testing::ChildProcess restarted(Server());
  ASSERT_TRUE(restarted.WaitForOutput("terrain-grid ready", 30s)) << restarted.ErrorOutput();
  grid_node::GridClient client2(*participant_, GridOptions());
  // The restarted server announces its restored map; the client waits for exactly that.
  ASSERT_TRUE(client2.WaitUntil([&] { return client2.Completeness().complete(); }, 30s));
  EXPECT_EQ(client2.Completeness().announced_tiles, server_tiles.size());
  std::vector<TileData> held = grid_server::ExportTiles(client2.grid());
  ASSERT_EQ(held.size(), server_tiles.size());
  const uint64_t restart_version = held.front().version;
  for (size_t i = 0; i < held.size(); ++i) {
    EXPECT_GT(held[i].version, server_tiles[i].version);
    EXPECT_EQ(held[i].version, restart_version);
    held[i].version = server_tiles[i].version;
  }
  ExpectSameTiles(server_tiles, held);
}

TEST_F(GridNodeTest, ClientIgnoresOutOfOrderDuplicatedAndMalformedTiles) {
  transport::Publisher<msg::grid::GridTile> tiles(*participant_, transport::topics::kGridTiles);
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  transport::Participant client_participant(options);
  grid_node::GridClient client(client_participant, GridOptions());
  ASSERT_TRUE(tiles.WaitForSubscribers(1, 20s));
  uint64_t seq = 0;
  auto send = [&](const TileData& t) {
    msg::grid::GridTile m;
    grid_node::ToMessage(t, 0, seq++, &m);
    tiles.Write(m);
    ASSERT_TRUE(tiles.WaitForAcknowledgments(5s));
    std::this_thread::sleep_for(100ms);
  };
  send(Tile(2, -1, 5, 0.5f));
  send(Tile(2, -1, 3, 0.3f));  // older: ignored
  send(Tile(2, -1, 5, 0.5f));  // duplicate: ignored
  TileData bad = Tile(0, 0, 1, 0.1f);
  bad.heights.resize(10);      // malformed
  send(bad);
  ASSERT_TRUE(client.WaitUntil([&] { return client.stats().received >= 4; }, 10s));
  const grid_node::GridClientStats s = client.stats();
  EXPECT_EQ(s.applied, 1u);
  EXPECT_EQ(s.stale, 1u);
  EXPECT_EQ(s.duplicate, 1u);
  EXPECT_EQ(s.invalid, 1u);
  const std::vector<TileData> held = grid_server::ExportTiles(client.grid());
  ASSERT_EQ(held.size(), 1u);
  EXPECT_EQ(held[0].version, 5u);
  EXPECT_FLOAT_EQ(held[0].heights[0], 0.5f);
  send(Tile(2, -1, 7, 0.7f));  // newer: applied
  ASSERT_TRUE(client.WaitUntil([&] { return client.stats().applied >= 2; }, 10s));
  EXPECT_FLOAT_EQ(grid_server::ExportTiles(client.grid())[0].heights[0], 0.7f);
}

}  // namespace
}  // namespace terrain
