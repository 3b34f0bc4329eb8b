#include <gtest/gtest.h>

#include <cmath>
#include <queue>
#include <iostream>
#include <random>

#include "terrain/core/resources.h"
#include "terrain/classes/catalogue.h"
#include "terrain/planner/astar.h"
#include "terrain/planner/cost_map.h"
#include "terrain/planner/feasibility.h"
#include "terrain/robot/robot.h"
#include "terrain/testing/sanitizer.h"

namespace terrain {
namespace {

namespace oc = classes::outdoor;
const std::string kMessor = terrain::ResourcePath("robots/messor2.pbtxt");

planner::PlannerOptions Options() {
  planner::PlannerOptions o;
  auto* c = o.mutable_classes();
  c->set_catalogue("outdoor");
  for (const auto& [name, w] : std::vector<std::pair<std::string, double>>{
           {"grass", 3.0}, {"leaves", 3.0}, {"pavement", 0.0}, {"asphalt", 0.0}, {"concrete", 0.5}}) {
    auto* cw = c->add_weights();
    cw->set_name(name);
    cw->set_weight(w);
  }
  for (const char* n : {"bushes", "trees", "wall"}) c->add_non_negotiable(n);
  return o;
}

// A flat map of `size_x` x `size_y` metres whose labels come from `label_at(x, y)`.
template <typename LabelFn, typename HeightFn>
std::unique_ptr<grid::ElevationGrid> MakeGrid(double size_x, double size_y, LabelFn label_at, HeightFn height_at) {
  auto g = std::make_unique<grid::ElevationGrid>();
  const int nx = static_cast<int>(size_x / g->resolution()), ny = static_cast<int>(size_y / g->resolution());
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      const double x = g->CellCentreX(ix), y = g->CellCentreY(iy);
      g->SetCell({ix, iy}, static_cast<float>(height_at(x, y)), label_at(x, y));
    }
  }
  return g;
}

double Flat(double, double) { return 0.0; }

planner::AStarRequest Request(const planner::PlannerOptions& o, Eigen::Vector2d start, Eigen::Vector2d goal,
                              std::map<uint8_t, double> overrides = {}, bool geometric = false) {
  planner::AStarRequest r;
  r.start = start;
  r.goal = goal;
  r.costs = planner::ResolveClassCosts(o.classes(), overrides, geometric);
  return r;
}

double PathProbability(const planner::CostMap& map, const planner::AStarResult& r, uint8_t id) {
  return planner::EvaluatePath(map, r.path).class_probability[id];
}

// A lawn between start and goal, pavement around it: the detour over pavement is chosen when
// grass is expensive, the straight crossing when it is cheap.
TEST(AStarTest, SemanticWeightsChooseDetourOrCrossing) {
  auto grid = MakeGrid(6.0, 4.5, [](double x, double y) -> uint8_t {
    return (x > 1.5 && x < 4.5 && y > 0.6 && y < 3.9) ? oc::kGrass : oc::kPavement;
  }, Flat);
  const auto o = Options();
  const auto map = planner::CostMap::Build(*grid, 0, 0, 6.0, 4.5, 0.3, o);
  planner::CoarsePlanner planner(o, nullptr);
  const Eigen::Vector2d start(0.5, 2.25), goal(5.5, 2.25);
  const auto detour = planner.Plan(map, Request(o, start, goal));
  ASSERT_EQ(detour.status, planner::PlanStatus::kOk) << detour.message;
  const auto crossing = planner.Plan(map, Request(o, start, goal, {{oc::kGrass, 0.0}}));
  ASSERT_EQ(crossing.status, planner::PlanStatus::kOk);
  const auto s_detour = planner::EvaluatePath(map, detour.path);
  const auto s_cross = planner::EvaluatePath(map, crossing.path);
  EXPECT_NEAR(s_cross.length_m, 5.0, 0.2);
  EXPECT_GT(s_detour.length_m, s_cross.length_m * 1.2);
  EXPECT_LT(s_detour.class_probability[oc::kGrass], 0.1);
  EXPECT_GT(s_cross.class_probability[oc::kGrass], 0.5);
  // Geometry only (method B) ignores the classes: straight.
  const auto geometric = planner.Plan(map, Request(o, start, goal, {}, true));
  ASSERT_EQ(geometric.status, planner::PlanStatus::kOk);
  EXPECT_NEAR(planner::EvaluatePath(map, geometric.path).length_m, s_cross.length_m, 0.05);
}

