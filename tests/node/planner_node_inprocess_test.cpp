// planner_node::PlannerNode on a transport::InProcessBus: no network, no domain, no sleeps
// (the node plans on its own worker thread; the test waits for the result sample). On the
// lawn map (tests/support planner_samples.h) with terrain-planner's configuration:
//  - a full plan goes around the lawn, with full robot states and transitions, and the
//    independent plan checker accepts it on the same map; geometry only, A* only, goes
//    straight over the lawn;
//  - bad requests (goal outside the map, NaN start) get PLAN_INVALID_REQUEST with a message
//    and the node keeps answering;
//  - the same request id again is not planned twice, and a client that subscribes after the
//    result was published still gets it (transient-local);
//  - re-planning (PlanOptions.replan): on a map where a person blocks the only gap in a wall the
//    answer is "no path"; once the person's cells are cleared the node plans again by itself
//    (revision 1, a path through the gap); tiles off the path change nothing, a cancel ends the
//    watch.
// The multi-process test (tests/integration/planner_node_test.cpp) covers the same over Fast
// DDS with terrain-grid and `terrain request`, kept-results and replicas.
#include <gtest/gtest.h>

#include <condition_variable>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "services/planner/planner_service_options.pb.h"
#include "terrain/config/options_file.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/plan_check/plan_checker.h"
#include "terrain/plan_check/plan_json.h"
#include "terrain/planner/planning_session.h"
#include "terrain/planner_node/conversions.h"
#include "terrain/planner_node/planner_node.h"
#include "terrain/planner_node/tile_watch.h"
#include "terrain/robot/robot.h"
#include "terrain/service/service_main.h"
#include "terrain/service/service_status.h"
#include "terrain/testing/planner_samples.h"
#include "terrain/transport/in_process_bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;

class PlannerNodeInProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    options_ = std::make_unique<planner::PlannerServiceOptions>(
        config::LoadOptions<planner::PlannerServiceOptions>(
            service::DeployPath("config/planner.pbtxt")));
    robot_ = std::make_unique<robot::Robot>(
        robot::Robot::Load(service::DeployPath("robots/messor2.pbtxt")));
    session_ = std::make_unique<planner::PlanningSession>(options_->planner(), *robot_,
                                                          options_->area_margin(), options_->rrt());
    grid_ = std::make_unique<grid::ElevationGrid>(options_->grid());
    testing::FillLawnGrid(grid_.get());
  }
  static void TearDownTestSuite() {
    grid_.reset();
    session_.reset();
    robot_.reset();
    options_.reset();
  }

  void SetUp() override {
    results_ = std::make_unique<transport::Subscriber<msg::plan::PlanResult>>(
        bus_, transport::topics::kPlanResult,
        [this](const msg::plan::PlanResult& r, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(mutex_);
          received_[r.request_id().to_string()] = r;
          ++samples_of_[r.request_id().to_string()];
          cv_.notify_all();
        });
    requests_ = std::make_unique<transport::Publisher<msg::plan::PlanRequest>>(
        bus_, transport::topics::kPlanRequest);
    // The whole map is held: the node plans at once (no wait for tiles).
    node_ = std::make_unique<planner_node::PlannerNode>(bus_, *options_, *session_, *grid_, status_,
                                                        [] {
                                                          planner_node::MapProgress p;
                                                          p.announced = p.complete = true;
                                                          return p;
                                                        });
  }
  void TearDown() override {
    node_.reset();
    requests_.reset();
    results_.reset();
  }

  // A request from (start_x, start_y) to (goal_x, goal_y) [m], headings 0.
  static msg::plan::PlanRequest Request(const std::string& id, double start_x, double start_y,
                                        double goal_x, double goal_y) {
    msg::plan::PlanRequest request;
    request.request_id(id);
    request.start().x(start_x);
    request.start().y(start_y);
    request.goal().x(goal_x);
    request.goal().y(goal_y);
    return request;
  }

  // Sends a request and waits for its result (at most 120 s).
  std::optional<msg::plan::PlanResult> Plan(const std::string& id, double start_x, double start_y,
                                            double goal_x, double goal_y, bool geometric_only,
                                            bool full_plan) {
    msg::plan::PlanRequest request = Request(id, start_x, start_y, goal_x, goal_y);
    request.options().geometric_only(geometric_only);
    request.options().full_plan(full_plan);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      received_.erase(id);
    }
    requests_->Write(request);
    std::unique_lock<std::mutex> lock(mutex_);
    if (!cv_.wait_for(lock, 120s, [&] { return received_.count(id) > 0; })) return std::nullopt;
    return received_.at(id);
  }

  double ClassProbability(const msg::plan::PlanResult& r, uint8_t class_id) const {
    for (const auto& c : r.statistics().class_probability()) {
      if (c.class_id() == class_id) return c.probability();
    }
    return 0.0;
  }

  static std::unique_ptr<planner::PlannerServiceOptions> options_;
  static std::unique_ptr<robot::Robot> robot_;
  static std::unique_ptr<planner::PlanningSession> session_;
  static std::unique_ptr<grid::ElevationGrid> grid_;
  transport::InProcessBus bus_;
  service::ServiceStatus status_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::string, msg::plan::PlanResult> received_;
  std::map<std::string, size_t> samples_of_;  // result samples received per request id
  std::unique_ptr<transport::Subscriber<msg::plan::PlanResult>> results_;
  std::unique_ptr<transport::Publisher<msg::plan::PlanRequest>> requests_;
  std::unique_ptr<planner_node::PlannerNode> node_;
};

