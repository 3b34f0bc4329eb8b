// terrain_latency: the pipeline's latency trace (PipelineLatency) on scripted samples, and
// LatencyProbe reading real wire samples from an InProcessBus.
#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <string>

#include "terrain/latency/latency_probe.h"
#include "terrain/latency/pipeline_latency.h"
#include "terrain/transport/in_process_bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace latency {
namespace {

constexpr int64_t kMs = 1000000;  // [ns]
constexpr int64_t kStart = 1000 * kMs;
const RegionId kRegion{1, 2, 0};
const CellBox kRegionCells{0, 12, 0, 12};
const CellBox kTileInside{0, 64, 0, 64};
const CellBox kTileElsewhere{64, 128, 0, 64};

TEST(PipelineLatency, FollowsOneFrameThroughEveryStage) {
  PipelineLatency trace(kStart);
  const int64_t stamp = kStart + 10 * kMs;
  trace.OnColumns(kRegion, kRegionCells, stamp, stamp + 30 * kMs);
  trace.OnFeatures(kRegion, 7, stamp, stamp + 40 * kMs);
  trace.OnTile({0, 0}, kTileInside, stamp, stamp + 45 * kMs);  // geometry first, labels not yet
  trace.OnLabels(kRegion, 7, stamp + 70 * kMs);
  trace.OnTile({1, 0}, kTileElsewhere, stamp, stamp + 80 * kMs);  // does not cover the region
  trace.OnTile({0, 0}, kTileInside, stamp, stamp + 95 * kMs);     // the labelled tile
  const LatencySummary s = trace.Summarise();
  EXPECT_EQ(s[Stage::kFrameToColumns].count, 1u);
  EXPECT_DOUBLE_EQ(s[Stage::kFrameToColumns].p50_ms, 30.0);
  EXPECT_DOUBLE_EQ(s[Stage::kFrameToFeatures].p50_ms, 40.0);
  EXPECT_DOUBLE_EQ(s[Stage::kFeaturesToLabels].p50_ms, 30.0);
  // Two tiles' first arrivals with the frame's stamp; the second arrival of tile (0, 0) is not fresh.
  EXPECT_EQ(s[Stage::kFrameToTile].count, 2u);
  EXPECT_DOUBLE_EQ(s[Stage::kFrameToTile].p50_ms, 45.0);
  EXPECT_DOUBLE_EQ(s[Stage::kFrameToTile].max_ms, 80.0);
  EXPECT_DOUBLE_EQ(s[Stage::kColumnsToTile].p50_ms, 15.0);
  ASSERT_EQ(s[Stage::kFrameToLabelledTile].count, 1u);
  EXPECT_DOUBLE_EQ(s[Stage::kFrameToLabelledTile].p50_ms, 95.0);
  EXPECT_DOUBLE_EQ(s[Stage::kLabelsToLabelledTile].p50_ms, 25.0);
  EXPECT_EQ(s.regions_unanswered, 0u);
}

TEST(PipelineLatency, RepublishedStatesAndOldHistoryDoNotCount) {
  PipelineLatency trace(kStart);
  trace.OnTile({0, 0}, kTileInside, kStart - 5 * kMs, kStart + kMs);  // transient-local history
  trace.OnFeatures(kRegion, 1, kStart - 5 * kMs, kStart + kMs);
  const int64_t stamp = kStart + 10 * kMs;
  trace.OnColumns(kRegion, kRegionCells, stamp, stamp + 20 * kMs);
  trace.OnFeatures(kRegion, 2, stamp, stamp + 20 * kMs);
  trace.OnFeatures(kRegion, 3, stamp, stamp + 500 * kMs);  // a ground-plane change: same stamp
  trace.OnLabels(kRegion, 3, stamp + 600 * kMs);           // answers a state that was not fresh
  trace.OnTile({0, 0}, kTileInside, stamp, stamp + 700 * kMs);
  const LatencySummary s = trace.Summarise();
  EXPECT_EQ(s.tiles_skipped_older, 1u);
  EXPECT_EQ(s[Stage::kFrameToFeatures].count, 1u);
  EXPECT_EQ(s[Stage::kFeaturesToLabels].count, 0u);
  EXPECT_EQ(s[Stage::kFrameToLabelledTile].count, 0u);
  EXPECT_EQ(s.regions_unanswered, 1u);  // version 2 still waits for its labels
}

TEST(PipelineLatency, ANewerStateReplacesTheWaitingOne) {
  PipelineLatency trace(kStart);
  trace.OnColumns(kRegion, kRegionCells, kStart + kMs, kStart + 2 * kMs);
  trace.OnFeatures(kRegion, 1, kStart + 10 * kMs, kStart + 20 * kMs);
  trace.OnFeatures(kRegion, 2, kStart + 50 * kMs, kStart + 60 * kMs);
  trace.OnLabels(kRegion, 1, kStart + 70 * kMs);  // the old state's answer: nobody waits for it
  trace.OnLabels(kRegion, 2, kStart + 90 * kMs);
  trace.OnTile({0, 0}, kTileInside, kStart + 50 * kMs, kStart + 100 * kMs);
  const LatencySummary s = trace.Summarise();
  EXPECT_EQ(s[Stage::kFeaturesToLabels].count, 1u);
  EXPECT_DOUBLE_EQ(s[Stage::kFeaturesToLabels].p50_ms, 30.0);
  ASSERT_EQ(s[Stage::kFrameToLabelledTile].count, 1u);
  EXPECT_DOUBLE_EQ(s[Stage::kFrameToLabelledTile].p50_ms, 50.0);
}

TEST(PipelineLatency, PercentilesAreNearestRank) {
  PipelineLatency trace(kStart);
  for (int i = 1; i <= 100; ++i) {
    const int64_t stamp = kStart + i * 1000 * kMs;
    trace.OnTile({i, 0}, kTileInside, stamp, stamp + i * kMs);
  }
  const StageStats t = trace.Summarise()[Stage::kFrameToTile];
  EXPECT_EQ(t.count, 100u);
  EXPECT_DOUBLE_EQ(t.p50_ms, 50.0);
  EXPECT_DOUBLE_EQ(t.p90_ms, 90.0);
  EXPECT_DOUBLE_EQ(t.p99_ms, 99.0);
  EXPECT_DOUBLE_EQ(t.max_ms, 100.0);
  EXPECT_DOUBLE_EQ(t.mean_ms, 50.5);
  // The window of the last 10 s of receptions: tiles 91..100.
  const StageStats w = trace.Summarise(kStart + 91 * 1000 * kMs)[Stage::kFrameToTile];
  EXPECT_EQ(w.count, 10u);
  EXPECT_DOUBLE_EQ(w.p50_ms, 95.0);
}

TEST(PipelineLatency, RetentionForgetsOldLatencies) {
  PipelineLatency trace(kStart, 5000 * kMs);
  for (int i = 1; i <= 20; ++i) {
    const int64_t stamp = kStart + i * 1000 * kMs;
    trace.OnTile({i, 0}, kTileInside, stamp, stamp + kMs);
  }
  EXPECT_EQ(trace.Summarise()[Stage::kFrameToTile].count, 6u);  // received within 5 s of the newest
  try {
    PipelineLatency bad(kStart, -1);
    FAIL() << "a negative retention was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("retention must be >= 0"), std::string::npos) << e.what();
  }
}

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

TEST(LatencyProbe, ReadsTheStampedWireSamples) {
  transport::InProcessBus bus;
  LatencyProbe probe(bus, ProbeOptions{});
  transport::Publisher<msg::blocks::BlockFeatureBatch> features(bus, transport::topics::kBlockFeatures);
  transport::Publisher<msg::blocks::BlockLabelBatch> labels(bus, transport::topics::kBlockLabels);
  transport::Publisher<msg::blocks::VoxelColumns> columns(bus, transport::topics::kVoxelColumns);
  transport::Publisher<msg::grid::GridTile> tiles(bus, transport::topics::kGridTiles);
  const int64_t stamp = NowNs();
  msg::blocks::VoxelColumns c;
  c.header().stamp_ns(stamp);
  c.region().x(1);
  c.region().y(2);
  c.origin_key_x(100);
  c.origin_key_y(100);
  c.size_x(12);
  c.size_y(12);
  columns.Write(c);
  msg::blocks::BlockFeatureBatch f;
  f.header().stamp_ns(stamp);
  f.region().x(1);
  f.region().y(2);
  f.map_version(9);
  features.Write(f);
  ASSERT_TRUE(bus.WaitUntilIdle());
  msg::blocks::BlockLabelBatch l;
  l.header().stamp_ns(stamp);
  l.region().x(1);
  l.region().y(2);
  l.map_version(9);
  labels.Write(l);
  ASSERT_TRUE(bus.WaitUntilIdle());
  msg::grid::GridTile t;
  t.header().stamp_ns(stamp);
  t.key().x(1);
  t.key().y(1);
  t.resolution(0.015);
  t.origin_x(64 * 0.015);  // cells 64..128: covers the region's 100..112
  t.origin_y(64 * 0.015);
  t.size_x(64);
  t.size_y(64);
  tiles.Write(t);
  ASSERT_TRUE(bus.WaitUntilIdle());
  const LatencySummary s = probe.Summarise();
  for (Stage stage : {Stage::kFrameToFeatures, Stage::kFrameToColumns, Stage::kFeaturesToLabels,
                      Stage::kLabelsToLabelledTile, Stage::kColumnsToTile, Stage::kFrameToTile,
                      Stage::kFrameToLabelledTile}) {
    EXPECT_EQ(s[stage].count, 1u) << StageName(stage);
    EXPECT_GE(s[stage].p50_ms, 0.0) << StageName(stage);
  }
  const std::string json = SummaryJson(s, probe.OctreeCounters(), true);
  EXPECT_NE(json.find("\"tiles\": 1,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"frame_to_labelled_tile\": {\"n\": 1,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"labels_to_labelled_tile\": {\"n\": 1,"), std::string::npos) << json;
}

}  // namespace
}  // namespace latency
}  // namespace terrain