TEST(AStarTest, WallsAndTreesAreNeverCrossed) {
  // A wall across the map with one gap at the top; a tree trunk on the direct line.
  auto grid = MakeGrid(5.0, 4.0, [](double x, double y) -> uint8_t {
    if (x > 2.4 && x < 2.6 && y < 3.0) return oc::kWall;
    if (std::hypot(x - 1.2, y - 1.0) < 0.25) return oc::kTrees;
    return oc::kAsphalt;
  }, [](double x, double y) { return (x > 2.4 && x < 2.6 && y < 3.0) ? 1.5 : 0.0; });
  const auto o = Options();
  const auto map = planner::CostMap::Build(*grid, 0, 0, 5.0, 4.0, 0.3, o);
  planner::CoarsePlanner planner(o, nullptr);
  for (bool geometric : {false, true}) {
    const auto r = planner.Plan(map, Request(o, {0.4, 1.0}, {4.6, 1.0}, {}, geometric));
    ASSERT_EQ(r.status, planner::PlanStatus::kOk) << r.message;
    for (const auto& p : r.path) {
      EXPECT_FALSE(p.x() > 2.3 && p.x() < 2.7 && p.y() < 3.0) << "crossed the wall at " << p.transpose();
      EXPECT_GT(std::hypot(p.x() - 1.2, p.y() - 1.0), 0.25) << "crossed the tree at " << p.transpose();
    }
    EXPECT_LT(PathProbability(map, r, oc::kWall), 1e-6);
    EXPECT_LT(PathProbability(map, r, oc::kTrees), 1e-6);
  }
}

TEST(AStarTest, EnclosedGoalGivesNoPath) {
  auto grid = MakeGrid(4.0, 4.0, [](double x, double y) -> uint8_t {
    const double d = std::max(std::abs(x - 3.0), std::abs(y - 3.0));
    return (d > 0.5 && d < 0.7) ? oc::kBushes : oc::kPavement;
  }, Flat);
  const auto o = Options();
  const auto map = planner::CostMap::Build(*grid, 0, 0, 4.0, 4.0, 0.3, o);
  planner::CoarsePlanner planner(o, nullptr);
  const auto r = planner.Plan(map, Request(o, {0.5, 0.5}, {3.0, 3.0}));
  EXPECT_EQ(r.status, planner::PlanStatus::kNoPath);
  EXPECT_TRUE(r.path.empty());
  EXPECT_EQ(r.message, "goal not reachable");
  const auto on_bush = planner.Plan(map, Request(o, {0.5, 0.5}, {3.6, 3.0}));
  EXPECT_EQ(on_bush.status, planner::PlanStatus::kNoPath);
  EXPECT_EQ(on_bush.message, "goal lies on a non-negotiable class");
}

