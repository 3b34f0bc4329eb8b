// Fault injection: the mapping pipeline and the planner run as separate processes
// over DDS (terrain-ingest on a simulator dataset, terrain-pose-bridge, terrain-octree,
// terrain-classifier, terrain-grid, terrain-planner). Every service is SIGKILLed in turn while
// the frames stream or the plan is computed, and started again with the same command line (as
// terrain-launch does); in a second faulty run, several at once (octree, classifier and grid
// together; pose bridge and ingest together; planner and grid together mid-plan). The final map (content digests of every voxel with its statistics and
// label, the ground plane and every grid cell) and the plan must equal an undisturbed run's:
// nothing lost, nothing integrated twice.
//
// What makes it hold: reliable transient-local topics (block features / labels, voxel columns,
// grid tiles, poses, plan requests), the frames on sensor_stream_durable (the ingest's writer
// keeps the last 64), octree snapshots every 5 frames with the newest integrated frame stamp
// (a restarted octree refuses frames not newer than its map), map versions that continue above
// the dead predecessor's, and the planner answering transient-local requests it has no result
// for.
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>

#include "pipeline_harness.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using pipeline_harness::Bin;
using pipeline_harness::Domain;
using pipeline_harness::Stages;

constexpr int kFrames = 48;

std::string Dir() { return ::testing::TempDir() + "/fault_injection_test"; }

struct RunResult {
  nlohmann::json digest;
  nlohmann::json plan;
  int faults = 0;
  uint64_t frames_not_newer = 0;  // refused duplicates after restarts
};