std::unique_ptr<planner::PlannerServiceOptions> PlannerNodeInProcessTest::options_;
std::unique_ptr<robot::Robot> PlannerNodeInProcessTest::robot_;
std::unique_ptr<planner::PlanningSession> PlannerNodeInProcessTest::session_;
std::unique_ptr<grid::ElevationGrid> PlannerNodeInProcessTest::grid_;

TEST_F(PlannerNodeInProcessTest, FullPlanAvoidsTheLawnAndPassesThePlanChecker) {
  const uint8_t grass = grid_->catalogue().IdOf("grass");
  const auto a = Plan("a1", 0.5, 2.25, 5.5, 2.25, false, true);
  ASSERT_TRUE(a);
  ASSERT_EQ(a->status(), msg::plan::PLAN_OK) << a->message();
  EXPECT_GT(a->statistics().length_m(), 6.0);  // around the lawn
  EXPECT_LT(ClassProbability(*a, grass), 0.35);
  EXPECT_GT(a->states().size(), 10u);
  EXPECT_EQ(a->transitions().size() + 1, a->states().size());
  // The independent checker on the same map, through the JSON `terrain request` writes.
  planner::PlanReport report = planner_node::FromMessage(*a, grid_->catalogue().size());
  report.start = {0.5, 2.25, 0.0};  // as `terrain request` fills them from its request
  report.goal = {5.5, 2.25, 0.0};
  const plan_check::PlanFile file =
      plan_check::ParsePlanJson(planner::PlanToJson(report, grid_->catalogue()));
  const plan_check::Report check = plan_check::CheckPlanFile(
      robot_->description(), plan_check::HeightField::FromGrid(*grid_, -0.5, -0.5, 6.5, 5.0), file);
  EXPECT_TRUE(check.ok()) << plan_check::ReportToJson(check, file.plan.size());

  const auto b = Plan("b1", 0.5, 2.25, 5.5, 2.25, true, false);  // geometry only, A* only
  ASSERT_TRUE(b);
  ASSERT_EQ(b->status(), msg::plan::PLAN_OK) << b->message();
  EXPECT_LT(b->statistics().length_m(), a->statistics().length_m());  // straight over the lawn
  EXPECT_GT(ClassProbability(*b, grass), 0.5);
  EXPECT_TRUE(b->states().empty());
}

