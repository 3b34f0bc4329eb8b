// Replay is deterministic for the map: a live run of the mapping pipeline
// (terrain-ingest on a simulator dataset, terrain-pose-bridge, terrain-octree,
// terrain-classifier, terrain-grid, all separate processes over DDS) is recorded by
// terrain-recorder; its frames and poses are replayed into fresh octree, classifier and grid
// processes, twice. The maps are compared by content digest (`terrain digest`: every voxel
// with its statistics and label, the ground plane, every grid cell): both replays must equal
// the live run bit for bit.
#include <gtest/gtest.h>

#include <csignal>
#include <iostream>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "pipeline_harness.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"
#include "terrain_idl/terrain_system.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kFrames = 30;

std::string Dir() { return ::testing::TempDir() + "/pipeline_replay_test"; }
using pipeline_harness::Bin;
using pipeline_harness::Stages;

class PipelineReplayTest : public pipeline_harness::PipelineTest {
 protected:
  static void SetUpTestSuite() { pipeline_harness::MakeDatasetAndModel(Dir(), kFrames); }
};

TEST_F(PipelineReplayTest, ReplayedRecordingBuildsTheLiveRunsMapBitForBit) {
  if (HasFatalFailure()) return;
  const std::string domain = std::to_string(testing::TestDomain());
  const std::string recording = Dir() + "/live.mcap";
  nlohmann::json live_digest;
  {
    Stages live(Dir() + "/live", Dir() + "/model", "sensor_stream_reliable");
    // The bridge starts with the stages: its poses reach the octree before the pairing
    // timeout even when discovery is slow on a loaded machine.
    testing::ChildProcess bridge({Bin("terrain-pose-bridge"), "--domain", domain, "--groundtruth",
                                  Dir() + "/dataset", "--qos-profile", "sensor_stream_reliable"});
    ASSERT_TRUE(live.WaitReady()) << live.Errors();
    testing::ChildProcess recorder({Bin("terrain-recorder"), "record", "--domain", domain, "--out", recording,
                                    "--qos-map", "sensor_stream=sensor_stream_reliable"});
    ASSERT_TRUE(recorder.WaitForOutput("RECORDING", 30s)) << recorder.ErrorOutput();
    // Frames at 4x the recorded 2 frames/s, reliably, once octree, bridge and recorder listen.
    testing::ChildProcess ingest({Bin("terrain-ingest"), "--domain", domain, "--dataset", Dir() + "/dataset",
                                  "--rate", "4", "--qos-profile", "sensor_stream_reliable", "--min-subscribers",
                                  "3"});
    ASSERT_EQ(ingest.Wait(180s), 0) << ingest.ErrorOutput();
    ASSERT_TRUE(live.WaitSettled(*counters_, kFrames, 4s)) << live.Errors();
    EXPECT_EQ(counters_->Get("terrain-octree", "frames_dropped_buffer_full"), 0u);
    // The classifier's labels came back into the voxels (the digest covers them).
    EXPECT_GT(counters_->Get("terrain-octree", "labels_applied"), 0u);
    live.Stop();
    bridge.Signal(SIGTERM);
    EXPECT_EQ(bridge.Wait(30s), 0) << bridge.ErrorOutput();
    recorder.Signal(SIGTERM);
    ASSERT_EQ(recorder.Wait(60s), 0) << recorder.ErrorOutput();
    EXPECT_NE(recorder.Output().find("lost 0"), std::string::npos) << recorder.Output();
    live_digest = live.Digest();
  }
  ASSERT_TRUE(live_digest.is_object());
  ASSERT_TRUE(live_digest.contains("octree") && live_digest.contains("grid")) << live_digest.dump();
  EXPECT_GT(live_digest["grid"]["known_cells"].get<uint64_t>(), 10000u) << live_digest.dump();
  std::cout << "live run: " << live_digest.dump() << std::endl;

  for (int run = 1; run <= 2; ++run) {
    SCOPED_TRACE("replay " + std::to_string(run));
    counters_->Clear();
    Stages replay(Dir() + "/replay" + std::to_string(run), Dir() + "/model", "sensor_stream_reliable");
    ASSERT_TRUE(replay.WaitReady()) << replay.Errors();
    // Only the inputs: frames and poses, reliably, at twice the recorded speed.
    testing::ChildProcess player({Bin("terrain-recorder"), "replay", recording, "--domain", domain, "--topics",
                                  "terrain/frames,terrain/camera_pose", "--qos-map",
                                  "sensor_stream=sensor_stream_reliable", "--rate", "2", "--wait", "10",
                                  "--wait-subscribers", "1"});
    ASSERT_EQ(player.Wait(180s), 0) << player.ErrorOutput();
    ASSERT_TRUE(replay.WaitSettled(*counters_, kFrames, 4s)) << replay.Errors();
    replay.Stop();
    const nlohmann::json digest = replay.Digest();
    ASSERT_TRUE(digest.is_object());
    EXPECT_EQ(digest["octree"]["digest"], live_digest["octree"]["digest"]);
    EXPECT_EQ(digest["octree"]["leaves"], live_digest["octree"]["leaves"]);
    EXPECT_EQ(digest["grid"]["digest"], live_digest["grid"]["digest"]);
    EXPECT_EQ(digest["grid"]["known_cells"], live_digest["grid"]["known_cells"]);
  }
}

}  // namespace
}  // namespace terrain
