// grid_node::GridNode on a transport::InProcessBus: no network, no domain, no sleeps. The test
// writes voxel columns (stacked regions, a newer version, a stale one, a malformed one), drives
// the node's Process() and checks that
//  - a client that joins after every update holds exactly the node's grid (transient-local
//    tiles), and the node announces that map in its heartbeat counters;
//  - fine and coarse query replies equal the library's extraction; a region outside the map
//    is QUERY_EMPTY and invalid regions QUERY_INVALID with a message;
//  - a client ignores out-of-order, duplicated and malformed tiles;
//  - a node restarted from a snapshot older than what its previous run published (that run
//    aborted before its shutdown snapshot) still replaces those tiles at a client.
// The multi-process test (tests/integration/grid_node_test.cpp) covers the same over Fast DDS,
// the snapshot, pictures and a restart.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <future>
#include <limits>
#include <vector>

#include "terrain/grid_node/conversions.h"
#include "terrain/grid_node/grid_client.h"
#include "terrain/grid_node/grid_node.h"
#include "terrain/grid_server/grid_query.h"
#include "terrain/service/service_status.h"
#include "terrain/testing/grid_samples.h"
#include "terrain/transport/in_process_bus.h"
#include "terrain/transport/publisher.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using grid_server::Level;
using grid_server::QueryStatus;

class GridNodeInProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    *options_.mutable_grid() = testing::GridOptions();
    options_.mutable_publish()->set_min_period_s(0);  // tiles go out at every Process()
    node_ = std::make_unique<grid_node::GridNode>(bus_, options_, status_);
  }

  void Publish(transport::Publisher<msg::blocks::VoxelColumns>& columns,
               const map_types::VoxelColumns& data) {
    msg::blocks::VoxelColumns m;
    grid_node::ToMessage(data, 0, seq_++, &m);
    columns.Write(m);
    // One sample at a time, as the DDS test: keep-last 1 per region in a reader's queue would
    // otherwise replace a stale sample by the next before the node sees it.
    ASSERT_TRUE(bus_.WaitUntilIdle());
    node_->Process();
  }

  // Sends `query` while the node answers it (the client blocks until the reply arrives).
  std::optional<grid_server::GridReply> Query(grid_node::GridQueryClient& client,
                                              const grid_server::GridQuery& query) {
    auto reply = std::async(std::launch::async, [&] { return client.Query(query, 10s); });
    do {
      node_->WaitForWork(10s);  // returns as soon as the request is queued
      node_->Process();
      EXPECT_TRUE(bus_.WaitUntilIdle());  // the reply is delivered
    } while (reply.wait_for(1s) != std::future_status::ready);
    return reply.get();
  }

  std::optional<grid_server::GridReply> Query(grid_node::GridQueryClient& client, Level level,
                                              double min_x, double min_y, double max_x,
                                              double max_y) {
    return Query(client, grid_server::BoxQuery(level, min_x, min_y, max_x, max_y));
  }

  transport::InProcessBus bus_;
  grid::GridServiceOptions options_;
  service::ServiceStatus status_;
  std::unique_ptr<grid_node::GridNode> node_;
  uint64_t seq_ = 0;
};

TEST_F(GridNodeInProcessTest, LateClientHoldsTheNodesGridAndQueriesMatchTheLibrary) {
  transport::Publisher<msg::blocks::VoxelColumns> columns(bus_, transport::topics::kVoxelColumns);
  Publish(columns, testing::Region(0, 0, 0, 10));
  Publish(columns, testing::Region(0, 0, 1, 11));
  Publish(columns, testing::Region(1, 0, 0, 12));
  Publish(columns, testing::Region(0, 1, 0, 13));
  Publish(columns, testing::Region(1, 1, 0, 20, 1));
  Publish(columns, testing::Region(0, 0, 0, 30, 2));
  Publish(columns, testing::Region(1, 1, 0, 15, 5));  // older than version 20: ignored
  map_types::VoxelColumns bad = testing::Region(-1, 0, 0, 40);
  bad.column_start.pop_back();  // malformed
  Publish(columns, bad);
  EXPECT_EQ(node_->columns_applied(), 6u);

  // A client that joins now gets every tile at its latest version.
  grid_node::GridClient client(bus_, testing::GridOptions());
  ASSERT_TRUE(bus_.WaitUntilIdle());
  const std::vector<grid::TileRaster> held = grid_server::ExportTiles(client.grid());
  ASSERT_EQ(held.size(), 9u);  // 2 x 2 regions of 96 cells = 3 x 3 tiles of 64
  testing::ExpectSameTiles(grid_server::ExportTiles(node_->core().grid()), held);
  EXPECT_EQ(client.stats().invalid, 0u);
  // The bump of the newest (0, 0, 0) is in, the stale (1, 1, 0) is not.
  const int gx = 40, gy = 50;
  const double res = testing::kGridTestResolution;
  grid_node::GridQueryClient queries(bus_, "grid-node-inprocess-test");
  const auto cell = Query(queries, Level::kFine, gx * res + 0.001, gy * res + 0.001,
                          (gx + 1) * res - 0.001, (gy + 1) * res - 0.001);
  ASSERT_TRUE(cell);
  ASSERT_EQ(cell->heights.size(), 1u);
  EXPECT_TRUE(testing::SameFloat(
      cell->heights[0],
      static_cast<float>(
          (std::lround(3 * std::sin(gx * 0.05) + 2 * std::cos(gy * 0.07)) + 2 + 0.5) * res)));

  for (Level level : {Level::kFine, Level::kCoarse}) {
    const grid_server::GridQuery q = grid_server::BoxQuery(level, 0.3, 0.2, 2.1, 1.7);
    const auto reply = Query(queries, q);
    ASSERT_TRUE(reply);
    ASSERT_EQ(reply->status, QueryStatus::kOk) << reply->message;
    EXPECT_EQ(reply->client_id, "grid-node-inprocess-test");
    testing::ExpectSameReply(*reply, grid_server::ExtractReply(client.grid(), q));
  }
  const auto empty = Query(queries, Level::kFine, 50, 50, 51, 51);
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->status, QueryStatus::kEmpty);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double bad_boxes[][4] = {{nan, 0, 1, 1},
                                 {1, 1, 0, 0},
                                 {0, 0, 0, 1},
                                 {-1e6, -1e6, 1e6, 1e6},
                                 {0, 0, std::numeric_limits<double>::infinity(), 1}};
  for (const auto& b : bad_boxes) {
    const auto r = Query(queries, Level::kCoarse, b[0], b[1], b[2], b[3]);
    ASSERT_TRUE(r) << "no reply";
    EXPECT_EQ(r->status, QueryStatus::kInvalid);
    EXPECT_FALSE(r->message.empty());
  }
  EXPECT_EQ(node_->queries_answered(), 9u);  // the cell, fine, coarse, empty and five invalid
}