TEST(AStarTest, InvalidRequestsTimeoutAndCancel) {
  auto grid = MakeGrid(3.0, 3.0, [](double, double) -> uint8_t { return oc::kPavement; }, Flat);
  auto o = Options();
  const auto map = planner::CostMap::Build(*grid, 0, 0, 3.0, 3.0, 0.3, o);
  planner::CoarsePlanner planner(o, nullptr);
  EXPECT_EQ(planner.Plan(map, Request(o, {NAN, 1}, {2, 2})).status, planner::PlanStatus::kInvalidRequest);
  const auto outside = planner.Plan(map, Request(o, {1, 1}, {30, 2}));
  EXPECT_EQ(outside.status, planner::PlanStatus::kInvalidRequest);
  EXPECT_EQ(outside.message, "goal is outside the map");
  std::atomic<bool> cancel{true};
  auto big = MakeGrid(12.0, 12.0, [](double, double) -> uint8_t { return oc::kPavement; }, Flat);
  const auto big_map = planner::CostMap::Build(*big, 0, 0, 12.0, 12.0, 0.3, o);
  auto request = Request(o, {0.2, 0.2}, {11.8, 11.8});
  request.cancel = &cancel;
  EXPECT_EQ(planner.Plan(big_map, request).status, planner::PlanStatus::kCancelled);
  o.mutable_astar()->set_time_limit_s(0.001);
  planner::CoarsePlanner hurried(o, nullptr);
  // A maze-free but large map still needs > 1024 expansions; the heuristic makes it quick, so
  // give grass everywhere a cost to force a wide search.
  auto lawn = MakeGrid(12.0, 12.0, [](double x, double) -> uint8_t { return x < 11 ? oc::kGrass : oc::kPavement; }, Flat);
  const auto lawn_map = planner::CostMap::Build(*lawn, 0, 0, 12.0, 12.0, 0.3, o);
  const auto r = hurried.Plan(lawn_map, Request(o, {0.2, 6}, {11.5, 0.3}));
  EXPECT_TRUE(r.status == planner::PlanStatus::kTimeout || r.seconds < 0.001) << planner::PlanStatusName(r.status);
  EXPECT_THROW(planner::ResolveClassCosts(o.classes(), {{42, 1.0}}, false), std::invalid_argument);
  EXPECT_THROW(planner::ResolveClassCosts(o.classes(), {{oc::kGrass, -1.0}}, false), std::invalid_argument);
  EXPECT_THROW(planner::ResolveClassCosts(o.classes(), {{oc::kGrass, NAN}}, false), std::invalid_argument);
}

// A* must find paths exactly as cheap as an exhaustive Dijkstra over the same costs.
TEST(AStarTest, OptimalAgainstDijkstraOnRandomGrids) {
  const auto o = Options();
  int checked = 0, unreachable = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<double> bumps(20);
    for (auto& b : bumps) b = u(rng);
    auto grid = MakeGrid(2.7, 2.7, [&](double x, double y) -> uint8_t {
      const int k = static_cast<int>(x / 0.27) * 10 + static_cast<int>(y / 0.27);
      const uint32_t h = static_cast<uint32_t>(k * 2654435761u + seed * 97);
      const uint8_t options[] = {oc::kGrass, oc::kPavement, oc::kAsphalt, oc::kLeaves, oc::kConcrete};
      if (k % 17 == 5) return oc::kBushes;  // a few obstacles
      return options[(h >> 7) % 5];
    }, [&](double x, double y) { return 0.03 * std::sin(x * (3 + bumps[0] * 5)) * std::cos(y * (2 + bumps[1] * 5)); });
    const auto map = planner::CostMap::Build(*grid, 0, 0, 2.7, 2.7, 0.1, o);
    planner::CoarsePlanner planner(o, nullptr);
    const auto costs = planner::ResolveClassCosts(o.classes(), {}, false);
    // Dijkstra from the start cell.
    const int w = map.size_x(), hgt = map.size_y();
    std::vector<double> dist(static_cast<size_t>(w) * hgt, INFINITY);
    using E = std::pair<double, int>;
    std::priority_queue<E, std::vector<E>, std::greater<E>> q;
    int sx, sy;
    map.CellOf(0.1, 0.1, &sx, &sy);
    dist[static_cast<size_t>(sy * w + sx)] = 0;
    q.push({0, sy * w + sx});
    while (!q.empty()) {
      auto [d, i] = q.top();
      q.pop();
      if (d > dist[static_cast<size_t>(i)]) continue;
      const int cx = i % w, cy = i / w;
      for (int dy = -1; dy <= 1; ++dy) for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int nx = cx + dx, ny = cy + dy;
        if (!map.InBounds(nx, ny)) continue;
        const double c = planner.TransitionCost(map, cx, cy, nx, ny, costs);
        if (!std::isfinite(c)) continue;
        const int ni = ny * w + nx;
        if (d + c < dist[static_cast<size_t>(ni)]) {
          dist[static_cast<size_t>(ni)] = d + c;
          q.push({d + c, ni});
        }
      }
    }
    for (int k = 0; k < 10; ++k) {
      const Eigen::Vector2d goal(0.1 + u(rng) * 2.5, 0.1 + u(rng) * 2.5);
      int gx, gy;
      map.CellOf(goal.x(), goal.y(), &gx, &gy);
      const double best = dist[static_cast<size_t>(gy * w + gx)];
      planner::AStarRequest r;
      r.start = {0.1, 0.1};
      r.goal = goal;
      r.costs = costs;
      const auto result = planner.Plan(map, r);
      if (std::isinf(best)) {
        EXPECT_EQ(result.status, planner::PlanStatus::kNoPath) << "seed " << seed;
        ++unreachable;
        continue;
      }
      ASSERT_EQ(result.status, planner::PlanStatus::kOk) << "seed " << seed << ": " << result.message;
      EXPECT_NEAR(result.cost, best, 1e-9 * std::max(1.0, best)) << "seed " << seed;
      ++checked;
    }
  }
  EXPECT_GT(checked, 80);
  std::cout << "A* = Dijkstra on " << checked << " goals; " << unreachable << " unreachable goals agreed\n";
}