class FaultInjectionTest : public pipeline_harness::PipelineTest {
 protected:
  static void SetUpTestSuite() {
    pipeline_harness::MakeDatasetAndModel(Dir(), kFrames);
    if (::testing::Test::HasFatalFailure()) return;
    // The deployed octree options, with frames waiting up to 15 s for their pose: while the
    // pose bridge restarts, the frames it has not answered yet must not be dropped as unpaired.
    std::ifstream in(testing::SourceDir() + "/deploy/config/octree.pbtxt");
    std::string config((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string from = "pair_timeout_s: 2.0";
    const auto at = config.find(from);
    ASSERT_NE(at, std::string::npos) << "deploy/config/octree.pbtxt has no '" << from << "'";
    config.replace(at, from.size(), "pair_timeout_s: 15.0");
    std::ofstream(Dir() + "/octree.pbtxt") << config;
    // Start and goal of the planning task the simulator wrote with the dataset.
    std::ifstream task_file(Dir() + "/dataset/gt/grid.json");
    nlohmann::json task;
    task_file >> task;
    auto pose = [&](const char* key) {
      const auto& p = task.at(key);
      return std::to_string(p[0].get<double>()) + "," + std::to_string(p[1].get<double>()) + "," +
             std::to_string(p[2].get<double>());
    };
    start_ = pose("start");
    goal_ = pose("goal");
  }

  // Waits until the octree's map holds at least `n` frames (map_frames: a restarted octree
  // counts the frames of its restored snapshot too; frames_integrated counts this process's).
  bool WaitFrames(uint64_t n) {
    const auto deadline = std::chrono::steady_clock::now() + 120s;
    while (counters_->Get("terrain-octree", "map_frames") < n) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(50ms);
    }
    return true;
  }

  static void Kill(testing::ChildProcess& p, const std::string& name, int* faults) {
    p.Signal(SIGKILL);
    EXPECT_EQ(p.Wait(10s), 128 + SIGKILL) << name;
    ++*faults;
    std::cout << "fault " << *faults << ": SIGKILL " << name << std::endl;
  }

  enum class Faults { kNone, kOneByOne, kTogether };

  RunResult Run(const std::string& name, Faults faults) {
    const bool inject = faults != Faults::kNone;
    RunResult result;
    const std::string dir = Dir() + "/" + name;
    counters_->Clear();
    Stages stages(dir, Dir() + "/model", "sensor_stream_durable", {"--snapshot-every-frames", "5"},
                  Dir() + "/octree.pbtxt");
    const std::vector<std::string> bridge_argv = {Bin("terrain-pose-bridge"), "--domain", Domain(), "--groundtruth",
                                                  Dir() + "/dataset", "--qos-profile", "sensor_stream_durable"};
    const std::vector<std::string> ingest_argv = {Bin("terrain-ingest"), "--domain", Domain(), "--dataset",
                                                  Dir() + "/dataset", "--rate", "2", "--qos-profile",
                                                  "sensor_stream_durable", "--min-subscribers", "2"};
    auto bridge = std::make_unique<testing::ChildProcess>(bridge_argv);
    EXPECT_TRUE(stages.WaitReady()) << stages.Errors();
    auto ingest = std::make_unique<testing::ChildProcess>(ingest_argv);
    if (faults == Faults::kTogether) {
      // The whole mapping chain at once: restarted, each restores its snapshot (octree, grid)
      // or gets the transient-local state of the others (classifier).
      EXPECT_TRUE(WaitFrames(14)) << stages.Errors();
      for (const char* stage : {"octree", "classifier", "grid"}) {
        Kill(stages.process(stage), std::string("terrain-") + stage, &result.faults);
      }
      for (const char* stage : {"octree", "classifier", "grid"}) stages.Start(stage);
      EXPECT_TRUE(WaitFrames(30)) << stages.Errors();
      // Both sources at once: the restarted ingest sends from frame 0 again and the restarted
      // bridge answers those frames' poses.
      Kill(*bridge, "terrain-pose-bridge", &result.faults);
      Kill(*ingest, "terrain-ingest", &result.faults);
      bridge = std::make_unique<testing::ChildProcess>(bridge_argv);
      ingest = std::make_unique<testing::ChildProcess>(ingest_argv);
    }
    if (faults == Faults::kOneByOne) {
      // Octree mid-stream: restored from its last snapshot (at most 5 frames old), it gets the
      // frames since from the ingest's durable history.
      EXPECT_TRUE(WaitFrames(10)) << stages.Errors();
      Kill(stages.process("octree"), "terrain-octree", &result.faults);
      stages.Start("octree");
      EXPECT_TRUE(WaitFrames(18)) << stages.Errors();
      Kill(stages.process("classifier"), "terrain-classifier", &result.faults);
      stages.Start("classifier");
      EXPECT_TRUE(WaitFrames(24)) << stages.Errors();
      Kill(stages.process("grid"), "terrain-grid", &result.faults);
      stages.Start("grid");
      EXPECT_TRUE(WaitFrames(30)) << stages.Errors();
      Kill(*bridge, "terrain-pose-bridge", &result.faults);
      bridge = std::make_unique<testing::ChildProcess>(bridge_argv);
      EXPECT_TRUE(WaitFrames(36)) << stages.Errors();
      // The ingest starts the dataset again from frame 0: the octree refuses what it holds.
      Kill(*ingest, "terrain-ingest", &result.faults);
      ingest = std::make_unique<testing::ChildProcess>(ingest_argv);
    }
    EXPECT_EQ(ingest->Wait(240s), 0) << ingest->ErrorOutput();
    EXPECT_TRUE(stages.WaitSettled(*counters_, kFrames, 5s)) << stages.Errors();
    result.frames_not_newer = counters_->Get("terrain-octree", "frames_not_newer");
    EXPECT_EQ(counters_->Get("terrain-octree", "frames_dropped_buffer_full"), 0u);
    EXPECT_EQ(counters_->Get("terrain-octree", "frames_unpaired"), 0u);

    // A plan on the settled map; with faults the planner is killed while it plans.
    const std::vector<std::string> planner_argv = {Bin("terrain-planner"), "--domain", Domain()};
    auto planner = std::make_unique<testing::ChildProcess>(planner_argv);
    EXPECT_TRUE(planner->WaitForErrorOutput("ready (replica", 60s)) << planner->ErrorOutput();
    std::this_thread::sleep_for(1500ms);  // every tile arrived
    testing::ChildProcess request({Bin("terrain"), "request", "--domain", Domain(), "--id", "fault", "--start",
                                   start_, "--goal", goal_, "--out", dir + "/plan.json"});
    if (inject) {
      EXPECT_TRUE(planner->WaitForErrorOutput("request fault: (", 60s)) << planner->ErrorOutput();
      Kill(*planner, "terrain-planner", &result.faults);
      if (faults == Faults::kTogether) {
        // The map server dies with the planner: the new planner waits for the whole map the
        // restarted grid announces before it plans the pending request.
        Kill(stages.process("grid"), "terrain-grid", &result.faults);
        stages.Start("grid");
      }
      planner = std::make_unique<testing::ChildProcess>(planner_argv);
    }
    const int code = request.Wait(240s);
    EXPECT_TRUE(code == 0 || code == 3) << "terrain request exited " << code << "\n" << request.ErrorOutput()
                                        << planner->ErrorOutput();
    std::ifstream plan_file(dir + "/plan.json");
    if (plan_file) plan_file >> result.plan;

    stages.Stop();
    bridge->Signal(SIGTERM);
    EXPECT_EQ(bridge->Wait(30s), 0) << bridge->ErrorOutput();
    result.digest = stages.Digest();
    std::cout << name << ": " << result.digest.dump() << ", plan " << result.plan.value("status", "none") << " "
              << result.plan.value("length_m", 0.0) << " m" << std::endl;
    return result;
  }

  // The faulty run's map and plan equal the undisturbed run's, with `faults` faults injected.
  static void ExpectUndisturbed(const RunResult& faulty, const RunResult& calm, int faults);

  static std::string start_, goal_;  // "x,y,yaw" of the dataset's planning task
};
std::string FaultInjectionTest::start_;
std::string FaultInjectionTest::goal_;

TEST_F(FaultInjectionTest, EveryServiceKilledAndRestartedGivesTheUndisturbedMapAndPlan) {
  if (HasFatalFailure()) return;
  const RunResult calm = Run("undisturbed", Faults::kNone);
  ASSERT_TRUE(calm.digest.is_object() && calm.digest.contains("octree") && calm.digest.contains("grid"));
  EXPECT_GT(calm.digest["grid"]["known_cells"].get<uint64_t>(), 10000u);
  ASSERT_TRUE(calm.plan.is_object());
  EXPECT_EQ(calm.plan["status"], "ok") << calm.plan.dump();

  for (const Faults mode : {Faults::kOneByOne, Faults::kTogether}) {
    const bool together = mode == Faults::kTogether;
    SCOPED_TRACE(together ? "several services killed at once" : "services killed one by one");
    const RunResult faulty = Run(together ? "faults_together" : "faults", mode);
    ExpectUndisturbed(faulty, calm, together ? 7 : 6);
  }
}

void FaultInjectionTest::ExpectUndisturbed(const RunResult& faulty, const RunResult& calm, int faults) {
  EXPECT_EQ(faulty.faults, faults);
  EXPECT_GT(faulty.frames_not_newer, 0u) << "the restarted ingest re-sent frames the map held";
  ASSERT_TRUE(faulty.digest.is_object() && faulty.digest.contains("octree"));
  // Nothing lost, nothing twice: the same voxels, statistics, labels, ground plane and cells.
  EXPECT_EQ(faulty.digest["octree"]["leaves"], calm.digest["octree"]["leaves"]);
  EXPECT_EQ(faulty.digest["octree"]["digest"], calm.digest["octree"]["digest"]);
  EXPECT_EQ(faulty.digest["grid"]["known_cells"], calm.digest["grid"]["known_cells"]);
  EXPECT_EQ(faulty.digest["grid"]["digest"], calm.digest["grid"]["digest"]);
  ASSERT_TRUE(faulty.plan.is_object());
  EXPECT_EQ(faulty.plan["status"], calm.plan["status"]);
  EXPECT_EQ(faulty.plan["path"], calm.plan["path"]);
  EXPECT_EQ(faulty.plan["length_m"], calm.plan["length_m"]);
  std::cout << "faults injected: " << faulty.faults << "; octree leaves "
            << faulty.digest["octree"]["leaves"] << " and grid cells " << faulty.digest["grid"]["known_cells"]
            << " equal to the undisturbed run (digests equal: "
            << (faulty.digest["octree"]["digest"] == calm.digest["octree"]["digest"] &&
                faulty.digest["grid"]["digest"] == calm.digest["grid"]["digest"])
            << "); frames refused as already integrated: " << faulty.frames_not_newer << std::endl;
}

}  // namespace
}  // namespace terrain