// The previous run published two changes of the region after its last snapshot and aborted;
// the restarted node restores that snapshot and applies one newer change. Before tile versions
// continued above the previous run's, the client kept the previous run's last tile (its
// version was higher) and its map differed from the node's.
TEST_F(GridNodeInProcessTest,
       ARestartedNodesTilesReplaceThoseItsPreviousRunPublishedAfterItsSnapshot) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / "grid_node_inprocess_restart";
  std::filesystem::remove_all(dir);
  options_.mutable_snapshot()->set_directory(dir.string());
  options_.mutable_snapshot()->set_period_s(0);
  node_ = std::make_unique<grid_node::GridNode>(bus_, options_, status_);
  grid_node::GridClient client(bus_, testing::GridOptions());
  {
    transport::Publisher<msg::blocks::VoxelColumns> columns(bus_, transport::topics::kVoxelColumns);
    Publish(columns, testing::Region(0, 0, 0, 10));
    node_->core().WriteSnapshot();
    Publish(columns, testing::Region(0, 0, 0, 11, 1));
    Publish(columns, testing::Region(0, 0, 0, 12, 2));
  }
  ASSERT_TRUE(bus_.WaitUntilIdle());
  testing::ExpectSameTiles(grid_server::ExportTiles(node_->core().grid()),
                           grid_server::ExportTiles(client.grid()));
  node_.reset();  // no shutdown snapshot: as an abort

  node_ = std::make_unique<grid_node::GridNode>(bus_, options_, status_);
  transport::Publisher<msg::blocks::VoxelColumns> columns(bus_, transport::topics::kVoxelColumns);
  Publish(columns, testing::Region(0, 0, 0, 13, 3));
  ASSERT_TRUE(bus_.WaitUntilIdle());
  EXPECT_EQ(client.stats().invalid, 0u);
  testing::ExpectSameTiles(grid_server::ExportTiles(node_->core().grid()),
                           grid_server::ExportTiles(client.grid()));
  std::filesystem::remove_all(dir);
}

TEST_F(GridNodeInProcessTest, ClientIgnoresOutOfOrderDuplicatedAndMalformedTiles) {
  node_.reset();  // the test is the only tile writer
  transport::Publisher<msg::grid::GridTile> tiles(bus_, transport::topics::kGridTiles);
  grid_node::GridClient client(bus_, testing::GridOptions());
  auto send = [&](const grid::TileRaster& t) {
    msg::grid::GridTile m;
    grid_node::ToMessage(t, 0, seq_++, &m);
    tiles.Write(m);
    ASSERT_TRUE(bus_.WaitUntilIdle());
  };
  send(testing::Tile(2, -1, 5, 0.5f));
  send(testing::Tile(2, -1, 3, 0.3f));  // older: ignored
  send(testing::Tile(2, -1, 5, 0.5f));  // duplicate: ignored
  grid::TileRaster bad = testing::Tile(0, 0, 1, 0.1f);
  bad.heights.resize(10);  // malformed
  send(bad);
  const grid_node::GridClientStats s = client.stats();
  EXPECT_EQ(s.received, 4u);
  EXPECT_EQ(s.applied, 1u);
  EXPECT_EQ(s.stale, 1u);
  EXPECT_EQ(s.duplicate, 1u);
  EXPECT_EQ(s.invalid, 1u);
  std::vector<grid::TileRaster> held = grid_server::ExportTiles(client.grid());
  ASSERT_EQ(held.size(), 1u);
  EXPECT_EQ(held[0].version, 5u);
  EXPECT_FLOAT_EQ(held[0].heights[0], 0.5f);
  send(testing::Tile(2, -1, 7, 0.7f));  // newer: applied
  EXPECT_EQ(client.stats().applied, 2u);
  EXPECT_FLOAT_EQ(grid_server::ExportTiles(client.grid())[0].heights[0], 0.7f);
}

}  // namespace
}  // namespace terrain