TEST(FeasibilityTest, RobotModelLabelsAndLearnedPredictor) {
  const robot::Robot robot = robot::Robot::Load(kMessor);
  planner::SyntheticTransition flat;
  EXPECT_TRUE(planner::TransitionFeasible(robot, flat));
  planner::SyntheticTransition curb;
  curb.step = 0.05;
  EXPECT_TRUE(planner::TransitionFeasible(robot, curb));
  planner::SyntheticTransition cliff;
  cliff.step = 0.35;
  EXPECT_FALSE(planner::TransitionFeasible(robot, cliff));
  planner::SyntheticTransition steep;
  steep.slope = 0.7;
  EXPECT_FALSE(planner::TransitionFeasible(robot, steep));
  planner::SyntheticTransition boulder;
  boulder.bump = 0.35;
  EXPECT_FALSE(planner::TransitionFeasible(robot, boulder));

  planner::FeasibilityOptions options;
  options.set_training_samples(1500);
  const auto predictor = planner::FeasibilityPredictor::Train(robot, options);
  EXPECT_GT(predictor.positives(), 100u);
  EXPECT_GT(predictor.negatives(), 100u);
  EXPECT_GT(predictor.validation_accuracy(), 0.9);
  EXPECT_TRUE(predictor.Feasible({0.02, 0.05, 0.03}));
  EXPECT_FALSE(predictor.Feasible({0.38, 0.05, 0.03}));
  EXPECT_FALSE(predictor.Feasible({0.02, 0.95, 0.03}));
  EXPECT_FALSE(predictor.Feasible({NAN, 0.0, 0.0}));
}

