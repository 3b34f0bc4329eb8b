// A world that moves, end to end over DDS: the six services as separate processes
// (terrain-ingest on a simulator walk, terrain-pose-bridge, terrain-octree with the deployed
// options and free space by projection on, terrain-classifier, terrain-grid, terrain-planner) and
// `terrain request` as the client. Scene `passage`: a wall whose only gap (0.8 m) lies between
// start and goal; three people stand side by side in the 1.2 m gap for the first half of the
// walk, then walk on through it and leave (`terrain sim --blocker-until`).
//  1. The first half of the walk is streamed (the people stand in the gap in every frame). A
//     request from start to goal with --replan path is answered "no path" (revision 0).
//  2. The second half is streamed: the camera sees the empty gap again, the octree frees the
//     people's voxels, terrain-grid lowers the cells, and the planner, watching the tiles,
//     plans again by itself: a full plan through the gap (revision >= 1), which the independent
//     plan checker accepts on the final grid.
//  3. The ghosts are gone from the final grid: of the cells the people stood on (but those within
//     0.15 m of the wall, which the projection test cannot clear), at most 3 % stand more than
//     5 cm above the true ground (1.8 % measured).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <fstream>
#include <iterator>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "pipeline_harness.h"
#include "terrain/raster/raster.h"
#include "terrain_idl/terrain_plan.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using pipeline_harness::Bin;
using pipeline_harness::Domain;
using pipeline_harness::RunTool;

constexpr int kFrames = 134;       // the passage walk's length (frames every 0.25 m)
constexpr int kFirstHalf = 64;     // frames 0..63: the people stand in the gap throughout
constexpr double kStandUntil = 0.55;  // of the walk: the people leave after frame ~70

std::string Dir() { return ::testing::TempDir() + "/moving_world_test"; }

class MovingWorldTest : public pipeline_harness::PipelineTest {
 protected:
  static void SetUpTestSuite() {
    std::filesystem::remove_all(Dir());
    std::filesystem::create_directories(Dir());
    RunTool({Bin("terrain"), "sim", "--scene", "passage", "--seed", "3", "--blocker-until",
             std::to_string(kStandUntil), "--out", Dir() + "/dataset"});
    // A model of the scene's own classes (pavement, wall) from its offline map.
    RunTool({Bin("terrain"), "map", "--dataset", Dir() + "/dataset", "--out", Dir() + "/training_map"});
    RunTool({Bin("terrain"), "train", "--maps", Dir() + "/training_map", "--out", Dir() + "/model", "--trees",
             "20", "--seed", "3", "--progress-period", "0"});
  }
};

// Cells this close to static structure (the wall's ends) are not scored for ghosts: a voxel a
// few centimetres in front of a surface lies within the projection test's margin of it, so
// free space by projection cannot clear it (services/octree/README.md, "Free space") [m].
constexpr double kWallDistance = 0.15;

// Whether a truth cell within kWallDistance of `t` stands more than 10 cm above it.
bool NextToStaticStructure(const raster::RasterGrid& truth, const raster::Cell& t) {
  const int r = static_cast<int>(std::ceil(kWallDistance / truth.resolution));
  for (int dr = -r; dr <= r; ++dr) {
    for (int dc = -r; dc <= r; ++dc) {
      const raster::Cell n{t.row + dr, t.col + dc};
      if (truth.Contains(n) && truth.HeightAt(n) > truth.HeightAt(t) + 0.1f) return true;
    }
  }
  return false;
}

std::string Pose(const raster::Pose2D& p) {
  return std::to_string(p.x) + "," + std::to_string(p.y) + "," + std::to_string(p.yaw);
}

