// The independent plan checker (tests/plan_check) shown to reject: a real plan of the
// planner on the simulator's campus ground truth passes; each defect the checker must catch is
// made by corrupting that plan (and, where the defect is about the terrain, the terrain under
// it), and the checker must fail it for that reason and no other. Its inverse kinematics is
// compared with terrain_robot's (written independently), and terrain-plan-check is run on
// JSON plans as the benchmark scripts run it.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "plan_check_adapter.h"
#include "services/planner/planner_service_options.pb.h"
#include "terrain/core/resources.h"
#include "terrain/config/options_file.h"
#include "terrain/elevation_grid/export.h"
#include "terrain/plan_check/leg_ik.h"
#include "terrain/plan_check/plan_checker.h"
#include "terrain/plan_check/plan_json.h"
#include "terrain/planner/planning_session.h"
#include "terrain/raster/raster.h"
#include "terrain/robot/robot.h"
#include "terrain/sim/simulator.h"
#include "terrain/testing/process.h"
#include "terrain/testing/sanitizer.h"

namespace terrain {
namespace plan_check {
namespace {

namespace fs = std::filesystem;

const robot::Robot& Messor() {
  static const robot::Robot robot = robot::Robot::Load(terrain::ResourcePath("robots/messor2.pbtxt"));
  return robot;
}
const robot::RobotDescription& Description() { return Messor().description(); }

// A real plan: the planner with the deployed options on the campus scene's ground truth
// (terrain sim --scene campus --seed 1), from the scene's start 3 m east, around the tree there.
struct World {
  raster::RasterGrid raster;
  std::unique_ptr<grid::ElevationGrid> grid;
  planner::PlanReport report;
  Plan plan;
  HeightField terrain;
};

const World& TheWorld() {
  static const World world = [] {
    World w;
    sim::SimOptions so;
    so.mutable_world()->set_scene("campus");
    so.mutable_world()->set_seed(1);
    so.mutable_trajectory()->set_frames(1);
    w.raster = sim::Simulator(so).GroundTruth();
    grid::ElevationGridOptions go;
    go.set_resolution(w.raster.resolution);
    w.grid = std::make_unique<grid::ElevationGrid>(go);
    grid::ImportRaster(*w.grid, w.raster);
    const auto options = config::LoadOptions<planner::PlannerServiceOptions>(testing::SourceDir() +
                                                                              "/deploy/config/planner.pbtxt");
    const planner::PlanningSession session(options.planner(), Messor(), options.area_margin(), options.rrt());
    planner::PlanQuery query;
    query.start = {w.raster.start->x, w.raster.start->y, w.raster.start->yaw};
    query.goal = {w.raster.start->x + 3.25, w.raster.start->y, 0.0};
    w.report = session.Plan(*w.grid, query);
    w.plan = ToCheck(w.report.steps);
    w.terrain = HeightField::FromRaster(w.raster);
    return w;
  }();
  return world;
}

std::string Names(const std::vector<Reason>& reasons) {
  std::string s;
  for (Reason r : reasons) s += std::string(s.empty() ? "" : ", ") + ReasonName(r);
  return s.empty() ? "none" : s;
}

// The plan fails, and for `reason` only.
::testing::AssertionResult FailsOnlyFor(const Report& report, Reason reason) {
  if (report.Reasons() == std::vector<Reason>{reason}) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "expected only " << ReasonName(reason) << ", got "
                                       << Names(report.Reasons()) << "\n" << report.Summary();
}

// For corruptions whose side effects depend on the plan (which differs between compilers: the
// clang build's plan puts foot 1 where lifting it 5 cm also bends a joint past its limit): the
// report names `reason`, with a finding of that reason whose message contains `text`.
::testing::AssertionResult FailsFor(const Report& report, Reason reason, const std::string& text) {
  for (const Finding& f : report.findings) {
    if (f.reason == reason && f.message.find(text) != std::string::npos) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "expected a " << ReasonName(reason) << " finding with '" << text
                                       << "', got " << Names(report.Reasons()) << "\n" << report.Summary();
}

Report Check(const Plan& plan, const HeightField& terrain, const Options& options = Options()) {
  return CheckPlan(Description(), terrain, plan, options);
}
Report Check(const Plan& plan) { return Check(plan, TheWorld().terrain); }

// The state of the middle third whose neighbours (k-2 .. k+2) turn least: a steady stretch of
// the walk, so a corruption at k stays local.
int SteadyState(const Plan& plan) {
  int best = -1;
  double best_turn = 1e9;
  for (int k = static_cast<int>(plan.size()) / 3; k < 2 * static_cast<int>(plan.size()) / 3; ++k) {
    double turn = 0;
    for (int j = k - 2; j < k + 2; ++j) turn += std::abs(std::remainder(plan[j + 1].body.yaw - plan[j].body.yaw, 2 * M_PI));
    if (turn < best_turn) {
      best_turn = turn;
      best = k;
    }
  }
  return best;
}

Eigen::Vector2d ToBody(const Pose& body, double x, double y) {
  const double c = std::cos(body.yaw), s = std::sin(body.yaw);
  return {c * (x - body.x) + s * (y - body.y), -s * (x - body.x) + c * (y - body.y)};
}

// Moves the foothold leg `leg` holds at state `k` by `delta` [m], everywhere it occurs: the
// states it stands there, the end of the swing that put it there and the start of the swing
// that lifts it (with the waypoint above it, so the swing stays vertical at its ends; that
// waypoint is not lowered, so a lowered foot still swings clear of the ground).
void MoveFoothold(Plan& plan, int k, int leg, const Eigen::Vector3d& delta) {
  const size_t l = static_cast<size_t>(leg);
  const Eigen::Vector3d p = plan[static_cast<size_t>(k)].feet[l];
  int a = k, b = k;
  while (a > 0 && plan[static_cast<size_t>(a - 1)].feet[l] == p) --a;
  while (b + 1 < static_cast<int>(plan.size()) && plan[static_cast<size_t>(b + 1)].feet[l] == p) ++b;
  for (int s = a; s <= b; ++s) plan[static_cast<size_t>(s)].feet[l] += delta;
  const Eigen::Vector3d apex(delta.x(), delta.y(), std::max(delta.z(), 0.0));
  for (int s : {a, b + 1}) {
    if (s <= 0 || s >= static_cast<int>(plan.size())) continue;
    for (Phase& ph : plan[static_cast<size_t>(s)].phases) {
      auto& w = ph.swing[l];
      if (w.size() < 2) continue;
      if (w.back() == p) {
        w.back() += delta;
        if (w.size() > 2) w[w.size() - 2] += apex;
      }
      if (w.front() == p) {
        w.front() += delta;
        if (w.size() > 2) w[1] += apex;
      }
    }
  }
}

// The swing of `leg` in the transition into state k (phase index in *phase).
std::vector<Eigen::Vector3d>& SwingOf(Plan& plan, int k, int leg, size_t* phase = nullptr) {
  auto& phases = plan[static_cast<size_t>(k)].phases;
  for (size_t i = 0; i < phases.size(); ++i) {
    if (phases[i].swing[static_cast<size_t>(leg)].size() >= 2) {
      if (phase) *phase = i;
      return phases[i].swing[static_cast<size_t>(leg)];
    }
  }
  throw std::runtime_error("leg " + std::to_string(leg) + " does not swing into state " + std::to_string(k));
}

// A leg that swings into state k.
int SwingingLeg(const Plan& plan, int k) {
  for (const Phase& ph : plan[static_cast<size_t>(k)].phases) {
    for (int leg = 0; leg < kLegs; ++leg) {
      if (ph.swing[static_cast<size_t>(leg)].size() >= 2) return leg;
    }
  }
  throw std::runtime_error("no leg swings into state " + std::to_string(k));
}

// Sets the cells whose centre satisfies `where(x, y)` to `height(old height)`.
template <typename Where, typename Height>
HeightField EditTerrain(const HeightField& terrain, Where where, Height height) {
  HeightField t = terrain;
  for (int row = 0; row < t.size_y; ++row) {
    for (int col = 0; col < t.size_x; ++col) {
      const double x = t.origin_x + (col + 0.5) * t.resolution, y = t.origin_y + (row + 0.5) * t.resolution;
      if (where(x, y)) {
        float& h = t.heights[static_cast<size_t>(row) * t.size_x + col];
        h = static_cast<float>(height(h));
      }
    }
  }
  return t;
}

TEST(PlanChecker, TheRealPlanPasses) {
  const World& w = TheWorld();
  ASSERT_EQ(w.report.status, planner::PlanStatus::kOk) << w.report.message;
  ASSERT_GT(w.plan.size(), 30u);
  Options options;
  options.start = w.report.start;
  options.goal = w.report.goal;
  const Report report = Check(w.plan, w.terrain, options);
  EXPECT_TRUE(report.ok()) << report.Summary();
  EXPECT_GT(report.checked_instants, 5 * w.plan.size());
  EXPECT_GE(report.min_clearance, Description().limits().min_clearance());
  EXPECT_GE(report.min_stability, Description().limits().stability_margin());
  EXPECT_GT(report.max_ground_clearance, 0.05);
  EXPECT_LE(report.max_ground_clearance, Description().limits().max_ground_clearance());
  // The same on the grid itself (HeightField::FromGrid around the plan).
  EXPECT_TRUE(CheckPlan(Description(), *w.grid, w.plan).ok());
}

TEST(PlanChecker, FootInTheAir) {
  Plan plan = TheWorld().plan;
  const int k = SteadyState(plan);
  MoveFoothold(plan, k, 1, {0, 0, 0.05});
  const Report r = Check(plan);
  EXPECT_TRUE(FailsFor(r, Reason::kFootInAir, "foot 1"));
}

TEST(PlanChecker, FootInsideTheTerrain) {
  Plan plan = TheWorld().plan;
  const int k = SteadyState(plan);
  MoveFoothold(plan, k, 4, {0, 0, -0.025});
  const Report r = Check(plan);
  EXPECT_TRUE(FailsOnlyFor(r, Reason::kFootInTerrain));
  EXPECT_NE(r.findings.front().message.find("foot 4"), std::string::npos) << r.findings.front().message;
}

TEST(PlanChecker, FootOnUnknownTerrain) {
  const World& w = TheWorld();
  const int k = SteadyState(w.plan);
  const Eigen::Vector3d f = w.plan[static_cast<size_t>(k)].feet[2];
  const HeightField holed = EditTerrain(w.terrain, [&](double x, double y) { return std::hypot(x - f.x(), y - f.y()) < 0.03; },
                                        [](float) { return NAN; });
  EXPECT_TRUE(FailsOnlyFor(Check(w.plan, holed), Reason::kFootOnUnknown));
}

TEST(PlanChecker, CentreOfMassOutsideTheSupportPolygon) {
  // In the first swing phase into state k the body is pushed 0.17 m forward (shifts with all
  // six feet down bring it there and back): the three standing feet no longer hold the CoM.
  Plan plan = TheWorld().plan;
  const int k = SteadyState(plan);
  auto& phases = plan[static_cast<size_t>(k)].phases;
  ASSERT_FALSE(phases[0].support[0]);  // tripod: LF, LR, RM swing first
  const Pose a = phases[0].body_start;
  Pose ahead = a;
  ahead.x += 0.17 * std::cos(a.yaw);
  ahead.y += 0.17 * std::sin(a.yaw);
  Phase there, back;
  there.support.fill(true);
  there.body_start = a;
  there.body_end = ahead;
  back.support.fill(true);
  back.body_start = ahead;
  back.body_end = a;
  phases[0].body_start = phases[0].body_end = ahead;
  phases.insert(phases.begin() + 1, back);
  phases.insert(phases.begin(), there);
  const Report r = Check(plan);
  EXPECT_TRUE(FailsOnlyFor(r, Reason::kUnstable));
  EXPECT_EQ(r.findings.front().state, k);
  EXPECT_EQ(r.findings.front().phase, 1);
}

TEST(PlanChecker, TooFewFeetInSupport) {
  // A fourth leg (LM) lifts during the first tripod swing into state k: two feet stand.
  Plan plan = TheWorld().plan;
  const int k = SteadyState(plan);
  Phase& ph = plan[static_cast<size_t>(k)].phases[0];
  ASSERT_TRUE(ph.support[1]);
  const Eigen::Vector3d f = plan[static_cast<size_t>(k - 1)].feet[1];
  ph.support[1] = false;
  ph.swing[1] = {f, f + Eigen::Vector3d(0, 0, 0.04), f};
  EXPECT_TRUE(FailsOnlyFor(Check(plan), Reason::kTooFewFeet));
}

TEST(PlanChecker, FootOutOfReach) {
  // A middle foot 0.25 m farther out, on the terrain there.
  const World& w = TheWorld();
  Plan plan = w.plan;
  const int k = SteadyState(plan);
  const Pose& b = plan[static_cast<size_t>(k)].body;
  const Eigen::Vector3d f = plan[static_cast<size_t>(k)].feet[1];
  const Eigen::Vector2d out = (f.head<2>() - Eigen::Vector2d(b.x, b.y)).normalized() * 0.25;
  const float h = w.terrain.At(w.terrain.Col(f.x() + out.x()), w.terrain.Row(f.y() + out.y()));
  ASSERT_FALSE(std::isnan(h));
  MoveFoothold(plan, k, 1, {out.x(), out.y(), h + Description().foot_radius() - f.z()});
  const Report r = Check(plan);
  EXPECT_TRUE(FailsFor(r, Reason::kOutOfReach, "out of reach"));
}

TEST(PlanChecker, JointBeyondItsLimit) {
  // A swing through a point 0.22 m above the femur joint and 3 cm out from it: within the
  // leg's reach, but knee up only with the femur beyond its upper limit (2.3 rad).
  Plan plan = TheWorld().plan;
  const int k = SteadyState(plan);
  const int leg = SwingingLeg(plan, k);
  size_t phase = 0;
  auto& w = SwingOf(plan, k, leg, &phase);
  const Phase& ph = plan[static_cast<size_t>(k)].phases[phase];
  const auto& d = Description().legs(leg);
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.linear() = (Eigen::AngleAxisd(ph.body_start.yaw, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(ph.body_start.pitch, Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(ph.body_start.roll, Eigen::Vector3d::UnitX())).toRotationMatrix();
  body.translation() = Eigen::Vector3d(ph.body_start.x, ph.body_start.y, ph.body_start.z);
  const double r = d.coxa_length() + 0.03;
  w[1] = body * Eigen::Vector3d(d.hip().x() + r * std::cos(d.mount_yaw()), d.hip().y() + r * std::sin(d.mount_yaw()), 0.22);
  const Report report = Check(plan);
  EXPECT_TRUE(FailsOnlyFor(report, Reason::kJointLimit));
  EXPECT_NE(report.findings.front().message.find("swing of leg " + std::to_string(leg)), std::string::npos)
      << report.findings.front().message;
}

// Whether (x, y) is at least `d` [m] (horizontally) from every leg of state k: from the segments
// hip -> foot, the ground projections of the legs.
bool ClearOfLegs(const State& s, double x, double y, double d) {
  const Eigen::Vector2d q(x, y);
  for (int leg = 0; leg < kLegs; ++leg) {
    const auto& h = Description().legs(leg).hip();
    const Eigen::Vector2d a(s.body.x + std::cos(s.body.yaw) * h.x() - std::sin(s.body.yaw) * h.y(),
                            s.body.y + std::sin(s.body.yaw) * h.x() + std::cos(s.body.yaw) * h.y());
    const Eigen::Vector2d e = s.feet[static_cast<size_t>(leg)].head<2>() - a;
    const double t = std::clamp((q - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    if ((a + t * e - q).norm() < d) return false;
  }
  return true;
}

// The body through an obstacle under state k that no leg of state k comes near: that stance
// fails for the body's collision only; the whole plan fails with the body's collision at state
// k among its findings (walking over the obstacle, the hips and coxae pass it too: they hang
// just 13 mm above the body's underside; and feet of other states may stand where it is).
void ExpectBodyCollision(const HeightField& terrain, int k) {
  const Plan& plan = TheWorld().plan;
  EXPECT_TRUE(FailsOnlyFor(Check({plan[static_cast<size_t>(k)]}, terrain), Reason::kBodyCollision));
  Options all;
  all.max_findings = 100000;
  const Report r = Check(plan, terrain, all);
  bool at_k = false;
  for (const Finding& f : r.findings) at_k |= f.reason == Reason::kBodyCollision && f.state == k && f.phase == -1;
  EXPECT_TRUE(at_k) << r.Summary().substr(0, 2000);
}

TEST(PlanChecker, BodyThroughAWall) {
  // A 1 m high, 3 cm thin wall along the body's axis under state k, between its legs.
  const World& w = TheWorld();
  const int k = SteadyState(w.plan);
  const State& s = w.plan[static_cast<size_t>(k)];
  size_t cells = 0;
  const HeightField walled = EditTerrain(w.terrain, [&](double x, double y) {
    const Eigen::Vector2d p = ToBody(s.body, x, y);
    const bool wall = std::abs(p.y()) < 0.015 && std::abs(p.x()) < 0.12 && ClearOfLegs(s, x, y, 0.05);
    cells += wall;
    return wall;
  }, [](float h) { return h + 1.0; });
  EXPECT_GT(cells, 20u);
  ExpectBodyCollision(walled, k);
}

TEST(PlanChecker, BodyThroughATrunk) {
  // A tree trunk of 3 cm radius, 1.5 m high, through the body centre of state k.
  const World& w = TheWorld();
  const int k = SteadyState(w.plan);
  const State& s = w.plan[static_cast<size_t>(k)];
  const HeightField trunk = EditTerrain(w.terrain, [&](double x, double y) {
    return std::hypot(x - s.body.x, y - s.body.y) < 0.03 && ClearOfLegs(s, x, y, 0.05);
  }, [](float h) { return h + 1.5; });
  ExpectBodyCollision(trunk, k);
}

TEST(PlanChecker, SwingThatCollides) {
  // A swing dragged along the ground: straight from lift-off to touch-down.
  Plan plan = TheWorld().plan;
  const int k = SteadyState(plan);
  const int leg = SwingingLeg(plan, k);
  auto& w = SwingOf(plan, k, leg);
  w = {w.front(), w.back()};
  const Report r = Check(plan);
  EXPECT_TRUE(FailsOnlyFor(r, Reason::kSwingCollision));
  EXPECT_NE(r.findings.front().message.find("swing of leg " + std::to_string(leg) + " foot"), std::string::npos)
      << r.findings.front().message;
}

TEST(PlanChecker, StepHigherThanMaxStepHeight) {
  // The real plan's steps (lift-off to touch-down heights of one leg, up to a few cm on this
  // pavement) checked for a robot that can step at most 5 mm: exactly the swings higher than
  // that fail, for their step height only.
  const World& w = TheWorld();
  robot::RobotDescription timid = Description();
  timid.mutable_limits()->set_max_step_height(0.005);
  size_t higher = 0;
  for (const State& s : w.plan) {
    for (const Phase& ph : s.phases) {
      for (const auto& sw : ph.swing) higher += sw.size() >= 2 && std::abs(sw.back().z() - sw.front().z()) > 0.005 + 1e-6;
    }
  }
  ASSERT_GT(higher, 10u);
  const Report r = CheckPlan(timid, w.terrain, w.plan);
  EXPECT_TRUE(FailsOnlyFor(r, Reason::kStepTooHigh));
  EXPECT_EQ(r.counts[static_cast<size_t>(Reason::kStepTooHigh)], higher);
  // A foothold of the plan 12 cm up in the air: the robot would step 12 cm up there and down
  // again (more than Messor's 10 cm), onto nothing; lifting off there the leg also needs to
  // bend beyond its limits.
  Plan plan = w.plan;
  const int k = SteadyState(plan);
  MoveFoothold(plan, k, SwingingLeg(plan, k), {0, 0, 0.12});
  const Report raised = Check(plan);
  EXPECT_TRUE(raised.Has(Reason::kStepTooHigh) && raised.Has(Reason::kFootInAir)) << raised.Summary();
  for (Reason reason : raised.Reasons()) {
    EXPECT_TRUE(reason == Reason::kStepTooHigh || reason == Reason::kFootInAir || reason == Reason::kJointLimit)
        << raised.Summary();
  }
  EXPECT_EQ(raised.counts[static_cast<size_t>(Reason::kStepTooHigh)], 2u);  // up and down
}

TEST(PlanChecker, BodyHigherAboveTheGroundThanMaxGroundClearance) {
  // A 35 cm deep pit under the body at state k (its footprint + 2 cm): the body's underside is then more than
  // max_ground_clearance (0.29 m) above the terrain below it. That stance fails for this only;
  // the whole plan for it at state k too (and for feet of other states over the pit).
  const World& w = TheWorld();
  const int k = SteadyState(w.plan);
  const Pose b = w.plan[static_cast<size_t>(k)].body;
  const auto& body = Description().body();
  const HeightField pit = EditTerrain(w.terrain, [&](double x, double y) {
    const Eigen::Vector2d p = ToBody(b, x, y);
    return std::abs(p.x()) < 0.5 * body.length() + 0.02 && std::abs(p.y()) < 0.5 * body.width() + 0.02;
  }, [](float h) { return h - 0.35; });
  const Report stance = Check({w.plan[static_cast<size_t>(k)]}, pit);
  EXPECT_TRUE(FailsOnlyFor(stance, Reason::kGroundClearance));
  EXPECT_GT(stance.max_ground_clearance, Description().limits().max_ground_clearance());
  EXPECT_NEAR(stance.max_ground_clearance, GroundClearance(Description(), w.terrain, b) + 0.35, 0.02);
  Options all;
  all.max_findings = 100000;
  const Report r = Check(w.plan, pit, all);
  bool at_k = false;
  for (const Finding& f : r.findings) at_k |= f.reason == Reason::kGroundClearance && f.state == k && f.phase == -1;
  EXPECT_TRUE(at_k) << r.Summary().substr(0, 2000);
}

TEST(PlanChecker, TeleportBetweenStates) {
  // Three states cut out of the middle: the robot jumps from state k-1 to k+3.
  Plan plan = TheWorld().plan;
  const int k = SteadyState(plan);
  plan.erase(plan.begin() + k, plan.begin() + k + 3);
  const Report r = Check(plan);
  EXPECT_TRUE(FailsOnlyFor(r, Reason::kTeleport));
  EXPECT_EQ(r.findings.front().state, k);
  EXPECT_NE(r.Summary().find("from the previous state > max_step"), std::string::npos) << r.Summary();
}

TEST(PlanChecker, StartAndGoalOfTheRequest) {
  const World& w = TheWorld();
  Options options;
  options.start = w.report.start + Eigen::Vector3d(0.3, 0, 0);
  EXPECT_TRUE(FailsOnlyFor(Check(w.plan, w.terrain, options), Reason::kStartMismatch));
  options.start.reset();
  options.goal = w.report.goal + Eigen::Vector3d(0, 0, 0.5);
  EXPECT_TRUE(FailsOnlyFor(Check(w.plan, w.terrain, options), Reason::kGoalNotReached));
}

TEST(PlanChecker, MalformedPlansAndDescriptions) {
  EXPECT_TRUE(FailsOnlyFor(Check({}), Reason::kMalformed));
  Plan plan = TheWorld().plan;
  plan[5].feet[3].x() = NAN;
  EXPECT_TRUE(Check(plan).Has(Reason::kMalformed));
  robot::RobotDescription five = Description();
  five.mutable_legs()->RemoveLast();
  try {
    CheckPlan(five, TheWorld().terrain, TheWorld().plan);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("5 legs, expected 6"), std::string::npos) << e.what();
  }
}

// ---- The checker's own inverse kinematics against terrain_robot's ----

TEST(CheckerKinematics, ForwardKinematicsMatchesTheRobotModel) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  for (int leg = 0; leg < kLegs; ++leg) {
    const LegModel mine(Description().legs(leg));
    for (int i = 0; i < 200; ++i) {
      const Joints q{u(rng), u(rng), u(rng)};
      const robot::LegPoints theirs = Messor().leg(leg).Points({q.q1, q.q2, q.q3});
      const LegChain c = mine.Chain(q);
      EXPECT_LT((c.femur_joint - theirs.femur_joint).norm(), 1e-12);
      EXPECT_LT((c.knee - theirs.knee).norm(), 1e-12);
      EXPECT_LT((c.foot - theirs.foot).norm(), 1e-12);
    }
  }
}

TEST(CheckerKinematics, InverseAgreesWithTheRobotModelOnReachablePoints) {
  // Random foot targets around each hip: wherever terrain_robot finds a knee-up solution
  // within the limits with a margin, the checker finds the same joint angles; where it says
  // out of reach with a margin, so does the checker.
  // 250 targets per leg; 50 under AddressSanitizer, where each costs ~70 ms (1.8 ms in Release):
  // the same code paths, a sixth of the 106 s.
  const int per_leg = terrain::testing::kUnderAddressSanitizer ? 50 : 250;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int reachable = 0, unreachable = 0, limits_agree = 0, limits = 0;
  for (int leg = 0; leg < kLegs; ++leg) {
    const robot::LegKinematics& theirs = Messor().leg(leg);
    const LegModel mine(Description().legs(leg));
    for (int i = 0; i < per_leg; ++i) {
      const Eigen::Vector3d target = theirs.hip() + Eigen::Vector3d(0.36 * u(rng), 0.36 * u(rng), 0.3 * u(rng));
      const robot::IkResult expected = theirs.Inverse(target);
      const double margin = theirs.KinematicMargin(target);
      const IkSolution got = mine.Solve(target);
      if (expected.status == robot::IkStatus::kOk && margin > 2e-3) {
        ++reachable;
        ASSERT_EQ(got.status, IkStatus::kOk) << "leg " << leg << " target " << target.transpose();
        EXPECT_NEAR(got.q.q1, expected.angles.coxa, 1e-6);
        EXPECT_NEAR(got.q.q2, expected.angles.femur, 1e-6);
        EXPECT_NEAR(got.q.q3, expected.angles.tibia, 1e-6);
        // A warm start elsewhere finds the same solution.
        const Joints warm{0.5, -0.5, -2.0};
        const IkSolution again = mine.Solve(target, &warm);
        EXPECT_NEAR(again.q.q1, expected.angles.coxa, 1e-6);
        EXPECT_NEAR(again.q.q3, expected.angles.tibia, 1e-6);
      } else if (expected.status == robot::IkStatus::kOutOfReach && margin < -2e-3) {
        ++unreachable;
        EXPECT_EQ(got.status, IkStatus::kOutOfReach) << "leg " << leg << " target " << target.transpose();
      } else if (expected.status == robot::IkStatus::kJointLimit) {
        ++limits;
        limits_agree += got.status == IkStatus::kJointLimit;
      }
    }
  }
  EXPECT_GT(reachable, 200 * per_leg / 250);
  EXPECT_GT(unreachable, 200 * per_leg / 250);
  EXPECT_GT(limits, 20 * per_leg / 250);
  EXPECT_GE(limits_agree, limits * 95 / 100) << limits_agree << " of " << limits;
  std::cout << reachable << " reachable and " << unreachable << " unreachable targets agree; " << limits_agree
            << " of " << limits << " joint-limit verdicts\n";
}

// ---- The JSON plan and terrain-plan-check ----

std::string Json(const planner::PlanReport& report) { return planner::PlanToJson(report, TheWorld().grid->catalogue()); }

TEST(PlanJson, TheJsonPlanParsesToTheSamePlan) {
  const World& w = TheWorld();
  const PlanFile file = ParsePlanJson(Json(w.report));
  EXPECT_EQ(file.status, "ok");
  ASSERT_EQ(file.plan.size(), w.plan.size());
  for (size_t i = 0; i < w.plan.size(); ++i) {
    EXPECT_EQ(file.plan[i].body.x, w.plan[i].body.x);
    EXPECT_EQ(file.plan[i].feet[4], w.plan[i].feet[4]);
    ASSERT_EQ(file.plan[i].phases.size(), w.plan[i].phases.size());
    for (size_t p = 0; p < w.plan[i].phases.size(); ++p) {
      EXPECT_EQ(file.plan[i].phases[p].body_end.yaw, w.plan[i].phases[p].body_end.yaw);
      EXPECT_EQ(file.plan[i].phases[p].swing, w.plan[i].phases[p].swing);
    }
  }
  EXPECT_TRUE(CheckPlanFile(Description(), w.terrain, file).ok());
  PlanFile longer = file;
  longer.length_m += 0.5;
  EXPECT_TRUE(FailsOnlyFor(CheckPlanFile(Description(), w.terrain, longer), Reason::kReportMismatch));
  EXPECT_THROW(ParsePlanJson("{\"status\": \"ok\"}"), std::invalid_argument);
  try {
    ParsePlanJson("[1, 2]");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected an object"), std::string::npos) << e.what();
  }
}

class PlanCheckCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::path(::testing::TempDir()) / "plan_check_cli");
    fs::create_directories(*dir_);
    raster::WriteRaster((*dir_ / "gt").string(), TheWorld().raster);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Write(const std::string& name, const std::string& text) {
    const std::string path = (*dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  static int Run(const std::vector<std::string>& extra, std::string* out, std::string* err) {
    std::vector<std::string> argv = {testing::BinDir() + "/terrain-plan-check", "--grid", (*dir_ / "gt").string()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return testing::RunCommand(argv, out, err);
  }
  static fs::path* dir_;
};
fs::path* PlanCheckCli::dir_ = nullptr;

TEST_F(PlanCheckCli, ExitStatusAndReasons) {
  std::string out, err;
  const std::string good = Write("good.json", Json(TheWorld().report));
  EXPECT_EQ(Run({"--plan", good}, &out, &err), 0) << out << err;
  EXPECT_NE(out.find("ok ("), std::string::npos) << out;
  EXPECT_EQ(Run({"--plan", good, "--json"}, &out, &err), 0) << err;
  const nlohmann::json ok = nlohmann::json::parse(out);
  EXPECT_TRUE(ok["ok"].get<bool>());
  EXPECT_EQ(ok["states"].get<size_t>(), TheWorld().plan.size());

  // Three states and their transitions cut out: a teleport.
  nlohmann::json cut = nlohmann::json::parse(Json(TheWorld().report));
  auto& states = cut["states"];
  auto& transitions = cut["transitions"];
  states.erase(states.begin() + 20, states.begin() + 23);
  transitions.erase(transitions.begin() + 19, transitions.begin() + 22);
  for (size_t i = 0; i < transitions.size(); ++i) {
    transitions[i]["from"] = i;
    transitions[i]["to"] = i + 1;
  }
  const std::string bad = Write("teleport.json", cut.dump());
  EXPECT_EQ(Run({"--plan", bad}, &out, &err), 1) << out << err;
  EXPECT_NE(out.find("teleport: state 20"), std::string::npos) << out;
  EXPECT_EQ(Run({"--plan", bad, "--json"}, &out, &err), 1);
  const nlohmann::json rejected = nlohmann::json::parse(out);
  EXPECT_FALSE(rejected["ok"].get<bool>());
  EXPECT_GT(rejected["reasons"]["teleport"].get<int>(), 0);
  // length_m no longer matches either.
  EXPECT_GT(rejected["reasons"]["report_mismatch"].get<int>(), 0);

  // A failed plan is never accepted.
  nlohmann::json failed = {{"status", "no_path"}, {"message", "goal not reachable"},
                           {"start", {1, 2, 0}}, {"goal", {3, 4, 0}}};
  EXPECT_EQ(Run({"--plan", Write("failed.json", failed.dump())}, &out, &err), 1);
  EXPECT_NE(out.find("plan_status"), std::string::npos) << out;
  EXPECT_NE(out.find("goal not reachable"), std::string::npos) << out;

  // Bad input: exit 2 with the reason.
  EXPECT_EQ(Run({"--plan", Write("broken.json", "{not json")}, &out, &err), 2);
  EXPECT_NE(err.find("not JSON"), std::string::npos) << err;
  EXPECT_EQ(Run({"--plan", (*dir_ / "missing.json").string()}, &out, &err), 2);
  EXPECT_NE(err.find("cannot read"), std::string::npos) << err;
  EXPECT_EQ(Run({}, &out, &err), 2);
}

}  // namespace
}  // namespace plan_check
}  // namespace terrain