TEST(FeasibilityTest, PredictorRejectsAHighStepInTheMap) {
  // A 0.35 m high platform: the A* with the predictor goes around it, never onto it.
  auto grid = MakeGrid(5.0, 4.0, [](double, double) -> uint8_t { return oc::kConcrete; },
                       [](double x, double y) { return (x > 2.0 && x < 3.0 && y < 3.2) ? 0.35 : 0.0; });
  const auto o = Options();
  const robot::Robot robot = robot::Robot::Load(kMessor);
  planner::FeasibilityOptions fo;
  fo.set_training_samples(1500);
  const auto predictor = planner::FeasibilityPredictor::Train(robot, fo);
  const auto map = planner::CostMap::Build(*grid, 0, 0, 5.0, 4.0, 0.3, o);
  planner::CoarsePlanner planner(o, &predictor);
  const auto r = planner.Plan(map, Request(o, {0.5, 1.0}, {4.5, 1.0}));
  ASSERT_EQ(r.status, planner::PlanStatus::kOk) << r.message;
  for (const auto& p : r.path) EXPECT_FALSE(p.x() > 2.05 && p.x() < 2.95 && p.y() < 3.15) << p.transpose();
  planner::CoarsePlanner blind(o, nullptr);
  const auto straight = blind.Plan(map, Request(o, {0.5, 1.0}, {4.5, 1.0}));
  EXPECT_LT(planner::EvaluatePath(map, straight.path).length_m, planner::EvaluatePath(map, r.path).length_m);
}

}  // namespace
}  // namespace terrain

// ---- The two tiers together (PlanningSession), checked by the independent plan checker ----
#include "plan_check_adapter.h"
#include "terrain/plan_check/plan_checker.h"
#include "terrain/planner/planning_session.h"