TEST_F(MovingWorldTest, APlanBlockedByAPersonGoesThroughOnceTheGapIsSeenEmpty) {
  const raster::RasterGrid truth = raster::ReadRaster(Dir() + "/dataset/gt");
  ASSERT_TRUE(truth.start && truth.goal);
  std::ifstream objects_file(Dir() + "/dataset/gt/moving_objects.json");
  const nlohmann::json objects = nlohmann::json::parse(objects_file);
  ASSERT_GE(objects.size(), 2u);  // side by side across the 1.2 m gap
  // Where each person stood: the middle of their crossing (x, y, footprint radius) [m].
  std::vector<std::array<double, 3>> stood;
  for (const auto& o : objects) {
    stood.push_back({0.5 * (o["from"][0].get<double>() + o["to"][0].get<double>()),
                     0.5 * (o["from"][1].get<double>() + o["to"][1].get<double>()),
                     o["footprint_radius_m"].get<double>()});
  }
  const double gap_x = stood.front()[0];

  // Every answer to our request, in arrival order.
  std::mutex mutex;
  std::vector<msg::plan::PlanResult> answers;
  transport::Subscriber<msg::plan::PlanResult> results(
      *participant_, transport::topics::kPlanResult, [&](const msg::plan::PlanResult& r, const transport::SampleMeta&) {
        if (r.request_id().to_string() != "passage") return;
        std::lock_guard<std::mutex> lock(mutex);
        answers.push_back(r);
      });
  const auto answer_count = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return answers.size();
  };

  // The deployed octree options, free space by projection on as shipped.
  const std::string deployed_config = testing::SourceDir() + "/deploy/config/octree.pbtxt";
  {
    std::ifstream deployed(deployed_config);
    const std::string config((std::istreambuf_iterator<char>(deployed)), std::istreambuf_iterator<char>());
    ASSERT_NE(config.find("mode: PROJECTION"), std::string::npos)
        << "deploy/config/octree.pbtxt does not turn free space by projection on";
  }
  const std::string run = Dir() + "/run";
  pipeline_harness::Stages stages(run, Dir() + "/model", "sensor_stream_reliable", {}, deployed_config,
                                  {"--export", run + "/grid_export"});
  ASSERT_TRUE(stages.WaitReady()) << stages.Errors();
  // The frames reliable for the pose bridge too, as ingest writes them: with its best-effort
  // default a loaded machine lost frame 0 to it, so frame 0 never got a pose (63 of 64 frames).
  testing::ChildProcess bridge({Bin("terrain-pose-bridge"), "--domain", Domain(), "--groundtruth",
                                Dir() + "/dataset", "--qos-profile", "sensor_stream_reliable"});
  const std::vector<std::string> ingest = {Bin("terrain-ingest"), "--domain", Domain(), "--dataset",
                                           Dir() + "/dataset", "--rate", "3", "--qos-profile",
                                           "sensor_stream_reliable", "--min-subscribers", "2"};

  // 1. The first half: the people in the gap.
  {
    std::vector<std::string> argv = ingest;
    argv.insert(argv.end(), {"--max-frames", std::to_string(kFirstHalf)});
    testing::ChildProcess first(argv);
    ASSERT_EQ(first.Wait(240s), 0) << first.ErrorOutput();
  }
  ASSERT_TRUE(stages.WaitSettled(*counters_, kFirstHalf, 3s)) << stages.Errors();
  testing::ChildProcess planner({Bin("terrain-planner"), "--domain", Domain()});
  ASSERT_TRUE(planner.WaitForErrorOutput("ready (replica", 60s)) << planner.ErrorOutput();
  testing::ChildProcess request({Bin("terrain"), "request", "--domain", Domain(), "--id", "passage", "--start",
                                 Pose(*truth.start), "--goal", Pose(*truth.goal), "--replan", "path",
                                 "--wait-for-ok", "--timeout", "300", "--out", run + "/plan.json"});
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (answer_count() == 0 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(50ms);
  ASSERT_GT(answer_count(), 0u) << planner.ErrorOutput() << request.ErrorOutput();
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(answers.front().revision(), 0u);
    EXPECT_EQ(answers.front().status(), msg::plan::PLAN_NO_PATH)
        << "the people in the gap should block the only way: " << answers.front().message();
  }

  // 2. The second half: the gap seen empty; the planner answers again by itself.
  {
    std::vector<std::string> argv = ingest;
    argv.insert(argv.end(), {"--first-frame", std::to_string(kFirstHalf)});
    testing::ChildProcess second(argv);
    ASSERT_EQ(second.Wait(240s), 0) << second.ErrorOutput();
  }
  ASSERT_EQ(request.Wait(240s), 0) << request.ErrorOutput() << planner.ErrorOutput();
  {
    std::lock_guard<std::mutex> lock(mutex);
    ASSERT_FALSE(answers.empty());
    const msg::plan::PlanResult& last = answers.back();
    EXPECT_GE(last.revision(), 1u);
    ASSERT_EQ(last.status(), msg::plan::PLAN_OK) << last.message();
    EXPECT_FALSE(last.states().empty());  // a full plan
    bool through_gap = false;
    for (const auto& p : last.coarse_path()) through_gap = through_gap || std::abs(p.x() - gap_x) < 0.1;
    EXPECT_TRUE(through_gap);
    std::cout << "[ figures ] " << answers.size() << " answers; first " << answers.front().message()
              << "; last revision " << last.revision() << ": ok, " << last.statistics().length_m() << " m"
              << std::endl;
  }
  ASSERT_TRUE(stages.WaitSettled(*counters_, kFrames, 3s)) << stages.Errors();
  const uint64_t freed = counters_->Get("terrain-octree", "voxels_freed");
  EXPECT_GT(freed, 0u);
  planner.Signal(SIGTERM);
  EXPECT_EQ(planner.Wait(60s), 0) << planner.ErrorOutput();
  stages.Stop();
  bridge.Signal(SIGTERM);
  EXPECT_EQ(bridge.Wait(30s), 0) << bridge.ErrorOutput();

  // The plan passes the independent checker on the final grid.
  std::string out, err;
  EXPECT_EQ(testing::RunCommand({Bin("terrain-plan-check"), "--grid", run + "/grid_export", "--plan",
                                 run + "/plan.json"},
                                &out, &err),
            0)
      << out << err;

  // 3. No ghost where the people stood.
  const raster::RasterGrid grid = raster::ReadRaster(run + "/grid_export");
  size_t known = 0, ghosts = 0, next_to_wall = 0;
  for (int row = 0; row < grid.height; ++row) {
    for (int col = 0; col < grid.width; ++col) {
      const double x = grid.CentreX(col), y = grid.CentreY(row);
      bool under_a_person = false;
      for (const auto& p : stood) under_a_person = under_a_person || std::hypot(x - p[0], y - p[1]) <= p[2];
      if (!under_a_person) continue;
      const float h = grid.HeightAt({row, col});
      const raster::Cell t = truth.CellAt(x, y);
      if (std::isnan(h) || !truth.Contains(t) || std::isnan(truth.HeightAt(t))) continue;
      if (NextToStaticStructure(truth, t)) {
        ++next_to_wall;
        continue;
      }
      ++known;
      if (h > truth.HeightAt(t) + 0.05f) ++ghosts;
    }
  }
  ASSERT_GT(known, 100u);
  // 1.8 % measured (the bottom of the legs of the person next to the lower wall end, seen through
  // from one lane only); octree_ghosts_test's people crossing open ground leave 0 %.
  EXPECT_LE(static_cast<double>(ghosts), 0.03 * static_cast<double>(known)) << ghosts << " of " << known;
  std::cout << "[ figures ] cells the people stood on, known and not within " << kWallDistance
            << " m of the wall: " << known << ", ghosts (> 5 cm above the truth) " << ghosts << " ("
            << 100.0 * static_cast<double>(ghosts) / static_cast<double>(known) << " %); " << next_to_wall
            << " cells next to the wall not counted; voxels freed " << freed << std::endl;
}

}  // namespace
}  // namespace terrain
