// Tests of the lower planning tier (terrain_rrt): stances, EXTEND, RRT-Connect, guided RRT.
// Every plan the planner returns is checked by the independent plan checker (tests/plan_check).
#include <atomic>
#include <cmath>
#include <functional>
#include <iostream>

#include <gtest/gtest.h>

#include "plan_check_adapter.h"
#include "terrain/core/resources.h"
#include "terrain/plan_check/plan_checker.h"
#include "terrain/rrt/guided_rrt.h"
#include "terrain/rrt/motion_model.h"
#include "terrain/rrt/rrt_connect.h"
#include "terrain/rrt/terrain_model.h"

namespace terrain {
namespace rrt {
namespace {

const robot::Robot& Messor() {
  static const robot::Robot robot = robot::Robot::Load(terrain::ResourcePath("robots/messor2.pbtxt"));
  return robot;
}

// A grid over [x0, x1) x [y0, y1) [m] with heights h(x, y) at the cell centres (NaN = unknown).
std::unique_ptr<grid::ElevationGrid> MakeGrid(double x0, double y0, double x1, double y1,
                                              const std::function<double(double, double)>& h,
                                              uint8_t label = 5) {
  auto g = std::make_unique<grid::ElevationGrid>();
  const double r = g->resolution();
  grid::RegionRaster region;
  region.resolution = r;
  const int ix0 = static_cast<int>(std::floor(x0 / r)), iy0 = static_cast<int>(std::floor(y0 / r));
  region.origin_x = ix0 * r;
  region.origin_y = iy0 * r;
  region.size_x = static_cast<uint32_t>(std::ceil((x1 - region.origin_x) / r));
  region.size_y = static_cast<uint32_t>(std::ceil((y1 - region.origin_y) / r));
  for (uint32_t row = 0; row < region.size_y; ++row) {
    for (uint32_t col = 0; col < region.size_x; ++col) {
      const double x = (ix0 + static_cast<int>(col) + 0.5) * r, y = (iy0 + static_cast<int>(row) + 0.5) * r;
      region.heights.push_back(static_cast<float>(h(x, y)));
      region.labels.push_back(label);
    }
  }
  g->WriteRegion(region);
  return g;
}

using plan_check::ToCheck;

void ExpectPlanValid(const grid::ElevationGrid& g, const std::vector<PlanStep>& steps) {
  const plan_check::Report report = plan_check::CheckPlan(Messor().description(), g, ToCheck(steps));
  EXPECT_TRUE(report.ok()) << report.Summary();
}

RrtOptions DefaultOptions() {
  RrtOptions o;
  o.set_time_limit(10.0);
  return o;
}

std::unique_ptr<TerrainModel> Model(const grid::ElevationGrid& g, double x0, double y0, double x1, double y1) {
  return std::make_unique<TerrainModel>(g, x0, y0, x1, y1, Messor().description().foot_radius(),
                                        RrtOptions().foothold().edge_radius());
}

TEST(TerrainModel, HeightsFootFeaturesAndFclDistances) {
  auto g = MakeGrid(-1, -1, 1, 1, [](double x, double) { return x >= 0.3 ? 0.1 : 0.0; });
  auto terrain = Model(*g, -0.8, -0.8, 0.8, 0.8);
  EXPECT_FLOAT_EQ(terrain->Height(0.0, 0.0), 0.0f);
  EXPECT_FLOAT_EQ(terrain->Height(0.5, 0.0), 0.1f);
  EXPECT_FLOAT_EQ(terrain->MaxHeightInBox(-0.5, -0.5, 0.29, 0.5), 0.0f);
  EXPECT_FLOAT_EQ(terrain->MaxHeightInBox(-0.5, -0.5, 0.31, 0.5), 0.1f);
  int col, row;
  ASSERT_TRUE(terrain->CellOf(0.0, 0.0, &col, &row));
  const FootFeatures& flat = terrain->Foot(col, row);
  EXPECT_TRUE(flat.valid);
  EXPECT_NEAR(flat.centre_z, 0.02, 1e-6);
  EXPECT_NEAR(flat.roughness, 0.0, 1e-6);
  ASSERT_TRUE(terrain->CellOf(0.29, 0.0, &col, &row));
  EXPECT_GT(terrain->Foot(col, row).roughness, 0.05);  // the foot disc spans the edge
  // FCL against the lazily built tile meshes.
  Eigen::Isometry3d box = Eigen::Isometry3d::Identity();
  box.translation() = Eigen::Vector3d(0.0, 0.0, 0.2);
  EXPECT_NEAR(terrain->BoxDistance(box, Eigen::Vector3d(0.3, 0.2, 0.05)), 0.175, 1e-3);
  box.translation() = Eigen::Vector3d(0.3, 0.0, 0.1);
  EXPECT_LE(terrain->BoxDistance(box, Eigen::Vector3d(0.3, 0.2, 0.05)), 0.0);
  EXPECT_NEAR(terrain->CapsuleDistance({0, 0, 0.1}, {0.1, 0, 0.1}, 0.01), 0.09, 1e-3);
  // Beside the step: nearest terrain is the step face (mesh between cell centres).
  // Capsule axis at x = 0.25, z = 0.08: ground 0.07 below, step face ~0.054 ahead.
  const double d = terrain->CapsuleDistance({0.25, 0, 0.08}, {0.25, 0.1, 0.08}, 0.01);
  EXPECT_GT(d, 0.035);
  EXPECT_LT(d, 0.05);
  EXPECT_GT(terrain->triangle_count(), 0u);
}

TEST(Gait, TripodGroupsAreLfLrRmAndLmRfRr) {
  const auto g = GaitGroups(Gait::kTripod);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0], (std::vector<int>{0, 2, 4}));  // LF, LR, RM
  EXPECT_EQ(g[1], (std::vector<int>{1, 3, 5}));  // LM, RF, RR
  EXPECT_EQ(robot::LegNames()[0], "left_front");
  EXPECT_EQ(robot::LegNames()[2], "left_rear");
  EXPECT_EQ(robot::LegNames()[4], "right_middle");
  EXPECT_EQ(GaitGroups(Gait::kWave).size(), 6u);
}

TEST(Stance, FlatGroundNominalPosture) {
  auto g = MakeGrid(-1, -1, 1, 1, [](double, double) { return 0.0; });
  auto terrain = Model(*g, -0.8, -0.8, 0.8, 0.8);
  const MotionModel model(Messor(), DefaultOptions());
  Reject why = Reject::kNone;
  auto s = model.Stance(*terrain, {0.0, 0.0, 0.3}, nullptr, true, &why);
  ASSERT_TRUE(s) << RejectName(why);
  const auto& lim = Messor().description().limits();
  EXPECT_NEAR(s->body.roll, 0.0, 0.02);
  EXPECT_NEAR(s->body.pitch, 0.0, 0.02);
  EXPECT_GE(s->body.z, Messor().description().foot_radius() + lim.nominal_body_height() - lim.body_height_range() - 1e-9);
  EXPECT_LE(s->body.z, Messor().description().foot_radius() + lim.nominal_body_height() + lim.body_height_range() + 1e-9);
  for (int i = 0; i < robot::kLegCount; ++i) {
    EXPECT_NEAR(s->feet[i].z(), Messor().description().foot_radius(), 1e-6);
    const Eigen::Vector3d local = s->body.ToIsometry().inverse() * s->feet[i];
    EXPECT_EQ(Messor().leg(i).Inverse(local).status, robot::IkStatus::kOk);
    EXPECT_GT(Messor().leg(i).KinematicMargin(local), 0.005);
  }
  ExpectPlanValid(*g, {PlanStep{*s, {}}});
}

TEST(Stance, OnAStepFrontFeetHigher) {
  // 6 cm step up at x >= 0.15: the front feet stand on it, the others below.
  auto g = MakeGrid(-1, -1, 1, 1, [](double x, double) { return x >= 0.15 ? 0.06 : 0.0; });
  auto terrain = Model(*g, -0.8, -0.8, 0.8, 0.8);
  const MotionModel model(Messor(), DefaultOptions());
  Reject why = Reject::kNone;
  auto s = model.Stance(*terrain, {0.0, 0.0, 0.0}, nullptr, true, &why);
  ASSERT_TRUE(s) << RejectName(why);
  EXPECT_NEAR(s->feet[0].z(), 0.06 + 0.02, 1e-6);  // LF on the step
  EXPECT_NEAR(s->feet[3].z(), 0.06 + 0.02, 1e-6);  // RF
  EXPECT_NEAR(s->feet[2].z(), 0.02, 1e-6);         // LR below
  EXPECT_LT(s->body.pitch, 0.0);                   // nose up
  ExpectPlanValid(*g, {PlanStep{*s, {}}});
}

TEST(Stance, UnknownTerrainRejected) {
  auto g = MakeGrid(-1, -1, 1, 1, [](double, double) { return std::nan(""); });
  auto terrain = Model(*g, -0.8, -0.8, 0.8, 0.8);
  const MotionModel model(Messor(), DefaultOptions());
  Reject why = Reject::kNone;
  EXPECT_FALSE(model.Stance(*terrain, {0.0, 0.0, 0.0}, nullptr, true, &why));
  EXPECT_EQ(why, Reject::kFoothold);
}

// Max ground clearance (robot_description.proto): a 35 cm deep pit the legs can straddle. A
// stance over it would hang the body ~0.37 m above the pit's floor, more than Messor's
// 0.29 m: rejected. The same robot with the limit lifted accepts that stance, and the plan
// checker (which knows the real limit) rejects it for exactly that.
std::unique_ptr<grid::ElevationGrid> PitGrid() {
  return MakeGrid(-1.5, -1.5, 2.5, 1.5, [](double x, double y) {
    return (std::abs(x - 0.5) < 0.17 && std::abs(y) < 0.12) ? -0.35 : 0.0;
  });
}

TEST(Stance, OverAPitRejectedForGroundClearance) {
  auto g = PitGrid();
  auto terrain = Model(*g, -1.2, -1.2, 2.2, 1.2);
  const MotionModel model(Messor(), DefaultOptions());
  Reject why = Reject::kNone;
  EXPECT_FALSE(model.Stance(*terrain, {0.5, 0.0, 0.0}, nullptr, true, &why));
  EXPECT_EQ(why, Reject::kGroundClearance) << RejectName(why);
  // Beside the pit the same robot stands.
  ASSERT_TRUE(model.Stance(*terrain, {0.5, 0.45, 0.0}, nullptr, true, &why)) << RejectName(why);

  robot::RobotDescription lifted = Messor().description();
  lifted.mutable_limits()->set_max_ground_clearance(1.0);
  const robot::Robot unlimited(lifted);
  const MotionModel free_model(unlimited, DefaultOptions());
  auto s = free_model.Stance(*terrain, {0.5, 0.0, 0.0}, nullptr, true, &why);
  ASSERT_TRUE(s) << RejectName(why);
  EXPECT_GT(free_model.GroundClearance(*terrain, s->body), 0.29);
  const plan_check::Report report = plan_check::CheckPlan(Messor().description(), *g, ToCheck({PlanStep{*s, {}}}));
  EXPECT_EQ(report.Reasons(), std::vector<plan_check::Reason>{plan_check::Reason::kGroundClearance}) << report.Summary();
}

TEST(GuidedRrt, NeverHangsTheBodyOverAPit) {
  // Guidance straight across the pit. With the limit the plan passes the checker (the body is
  // never more than max_ground_clearance above the terrain under it); with the limit lifted the
  // same request walks with the body right over the pit, and the checker rejects that plan.
  auto g = PitGrid();
  GuidedRrtOptions o;
  o.mutable_rrt()->set_time_limit(5.0);
  o.set_time_limit(30.0);
  robot::RobotDescription lifted = Messor().description();
  lifted.mutable_limits()->set_max_ground_clearance(1.0);
  const robot::Robot unlimited(lifted);
  for (const robot::Robot* robot : {&Messor(), &unlimited}) {
    const GuidedRrtPlanner planner(*robot, o);
    auto start = planner.StanceAt(*g, {-0.3, 0, 0});
    ASSERT_TRUE(start);
    GuidedRequest req;
    req.start = *start;
    req.goal = {1.3, 0.0, 0.0};
    req.guidance = {Eigen::Vector2d(-0.3, 0), Eigen::Vector2d(1.3, 0)};
    const GuidedResult r = planner.Plan(*g, req);
    ASSERT_EQ(r.status, PlanStatus::kOk) << r.message;
    const plan_check::Report report = plan_check::CheckPlan(Messor().description(), *g, ToCheck(r.steps));
    if (robot == &Messor()) {
      EXPECT_TRUE(report.ok()) << report.Summary();
      EXPECT_LE(report.max_ground_clearance, 0.29);
    } else {
      EXPECT_TRUE(report.Has(plan_check::Reason::kGroundClearance)) << report.Summary();
      EXPECT_GT(report.max_ground_clearance, 0.29);
    }
    std::cout << (robot == &Messor() ? "limited" : "unlimited") << ": " << r.steps.size() << " states, max ground clearance "
              << report.max_ground_clearance << " m\n";
  }
}

TEST(Extend, StepOnFlatGroundIsValid) {
  auto g = MakeGrid(-1, -1, 1, 1, [](double, double) { return 0.0; });
  auto terrain = Model(*g, -0.8, -0.8, 0.8, 0.8);
  const MotionModel model(Messor(), DefaultOptions());
  auto s = model.Stance(*terrain, {0.0, 0.0, 0.0}, nullptr, true);
  ASSERT_TRUE(s);
  Reject why = Reject::kNone;
  auto e = model.Extend(*terrain, *s, {0.5, 0.0, 0.0}, true, &why);
  ASSERT_TRUE(e) << RejectName(why);
  EXPECT_FALSE(e->reached);
  EXPECT_NEAR(e->state.body.x, 0.09, 1e-9);
  // Tripod: swing {0, 2, 4}, shift, swing {1, 3, 5}.
  ASSERT_EQ(e->transition.phases.size(), 3u);
  EXPECT_FALSE(e->transition.phases[0].support[0]);
  EXPECT_TRUE(e->transition.phases[0].support[1]);
  ExpectPlanValid(*g, {PlanStep{*s, {}}, PlanStep{e->state, e->transition}});
}

TEST(Extend, FailsIntoAWall) {
  // 0.5 m wall at x >= 0.36: a step or two forward brings the front legs against it.
  auto g = MakeGrid(-1, -1, 1, 1, [](double x, double) { return x >= 0.36 ? 0.5 : 0.0; });
  auto terrain = Model(*g, -0.8, -0.8, 0.8, 0.8);
  const MotionModel model(Messor(), DefaultOptions());
  Reject start_why = Reject::kNone;
  auto s = model.Stance(*terrain, {0.0, 0.0, 0.0}, nullptr, true, &start_why);
  ASSERT_TRUE(s) << RejectName(start_why);
  auto state = *s;
  bool failed = false;
  for (int i = 0; i < 5 && !failed; ++i) {
    Reject why = Reject::kNone;
    auto e = model.Extend(*terrain, state, {1.0, 0.0, 0.0}, true, &why);
    if (!e) {
      failed = true;
      EXPECT_NE(why, Reject::kNone);
    } else {
      EXPECT_LT(e->state.body.x, 0.2);
      state = e->state;
    }
  }
  EXPECT_TRUE(failed);
}

TEST(Extend, FailsNearACliff) {
  // Ground ends in a 0.5 m drop at x >= 0.3.
  auto g = MakeGrid(-1, -1, 1, 1, [](double x, double) { return x >= 0.3 ? -0.5 : 0.0; });
  auto terrain = Model(*g, -0.8, -0.8, 0.8, 0.8);
  const MotionModel model(Messor(), DefaultOptions());
  Reject start_why = Reject::kNone;
  auto s = model.Stance(*terrain, {0.0, 0.0, 0.0}, nullptr, true, &start_why);
  ASSERT_TRUE(s) << RejectName(start_why);
  auto state = *s;
  bool failed = false;
  for (int i = 0; i < 5 && !failed; ++i) {
    auto e = model.Extend(*terrain, state, {1.0, 0.0, 0.0}, true);
    if (!e) {
      failed = true;
    } else {
      state = e->state;
    }
  }
  EXPECT_TRUE(failed);
  EXPECT_LT(state.body.x, 0.2);
}

struct RrtFixture {
  std::unique_ptr<grid::ElevationGrid> grid;
  std::unique_ptr<TerrainModel> terrain;
  std::unique_ptr<MotionModel> model;
  RrtRequest request;
};

RrtFixture MakeRrt(const std::function<double(double, double)>& h, Pose2 start, Pose2 goal,
                   const RrtOptions& options) {
  RrtFixture f;
  f.grid = MakeGrid(-1.5, -1.5, 2.5, 1.5, h);
  f.terrain = Model(*f.grid, -1.2, -1.2, 2.2, 1.2);
  f.model = std::make_unique<MotionModel>(Messor(), options);
  auto s = f.model->Stance(*f.terrain, start, nullptr, true);
  auto g = f.model->Stance(*f.terrain, goal, nullptr, true);
  EXPECT_TRUE(s && g);
  if (s) f.request.start = *s;
  if (g) f.request.goal = *g;
  f.request.guidance = {Eigen::Vector2d(start.x, start.y), Eigen::Vector2d(goal.x, goal.y)};
  return f;
}

TEST(RrtConnect, FlatMap) {
  auto f = MakeRrt([](double, double) { return 0.0; }, {0, 0, 0}, {1.0, 0.3, 0.5}, DefaultOptions());
  const RrtResult r = PlanRrtConnect(*f.model, *f.terrain, f.request, DefaultOptions());
  ASSERT_EQ(r.status, PlanStatus::kOk) << PlanStatusName(r.status);
  ASSERT_GE(r.steps.size(), 12u);  // 1.04 m in steps of at most 0.09 m
  EXPECT_NEAR(r.steps.back().state.body.x, 1.0, 1e-9);
  EXPECT_NEAR(r.steps.back().state.body.yaw, 0.5, 1e-9);
  ExpectPlanValid(*f.grid, r.steps);
}

TEST(RrtConnect, StepsOverALowObstacle) {
  // A 4 cm high, 3 cm wide bar across the way at x in [0.45, 0.48).
  auto bar = [](double x, double) { return (x >= 0.45 && x < 0.48) ? 0.04 : 0.0; };
  auto f = MakeRrt(bar, {0, 0, 0}, {1.0, 0.0, 0.0}, DefaultOptions());
  const RrtResult r = PlanRrtConnect(*f.model, *f.terrain, f.request, DefaultOptions());
  ASSERT_EQ(r.status, PlanStatus::kOk) << PlanStatusName(r.status);
  ExpectPlanValid(*f.grid, r.steps);
  // Some swing crosses the bar lifted above it.
  bool lifted = false;
  for (const PlanStep& s : r.steps) {
    for (const Phase& p : s.transition.phases) {
      for (const auto& w : p.swing) {
        if (w.size() < 2) continue;
        const bool crosses = (w.front().x() < 0.45) != (w.back().x() < 0.45);
        if (crosses && w[1].z() >= 0.04 + 0.02 + 0.03) lifted = true;
        if (crosses) {
          EXPECT_GE(w[1].z(), 0.04 + 0.02 + 0.04 - 1e-9);
        }
      }
    }
  }
  EXPECT_TRUE(lifted);
}

TEST(RrtConnect, WaveGaitPlanIsValid) {
  RrtOptions o = DefaultOptions();
  o.mutable_gait()->set_gait(GaitOptions::WAVE);
  auto f = MakeRrt([](double, double) { return 0.0; }, {0, 0, 0}, {0.5, 0.0, 0.0}, o);
  const RrtResult r = PlanRrtConnect(*f.model, *f.terrain, f.request, o);
  ASSERT_EQ(r.status, PlanStatus::kOk);
  ExpectPlanValid(*f.grid, r.steps);
  for (size_t i = 1; i < r.steps.size(); ++i) {
    for (const Phase& p : r.steps[i].transition.phases) {
      int swinging = 0;
      for (bool s : p.support) swinging += !s;
      EXPECT_LE(swinging, 1);
    }
  }
}

TEST(Extend, AutoGaitIsWaveOnCompliantClassesOnly) {
  RrtOptions o = DefaultOptions();
  o.mutable_gait()->set_gait(GaitOptions::AUTO);
  o.mutable_gait()->add_compliant_classes(0);  // grass
  o.mutable_gait()->add_compliant_classes(3);  // leaves
  const MotionModel model(Messor(), o);
  for (const uint8_t label : {uint8_t{0}, uint8_t{6}}) {  // grass, pavement
    auto g = MakeGrid(-1, -1, 1, 1, [](double, double) { return 0.0; }, label);
    auto terrain = Model(*g, -0.8, -0.8, 0.8, 0.8);
    auto s = model.Stance(*terrain, {0.0, 0.0, 0.0}, nullptr, true);
    ASSERT_TRUE(s);
    auto e = model.Extend(*terrain, *s, {0.5, 0.0, 0.0}, true);
    ASSERT_TRUE(e);
    int swing_phases = 0;
    for (const Phase& p : e->transition.phases) {
      int swinging = 0;
      for (bool sup : p.support) swinging += !sup;
      if (swinging > 0) ++swing_phases;
      EXPECT_EQ(swinging, swinging > 0 ? (label == 0 ? 1 : 3) : 0);
    }
    EXPECT_EQ(swing_phases, label == 0 ? 6 : 2);
    ExpectPlanValid(*g, {PlanStep{*s, {}}, PlanStep{e->state, e->transition}});
  }
}

TEST(RrtConnect, CancelAndTimeout) {
  auto f = MakeRrt([](double, double) { return 0.0; }, {0, 0, 0}, {1.7, 0.0, 0.0}, DefaultOptions());
  std::atomic<bool> cancel{true};
  f.request.cancel = &cancel;
  EXPECT_EQ(PlanRrtConnect(*f.model, *f.terrain, f.request, DefaultOptions()).status, PlanStatus::kCancelled);
  cancel = false;
  f.request.time_limit = 1e-3;
  EXPECT_EQ(PlanRrtConnect(*f.model, *f.terrain, f.request, DefaultOptions()).status, PlanStatus::kTimeout);
}

TEST(RrtConnect, SameSeedSamePlan) {
  RrtOptions o = DefaultOptions();
  o.set_seed(42);
  o.set_bias_probability(0.3);
  auto f = MakeRrt([](double x, double y) { return 0.01 * std::sin(7 * x) * std::cos(5 * y); },
                   {0, 0, 0}, {1.0, 0.4, 0.0}, o);
  const RrtResult a = PlanRrtConnect(*f.model, *f.terrain, f.request, o);
  const RrtResult b = PlanRrtConnect(*f.model, *f.terrain, f.request, o);
  ASSERT_EQ(a.status, PlanStatus::kOk);
  ASSERT_EQ(b.status, PlanStatus::kOk);
  EXPECT_EQ(a.iterations, b.iterations);
  ASSERT_EQ(a.steps.size(), b.steps.size());
  for (size_t i = 0; i < a.steps.size(); ++i) {
    EXPECT_EQ(a.steps[i].state.body.x, b.steps[i].state.body.x);
    EXPECT_EQ(a.steps[i].state.body.y, b.steps[i].state.body.y);
    EXPECT_EQ(a.steps[i].state.body.z, b.steps[i].state.body.z);
    for (int l = 0; l < robot::kLegCount; ++l) EXPECT_EQ(a.steps[i].state.feet[l], b.steps[i].state.feet[l]);
  }
  ExpectPlanValid(*f.grid, a.steps);
}

TEST(GuidedRrt, FollowsAGuidancePath) {
  auto g = MakeGrid(-1, -1.5, 4.5, 1.5, [](double x, double y) { return 0.008 * std::sin(3 * x + 2 * y); });
  GuidedRrtOptions o;
  o.mutable_rrt()->set_time_limit(5.0);
  o.set_time_limit(30.0);
  const GuidedRrtPlanner planner(Messor(), o);
  auto start = planner.StanceAt(*g, {0, 0, 0});
  ASSERT_TRUE(start);
  GuidedRequest req;
  req.start = *start;
  req.goal = {3.5, 0.3, 0.0};
  req.guidance = {Eigen::Vector2d(0, 0), Eigen::Vector2d(1.5, 0.2), Eigen::Vector2d(3.5, 0.3)};
  int calls = 0;
  double last_covered = -1;
  req.progress = [&](const GuidedProgress& p) {
    ++calls;
    EXPECT_GE(p.distance_covered, last_covered);
    last_covered = p.distance_covered;
  };
  const GuidedResult r = planner.Plan(*g, req);
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.message;
  EXPECT_GE(r.replans, 3);
  EXPECT_GE(calls, 3);
  EXPECT_NEAR(last_covered, 3.5 + 0.0, 0.2);
  EXPECT_NEAR(r.steps.back().state.body.x, 3.5, 1e-9);
  EXPECT_GT(r.length_m, 3.5);
  ExpectPlanValid(*g, r.steps);
}

TEST(GuidedRrt, GoalOnAWallIsInvalid) {
  auto g = MakeGrid(-1, -1, 3, 1, [](double x, double) { return x > 1.5 ? 0.6 : 0.0; });
  GuidedRrtOptions o;
  const GuidedRrtPlanner planner(Messor(), o);
  auto start = planner.StanceAt(*g, {0, 0, 0});
  ASSERT_TRUE(start);
  GuidedRequest req;
  req.start = *start;
  req.goal = {1.55, 0.0, 0.0};  // half the robot on the wall top
  const GuidedResult r = planner.Plan(*g, req);
  EXPECT_NE(r.status, PlanStatus::kOk);
}

TEST(GuidedRrt, InvalidStartReported) {
  auto g = MakeGrid(-1, -1, 3, 1, [](double, double) { return 0.0; });
  const GuidedRrtPlanner planner(Messor(), GuidedRrtOptions());
  auto start = planner.StanceAt(*g, {0, 0, 0});
  ASSERT_TRUE(start);
  GuidedRequest req;
  req.start = *start;
  req.start.body.z = 0.02;  // body on the ground
  req.goal = {1.0, 0.0, 0.0};
  EXPECT_EQ(planner.Plan(*g, req).status, PlanStatus::kInvalidStart);
}

}  // namespace
}  // namespace rrt
}  // namespace terrain