namespace terrain {
namespace {

using plan_check::ToCheck;

TEST(PlanningSessionTest, FullPlanAroundALawnPassesTheIndependentChecker) {
  auto grid = MakeGrid(6.0, 4.5, [](double x, double y) -> uint8_t {
    return (x > 1.5 && x < 4.5 && y > 0.6 && y < 3.9) ? oc::kGrass : oc::kPavement;
  }, [](double x, double y) { return 0.01 * std::sin(3 * x) * std::cos(2 * y); });
  const robot::Robot robot = robot::Robot::Load(kMessor);
  auto options = Options();
  options.mutable_feasibility()->set_training_samples(1500);
  const planner::PlanningSession session(options, robot);
  planner::PlanQuery query;
  query.start = {0.5, 2.25, 0.0};
  query.goal = {5.5, 2.25, 0.0};
  std::vector<double> covered;
  query.progress = [&](const rrt::GuidedProgress& p) { covered.push_back(p.distance_covered); };
  const planner::PlanReport report = session.Plan(*grid, query);
  ASSERT_EQ(report.status, planner::PlanStatus::kOk) << report.message;
  ASSERT_GT(report.steps.size(), 10u);
  EXPECT_GT(report.coarse_length_m, 6.0);  // the detour over pavement
  // The A* corridor keeps off the lawn; the full-state plan may put the body over its edge.
  EXPECT_LT(report.coarse_statistics.class_probability[oc::kGrass], 0.1);
  EXPECT_LT(report.statistics.class_probability[oc::kGrass], 0.35);
  EXPECT_FALSE(covered.empty());
  const auto& last = report.steps.back().state.body;
  EXPECT_LT(std::hypot(last.x - 5.5, last.y - 2.25), 0.1);
  const auto check = plan_check::CheckPlan(robot.description(), *grid, ToCheck(report.steps));
  EXPECT_TRUE(check.ok()) << check.Summary();
  // The JSON carries the documented fields.
  const std::string json = planner::PlanToJson(report, grid->catalogue());
  for (const char* key : {"\"status\": \"ok\"", "\"path\"", "\"length_m\"", "\"planning_time_s\"",
                          "\"mean_spherical_variance\"", "\"class_probability\"", "\"states\"",
                          "\"body\"", "\"feet\"", "\"support\"", "\"transitions\"", "\"swings\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
}

// Fuzz finding: a request id (from the wire) that is not UTF-8 made PlanToJson throw
// nlohmann's type_error 316; the bad bytes are replaced now.
TEST(PlanningSessionTest, PlanJsonOfANonUtf8RequestIdIsWritten) {
  planner::PlanReport report;
  report.id = "a\xff\xfe";
  report.message = "bad \xc3";
  std::string json;
  ASSERT_NO_THROW(json = planner::PlanToJson(report, classes::Catalogue::ByName("outdoor")));
  EXPECT_NE(json.find("\"request_id\": \"a\xef\xbf\xbd"), std::string::npos) << json;
}

TEST(PlanningSessionTest, BadQueriesAreInvalidRequestsNotCrashes) {
  auto grid = MakeGrid(3.0, 3.0, [](double, double) -> uint8_t { return oc::kPavement; }, Flat);
  const robot::Robot robot = robot::Robot::Load(kMessor);
  auto options = Options();
  options.mutable_feasibility()->set_enabled(false);
  const planner::PlanningSession session(options, robot);
  planner::PlanQuery q;
  q.start = {0.5, 0.5, 0};
  q.goal = {NAN, 1, 0};
  EXPECT_EQ(session.Plan(*grid, q).status, planner::PlanStatus::kInvalidRequest);
  q.goal = {500, 1, 0};
  auto r = session.Plan(*grid, q);
  EXPECT_EQ(r.status, planner::PlanStatus::kInvalidRequest);
  EXPECT_EQ(r.message, "goal is outside the map");
  q.goal = {2.5, 2.5, 0};
  q.weight_overrides[oc::kGrass] = 1e9;
  r = session.Plan(*grid, q);
  EXPECT_EQ(r.status, planner::PlanStatus::kInvalidRequest);
  EXPECT_NE(r.message.find("must be in [0, 1000]"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace terrain

// ---- Method B on a simulator map: geometry only ----
#include <algorithm>

#include "services/planner/planner_service_options.pb.h"
#include "terrain/config/options_file.h"
#include "terrain/elevation_grid/export.h"
#include "terrain/sim/simulator.h"

namespace terrain {
namespace {

struct Campus {
  raster::RasterGrid raster;
  planner::PlannerServiceOptions options;
};

// `terrain sim --scene NAME --seed N --frames 1` ground truth and the deployed planner options.
Campus Scene(const std::string& name, uint64_t seed) {
  Campus c;
  sim::SimOptions so;
  so.mutable_world()->set_scene(name);
  so.mutable_world()->set_seed(seed);
  so.mutable_trajectory()->set_frames(1);
  c.raster = sim::Simulator(so).GroundTruth();
  c.options = config::LoadOptions<planner::PlannerServiceOptions>(terrain::ResourcePath("config/planner.pbtxt"));
  return c;
}

const Campus& CampusSeed1() {
  static const Campus campus = Scene("campus", 1);
  return campus;
}

std::unique_ptr<grid::ElevationGrid> GridOf(const raster::RasterGrid& raster) {
  grid::ElevationGridOptions go;
  go.set_resolution(raster.resolution);
  auto g = std::make_unique<grid::ElevationGrid>(go);
  grid::ImportRaster(*g, raster);
  return g;
}

// Whole 24-D plans of 17-25 m scenes take 2-20 s in the Release build and 10-20 times that
// under AddressSanitizer (the CI's sanitizer stage: over its 300 s per test). They exercise
// planning logic, not input handling, and run in every Release test run; under a sanitizer
// they are skipped, and the shorter plans of this file and of rrt_test keep the planner's code
// under ASan.
#ifdef TERRAIN_UNDER_ASAN
#define SKIP_WHOLE_SCENE_PLANS_UNDER_ASAN() GTEST_SKIP() << "whole-scene plans: too slow under AddressSanitizer, run in Release"
#else
#define SKIP_WHOLE_SCENE_PLANS_UNDER_ASAN() (void)0
#endif

TEST(MethodB, GeometryOnlyOnTheCampusGroundTruth) {
  SKIP_WHOLE_SCENE_PLANS_UNDER_ASAN();
  // `terrain sim --scene campus --seed 1` ground truth (walls, trees, bushes, lawns), the scene's
  // start and goal, the deployed options. Method B must find its way by geometry alone: its plan
  // passes the checker (no collision with walls or trunks), crosses the lawn method A avoids,
  // and is the same plan, state for state, when the class layer is all unknown, shuffled, or
  // has its lawn relabelled as wall (which a class cost or a class rejection would avoid): no
  // class probability enters its cost, its rejections or its gait.
  const Campus& campus = CampusSeed1();
  const robot::Robot robot = robot::Robot::Load(kMessor);
  const planner::PlanningSession session(campus.options.planner(), robot, campus.options.area_margin(),
                                         campus.options.rrt());
  planner::PlanQuery query;
  query.start = {campus.raster.start->x, campus.raster.start->y, campus.raster.start->yaw};
  query.goal = {campus.raster.goal->x, campus.raster.goal->y, campus.raster.goal->yaw};
  query.geometric_only = true;
  const auto grid = GridOf(campus.raster);
  const planner::PlanReport b = session.Plan(*grid, query);
  ASSERT_EQ(b.status, planner::PlanStatus::kOk) << b.message;
  const auto check = plan_check::CheckPlan(robot.description(), *grid, ToCheck(b.steps));
  EXPECT_TRUE(check.ok()) << check.Summary();
  size_t on_obstacle = 0;
  for (const auto& step : b.steps) {
    for (const auto& f : step.state.feet) {
      const uint8_t label = grid->Label(grid->CellOf(f.x(), f.y()));
      on_obstacle += label == oc::kWall || label == oc::kTrees;
    }
  }
  EXPECT_EQ(on_obstacle, 0u);
  EXPECT_GT(b.statistics.class_probability[oc::kGrass], 0.3);

  query.geometric_only = false;
  const planner::PlanReport a = session.Plan(*grid, query);
  ASSERT_EQ(a.status, planner::PlanStatus::kOk) << a.message;
  EXPECT_LT(a.statistics.class_probability[oc::kGrass], 0.1);
  EXPECT_GT(a.statistics.length_m, 1.05 * b.statistics.length_m);
  query.geometric_only = true;

  raster::RasterGrid unknown = campus.raster;
  std::fill(unknown.class_ids.begin(), unknown.class_ids.end(), grid::kUnknownLabel);
  raster::RasterGrid shuffled = campus.raster;
  std::mt19937_64 rng(5);
  std::shuffle(shuffled.class_ids.begin(), shuffled.class_ids.end(), rng);
  raster::RasterGrid walled = campus.raster;
  for (uint8_t& c : walled.class_ids) {
    if (c == oc::kGrass) c = oc::kWall;
  }
  for (const raster::RasterGrid* labels : {&unknown, &shuffled, &walled}) {
    const auto other = GridOf(*labels);
    const planner::PlanReport again = session.Plan(*other, query);
    ASSERT_EQ(again.status, planner::PlanStatus::kOk) << again.message;
    EXPECT_EQ(again.path, b.path);
    EXPECT_EQ(again.astar_cost, b.astar_cost);
    ASSERT_EQ(again.steps.size(), b.steps.size());
    for (size_t i = 0; i < b.steps.size(); ++i) {
      EXPECT_EQ(again.steps[i].state.body.x, b.steps[i].state.body.x);
      EXPECT_EQ(again.steps[i].state.body.y, b.steps[i].state.body.y);
      EXPECT_EQ(again.steps[i].state.body.z, b.steps[i].state.body.z);
      EXPECT_EQ(again.steps[i].state.body.yaw, b.steps[i].state.body.yaw);
      EXPECT_EQ(again.steps[i].state.feet, b.steps[i].state.feet);
      EXPECT_EQ(again.steps[i].transition.phases.size(), b.steps[i].transition.phases.size());
    }
  }
}

TEST(MethodB, SemanticRejectionIsItsOwnOption) {
  // astar.semantic_rejection (terrain plan --geometric-only --semantic-rejection) brings back
  // the rejection of bushes, trees and walls by label: a lawn with a "bushes"-labelled strip of
  // flat ground across it is crossed by plain method B (the strip is flat) and walked around
  // with semantic rejection.
  auto grid = MakeGrid(5.0, 4.0, [](double x, double y) -> uint8_t {
    return (x > 2.3 && x < 2.7 && y < 3.2) ? oc::kBushes : oc::kGrass;
  }, Flat);
  auto o = Options();
  planner::CoarsePlanner plain(o, nullptr);
  o.mutable_astar()->set_semantic_rejection(true);
  planner::CoarsePlanner rejecting(o, nullptr);
  const auto map = planner::CostMap::Build(*grid, 0, 0, 5.0, 4.0, 0.3, o);
  const auto b = plain.Plan(map, Request(o, {0.5, 1.0}, {4.5, 1.0}, {}, true));
  const auto b_sr = rejecting.Plan(map, Request(o, {0.5, 1.0}, {4.5, 1.0}, {}, true));
  ASSERT_EQ(b.status, planner::PlanStatus::kOk);
  ASSERT_EQ(b_sr.status, planner::PlanStatus::kOk);
  EXPECT_NEAR(planner::EvaluatePath(map, b.path).length_m, 4.0, 0.05);
  EXPECT_GT(PathProbability(map, b, oc::kBushes), 0.05);
  EXPECT_LT(PathProbability(map, b_sr, oc::kBushes), 1e-6);
  EXPECT_GT(planner::EvaluatePath(map, b_sr.path).length_m, 5.0);
  // Method A rejects it in any case.
  const auto a = plain.Plan(map, Request(o, {0.5, 1.0}, {4.5, 1.0}));
  EXPECT_LT(PathProbability(map, a, oc::kBushes), 1e-6);
}

TEST(FullPlans, PlazaSeeds4And8PassTheChecker) {
  SKIP_WHOLE_SCENE_PLANS_UNDER_ASAN();
  // Found by terrain-plan-check on the Table 1 ground truths:
  // - plaza seed 4, methods A and B: a swing took the right front foot so close past its hip
  //   that the tibia had to fold 1 mrad beyond its limit between two of the planner's 2 cm
  //   swing samples; swings are now checked for reachability every 5 mm
  //   (collision.swing_ik_spacing);
  // - plaza seed 8, method B: while the body shifted and turned, a tibia passed 2 mm closer to
  //   the terrain than min_clearance between the two poses the planner checked; turning shifts
  //   are now checked at poses at most 3 cm of motion apart (collision.shift_sample_spacing).
  const robot::Robot robot = robot::Robot::Load(kMessor);
  for (const auto& [seed, methods] : std::vector<std::pair<uint64_t, std::vector<bool>>>{{4, {false, true}}, {8, {true}}}) {
    const Campus plaza = Scene("plaza", seed);
    const planner::PlanningSession session(plaza.options.planner(), robot, plaza.options.area_margin(),
                                           plaza.options.rrt());
    const auto grid = GridOf(plaza.raster);
    for (bool geometric : methods) {
      planner::PlanQuery query;
      query.start = {plaza.raster.start->x, plaza.raster.start->y, plaza.raster.start->yaw};
      query.goal = {plaza.raster.goal->x, plaza.raster.goal->y, plaza.raster.goal->yaw};
      query.geometric_only = geometric;
      const planner::PlanReport report = session.Plan(*grid, query);
      ASSERT_EQ(report.status, planner::PlanStatus::kOk) << report.message;
      const auto check = plan_check::CheckPlan(robot.description(), *grid, ToCheck(report.steps));
      EXPECT_TRUE(check.ok()) << "seed " << seed << (geometric ? " B: " : " A: ") << check.Summary();
    }
  }
}

}  // namespace
}  // namespace terrain