// Waits (at most 120 s) until the result of `id` has at least revision `revision`.
std::optional<msg::plan::PlanResult> WaitRevision(
    std::mutex& mutex, std::condition_variable& cv,
    const std::map<std::string, msg::plan::PlanResult>& received, const std::string& id,
    uint32_t revision) {
  std::unique_lock<std::mutex> lock(mutex);
  if (!cv.wait_for(lock, 120s, [&] {
        const auto it = received.find(id);
        return it != received.end() && it->second.revision() >= revision;
      })) {
    return std::nullopt;
  }
  return received.at(id);
}

TEST_F(PlannerNodeInProcessTest, AWatchedRequestIsPlannedAgainWhenTheBlockedGapClears) {
  // A node of its own over a map the test changes.
  grid::ElevationGrid passage(options_->grid());
  testing::FillPassageGrid(&passage);
  ASSERT_GT(testing::SetPersonInPassage(&passage, true), 100u);
  planner::PlannerServiceOptions options = *options_;
  options.set_replan_check_period_s(0.02);
  options.set_replan_min_interval_s(0.0);
  node_ =
      std::make_unique<planner_node::PlannerNode>(bus_, options, *session_, passage, status_, [] {
        planner_node::MapProgress p;
        p.announced = p.complete = true;
        return p;
      });
  msg::plan::PlanRequest request = Request("gap", 0.5, 2.25, 5.5, 2.25);
  request.options().full_plan(true);
  request.options().replan(msg::plan::REPLAN_ON_PATH);
  requests_->Write(request);
  const auto blocked = WaitRevision(mutex_, cv_, received_, "gap", 0);
  ASSERT_TRUE(blocked);
  EXPECT_EQ(blocked->status(), msg::plan::PLAN_NO_PATH) << blocked->message();
  EXPECT_EQ(blocked->revision(), 0u);

  // The person walks away: the node notices the changed tiles and plans again.
  ASSERT_GT(testing::SetPersonInPassage(&passage, false), 100u);
  const auto open = WaitRevision(mutex_, cv_, received_, "gap", 1);
  ASSERT_TRUE(open);
  EXPECT_EQ(open->revision(), 1u);
  ASSERT_EQ(open->status(), msg::plan::PLAN_OK) << open->message();
  bool through_gap = false;
  for (const auto& p : open->coarse_path()) {
    if (p.x() > 2.8 && p.x() < 3.2) {
      EXPECT_GT(p.y(), 1.85);
      EXPECT_LT(p.y(), 2.65);
      through_gap = true;
    }
  }
  EXPECT_TRUE(through_gap);
  EXPECT_EQ(node_->replanned(), 1u);
  // The full plan through the gap passes the independent checker on the cleared map.
  planner::PlanReport report = planner_node::FromMessage(*open, passage.catalogue().size());
  report.start = {0.5, 2.25, 0.0};
  report.goal = {5.5, 2.25, 0.0};
  const plan_check::PlanFile file =
      plan_check::ParsePlanJson(planner::PlanToJson(report, passage.catalogue()));
  const plan_check::Report check = plan_check::CheckPlanFile(
      robot_->description(), plan_check::HeightField::FromGrid(passage, -0.5, -0.5, 6.5, 5.0),
      file);
  EXPECT_TRUE(check.ok()) << plan_check::ReportToJson(check, file.plan.size());

  // Watched along that path now: a change far from it (a corner of the map) does not count,
  // the person back in the gap does.
  std::vector<Eigen::Vector2d> path;
  for (const auto& p : open->coarse_path()) path.emplace_back(p.x(), p.y());
  const planner_node::TileWatch watch =
      planner_node::TileWatch::AlongPath(passage, path, options.replan_path_margin_m());
  EXPECT_FALSE(watch.whole_map());
  EXPECT_FALSE(watch.Changed(passage));
  passage.SetCell(passage.CellOf(0.1, 4.4), 0.3f, grid::kUnknownLabel);
  EXPECT_FALSE(watch.Changed(passage));
  EXPECT_TRUE(planner_node::TileWatch::WholeMap(passage).tile_count() > watch.tile_count());
  const planner_node::TileWatch before_person = planner_node::TileWatch::WholeMap(passage);
  ASSERT_GT(testing::SetPersonInPassage(&passage, true), 100u);
  EXPECT_TRUE(watch.Changed(passage));
  // A watch made after the change with the versions from before it (a plan that ran meanwhile)
  // sees the change; one with the versions of now does not.
  EXPECT_TRUE(planner_node::TileWatch::AlongPath(passage, path, options.replan_path_margin_m(),
                                                 &before_person)
                  .Changed(passage));
  EXPECT_FALSE(planner_node::TileWatch::AlongPath(passage, path, options.replan_path_margin_m())
                   .Changed(passage));
  const auto again = WaitRevision(mutex_, cv_, received_, "gap", 2);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status(), msg::plan::PLAN_NO_PATH);
  EXPECT_EQ(node_->watched(), 1u);

  // Cancelled: the watch ends and the last answer stays.
  transport::Publisher<msg::plan::PlanCancel> cancels(bus_, transport::topics::kPlanCancel);
  msg::plan::PlanCancel cancel;
  cancel.request_id("gap");
  cancels.Write(cancel);
  bus_.WaitUntilIdle();
  EXPECT_EQ(node_->watched(), 0u);
  ASSERT_GT(testing::SetPersonInPassage(&passage, false), 100u);
  request.request_id("after");  // answered after the cleared gap: nothing re-planned "gap"
  request.options().replan(msg::plan::REPLAN_NEVER);
  requests_->Write(request);
  const auto after = WaitRevision(mutex_, cv_, received_, "after", 0);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status(), msg::plan::PLAN_OK);
  EXPECT_EQ(node_->watched(), 0u);  // a REPLAN_NEVER request is not watched
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_EQ(received_.at("gap").revision(), 2u);
  }
  EXPECT_EQ(node_->replanned(), 2u);
  node_.reset();  // before `passage`
}

TEST_F(PlannerNodeInProcessTest, BadRequestsGetStatusesAndTheNodeKeepsAnswering) {
  const auto outside = Plan("bad1", 0.5, 2.25, 80, 2, false, true);
  ASSERT_TRUE(outside);
  EXPECT_EQ(outside->status(), msg::plan::PLAN_INVALID_REQUEST);
  EXPECT_EQ(outside->message(), "goal is outside the map");
  const auto nan = Plan("bad2", std::numeric_limits<double>::quiet_NaN(), 2.25, 5, 2, false, true);
  ASSERT_TRUE(nan);
  EXPECT_EQ(nan->status(), msg::plan::PLAN_INVALID_REQUEST);
  EXPECT_FALSE(nan->message().empty());
  const auto fine = Plan("ok2", 0.5, 0.3, 5.5, 0.3, false, false);
  ASSERT_TRUE(fine);
  EXPECT_EQ(fine->status(), msg::plan::PLAN_OK) << fine->message();
}

TEST_F(PlannerNodeInProcessTest, TheSameIdIsNotPlannedTwiceAndALateClientGetsTheResult) {
  const auto first = Plan("late", 0.5, 0.3, 5.5, 0.3, false, false);
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status(), msg::plan::PLAN_OK);
  // The same id again, then another request: the node handles requests in order, so once the
  // other one is answered the repeated one was handled too, without a new result.
  requests_->Write(Request("late", 0.5, 0.3, 5.5, 0.3));
  const auto next = Plan("next", 0.5, 0.3, 5.5, 0.6, false, false);
  ASSERT_TRUE(next);
  EXPECT_EQ(next->status(), msg::plan::PLAN_OK);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_EQ(samples_of_["late"], 1u);
  }
  // A client subscribing now gets the kept results (transient-local).
  std::map<std::string, msg::plan::PlanResult> late;
  transport::Subscriber<msg::plan::PlanResult> late_client(
      bus_, transport::topics::kPlanResult,
      [&late](const msg::plan::PlanResult& r, const transport::SampleMeta&) {
        late[r.request_id().to_string()] = r;
      });
  ASSERT_TRUE(bus_.WaitUntilIdle());
  ASSERT_EQ(late.count("late"), 1u);
  EXPECT_EQ(late.at("late").coarse_path(), first->coarse_path());
  EXPECT_EQ(late.count("next"), 1u);
}

}  // namespace
}  // namespace terrain
