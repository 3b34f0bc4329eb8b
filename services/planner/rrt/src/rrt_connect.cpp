#include "terrain/rrt/rrt_connect.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/datastructures/NearestNeighborsGNAT.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/util/Console.h>

namespace terrain {
namespace rrt {

namespace ob = ompl::base;

// ---- CorridorSampler ----

CorridorSampler::CorridorSampler(double min_x, double min_y, double max_x, double max_y,
                                 std::vector<Eigen::Vector2d> guidance, const RrtOptions& options)
    : min_x_(min_x), min_y_(min_y), max_x_(max_x), max_y_(max_y), guidance_(std::move(guidance)),
      bias_(options.bias_probability()), sigma_(options.corridor_sigma()),
      yaw_sigma_(options.corridor_yaw_sigma()), rng_(options.seed()) {
  arc_.push_back(0.0);
  for (size_t i = 1; i < guidance_.size(); ++i) {
    arc_.push_back(arc_.back() + (guidance_[i] - guidance_[i - 1]).norm());
  }
}

Pose2 CorridorSampler::Sample() {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Pose2 p;
  if (guidance_.size() >= 2 && arc_.back() > 1e-9 && u01(rng_) < bias_) {
    const double s = u01(rng_) * arc_.back();
    const size_t i = std::min<size_t>(
        static_cast<size_t>(std::upper_bound(arc_.begin(), arc_.end(), s) - arc_.begin()),
        arc_.size() - 1);
    const size_t i0 = i == 0 ? 0 : i - 1;
    const Eigen::Vector2d a = guidance_[i0], b = guidance_[std::max<size_t>(i, 1)];
    const double len = std::max((b - a).norm(), 1e-9);
    const Eigen::Vector2d dir = (b - a) / len;
    const Eigen::Vector2d normal(-dir.y(), dir.x());
    const double t = std::clamp((s - arc_[i0]) / len, 0.0, 1.0);
    std::normal_distribution<double> across(0.0, sigma_);
    std::normal_distribution<double> yaw(0.0, yaw_sigma_);
    const Eigen::Vector2d q = a + t * (b - a) + across(rng_) * normal;
    p.x = std::clamp(q.x(), min_x_, max_x_);
    p.y = std::clamp(q.y(), min_y_, max_y_);
    p.yaw = WrapAngle(std::atan2(dir.y(), dir.x()) + yaw(rng_));
    return p;
  }
  p.x = min_x_ + u01(rng_) * (max_x_ - min_x_);
  p.y = min_y_ + u01(rng_) * (max_y_ - min_y_);
  p.yaw = -M_PI + u01(rng_) * 2.0 * M_PI;
  return p;
}

// ---- LeggedRrtConnect ----

struct LeggedRrtConnect::Motion {
  RobotState state;
  Transition transition;  // start tree: parent -> this; goal tree: this -> parent
  Motion* parent = nullptr;
};

struct LeggedRrtConnect::Tree {
  bool is_start = true;
  std::vector<std::unique_ptr<Motion>> motions;
  std::unique_ptr<ompl::NearestNeighborsGNAT<Motion*>> nn;
};

LeggedRrtConnect::LeggedRrtConnect(const ob::SpaceInformationPtr& si, const MotionModel& model,
                                   const TerrainModel& terrain, const RrtOptions& options,
                                   std::unique_ptr<CorridorSampler> sampler)
    : ob::Planner(si, "LeggedRRTConnect"), model_(model), terrain_(terrain), options_(options),
      sampler_(std::move(sampler)) {
  specs_.recognizedGoal = ob::GOAL_STATE;
  specs_.directed = true;
  clear();
}

LeggedRrtConnect::~LeggedRrtConnect() = default;

double LeggedRrtConnect::Distance(const Motion* a, const Motion* b) const {
  const double dx = a->state.body.x - b->state.body.x, dy = a->state.body.y - b->state.body.y;
  const double dyaw = options_.yaw_weight() * WrapAngle(a->state.body.yaw - b->state.body.yaw);
  return std::sqrt(dx * dx + dy * dy + dyaw * dyaw);
}

void LeggedRrtConnect::clear() {
  Planner::clear();
  for (auto* t : {&start_tree_, &goal_tree_}) {
    *t = std::make_unique<Tree>();
    (*t)->nn = std::make_unique<ompl::NearestNeighborsGNAT<Motion*>>();
    (*t)->nn->setDistanceFunction([this](Motion* const& a, Motion* const& b) { return Distance(a, b); });
  }
  start_tree_->is_start = true;
  goal_tree_->is_start = false;
  plan_.clear();
  iterations_ = 0;
  node_limit_hit_ = false;
}

size_t LeggedRrtConnect::node_count() const {
  return start_tree_->motions.size() + goal_tree_->motions.size();
}

void LeggedRrtConnect::setStates(const RobotState& start, const RobotState& goal) {
  start_ = start;
  goal_ = goal;
  have_states_ = true;
}

LeggedRrtConnect::Motion* LeggedRrtConnect::AddMotion(Tree& tree, RobotState state,
                                                      Transition transition, Motion* parent) {
  auto m = std::make_unique<Motion>();
  m->state = std::move(state);
  m->transition = std::move(transition);
  m->parent = parent;
  Motion* raw = m.get();
  tree.motions.push_back(std::move(m));
  tree.nn->add(raw);
  return raw;
}

void LeggedRrtConnect::BuildPlan(Motion* start_side, Motion* goal_side, Transition connection) {
  std::vector<Motion*> chain;
  for (Motion* m = start_side; m; m = m->parent) chain.push_back(m);
  std::reverse(chain.begin(), chain.end());
  plan_.clear();
  for (Motion* m : chain) plan_.push_back({m->state, m->transition});
  // Goal side: the transition into goal_side is `connection`; into its parent, goal_side's own.
  Transition into = std::move(connection);
  for (Motion* m = goal_side; m; m = m->parent) {
    plan_.push_back({m->state, std::move(into)});
    into = m->transition;
  }
  plan_.front().transition.phases.clear();

  // The SE2 solution path for OMPL users.
  auto path = std::make_shared<ompl::geometric::PathGeometric>(si_);
  for (const PlanStep& step : plan_) {
    ob::State* s = si_->allocState();
    auto* se2 = s->as<ob::SE2StateSpace::StateType>();
    se2->setXY(step.state.body.x, step.state.body.y);
    se2->setYaw(step.state.body.yaw);
    path->append(s);
    si_->freeState(s);
  }
  if (pdef_) pdef_->addSolutionPath(path, false, 0.0, getName());
}

ob::PlannerStatus LeggedRrtConnect::solve(const ob::PlannerTerminationCondition& ptc) {
  if (!have_states_) return ob::PlannerStatus::INVALID_START;
  clear();
  AddMotion(*start_tree_, start_, {}, nullptr);
  AddMotion(*goal_tree_, goal_, {}, nullptr);
  const double step = model_.max_step(), yaw_step = model_.max_yaw_step();
  auto within_step = [&](const RobotState& a, const RobotState& b) {
    return std::hypot(a.body.x - b.body.x, a.body.y - b.body.y) <= step + 1e-9 &&
           std::abs(WrapAngle(a.body.yaw - b.body.yaw)) <= yaw_step + 1e-9;
  };
  // Direct connection of the two roots.
  if (within_step(start_, goal_)) {
    if (auto tr = model_.MakeTransition(terrain_, start_, goal_)) {
      BuildPlan(start_tree_->motions.front().get(), goal_tree_->motions.front().get(), std::move(*tr));
      return ob::PlannerStatus::EXACT_SOLUTION;
    }
  }
  Tree* ta = start_tree_.get();
  Tree* tb = goal_tree_.get();
  Motion query;
  while (!ptc) {
    if (node_count() >= static_cast<size_t>(options_.max_nodes())) {
      node_limit_hit_ = true;
      return ob::PlannerStatus::TIMEOUT;
    }
    ++iterations_;
    const Pose2 target = sampler_->Sample();
    query.state.body.x = target.x;
    query.state.body.y = target.y;
    query.state.body.yaw = target.yaw;
    Motion* near = ta->nn->nearest(&query);
    auto ext = model_.Extend(terrain_, near->state, target, ta->is_start);
    if (ext) {
      Motion* added = AddMotion(*ta, std::move(ext->state), std::move(ext->transition), near);
      // CONNECT: grow the other tree toward the new node.
      Motion* nb = tb->nn->nearest(added);
      const Pose2 goal_pose{added->state.body.x, added->state.body.y, added->state.body.yaw};
      while (!ptc) {
        if (within_step(nb->state, added->state)) {
          // Exact meeting of the two trees: direct transition between the full states.
          std::optional<Transition> tr =
              ta->is_start ? model_.MakeTransition(terrain_, added->state, nb->state)
                           : model_.MakeTransition(terrain_, nb->state, added->state);
          if (tr) {
            if (ta->is_start) BuildPlan(added, nb, std::move(*tr));
            else BuildPlan(nb, added, std::move(*tr));
            return ob::PlannerStatus::EXACT_SOLUTION;
          }
          break;
        }
        auto next = model_.Extend(terrain_, nb->state, goal_pose, tb->is_start);
        if (!next) break;
        nb = AddMotion(*tb, std::move(next->state), std::move(next->transition), nb);
        if (node_count() >= static_cast<size_t>(options_.max_nodes())) break;
      }
    }
    std::swap(ta, tb);
  }
  return ob::PlannerStatus::TIMEOUT;
}

// ---- helpers ----

Window PlanningWindow(const std::vector<Eigen::Vector2d>& points, double margin) {
  Window w{1e300, 1e300, -1e300, -1e300};
  for (const Eigen::Vector2d& p : points) {
    w.min_x = std::min(w.min_x, p.x());
    w.min_y = std::min(w.min_y, p.y());
    w.max_x = std::max(w.max_x, p.x());
    w.max_y = std::max(w.max_y, p.y());
  }
  w.min_x -= margin;
  w.min_y -= margin;
  w.max_x += margin;
  w.max_y += margin;
  return w;
}

RrtResult PlanRrtConnect(const MotionModel& model, const TerrainModel& terrain,
                         const RrtRequest& request, const RrtOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  RrtResult result;
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  // Sampling box: start, goal and guidance with the margin, inside the terrain window minus
  // the robot's reach (so candidate footholds stay inside the window).
  std::vector<Eigen::Vector2d> pts = request.guidance;
  pts.emplace_back(request.start.body.x, request.start.body.y);
  pts.emplace_back(request.goal.body.x, request.goal.body.y);
  Window w = PlanningWindow(pts, options.bounds_margin());
  w.min_x = std::max(w.min_x, terrain.min_x());
  w.min_y = std::max(w.min_y, terrain.min_y());
  w.max_x = std::min(w.max_x, terrain.max_x());
  w.max_y = std::min(w.max_y, terrain.max_y());
  if (!(w.max_x > w.min_x && w.max_y > w.min_y)) {
    result.status = PlanStatus::kInvalidStart;
    return result;
  }
  auto space = std::make_shared<ob::SE2StateSpace>();
  ob::RealVectorBounds bounds(2);
  bounds.setLow(0, w.min_x);
  bounds.setHigh(0, w.max_x);
  bounds.setLow(1, w.min_y);
  bounds.setHigh(1, w.max_y);
  space->setBounds(bounds);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker([](const ob::State*) { return true; });  // EXTEND checks states
  si->setup();
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  {
    ob::ScopedState<ob::SE2StateSpace> s(space), g(space);
    s->setXY(request.start.body.x, request.start.body.y);
    s->setYaw(request.start.body.yaw);
    g->setXY(request.goal.body.x, request.goal.body.y);
    g->setYaw(request.goal.body.yaw);
    pdef->setStartAndGoalStates(s, g, options.goal_tolerance());
  }
  auto planner = std::make_shared<LeggedRrtConnect>(
      si, model, terrain, options,
      std::make_unique<CorridorSampler>(w.min_x, w.min_y, w.max_x, w.max_y, request.guidance, options));
  planner->setProblemDefinition(pdef);
  planner->setStates(request.start, request.goal);
  const double limit = request.time_limit > 0 ? request.time_limit : options.time_limit();
  const std::atomic<bool>* cancel = request.cancel;
  ob::PlannerTerminationCondition ptc = ob::plannerOrTerminationCondition(
      ob::timedPlannerTerminationCondition(limit),
      ob::PlannerTerminationCondition([cancel] { return cancel && cancel->load(); }));
  const TerrainQueryStats before = terrain.stats();
  const ob::PlannerStatus status = planner->solve(ptc);
  const TerrainQueryStats& after = terrain.stats();
  result.terrain_stats.fcl_box_queries = after.fcl_box_queries - before.fcl_box_queries;
  result.terrain_stats.fcl_capsule_queries = after.fcl_capsule_queries - before.fcl_capsule_queries;
  result.terrain_stats.prechecks_passed = after.prechecks_passed - before.prechecks_passed;
  result.terrain_stats.foot_features_computed = after.foot_features_computed - before.foot_features_computed;
  result.iterations = planner->iterations();
  result.nodes = planner->node_count();
  if (status == ob::PlannerStatus::EXACT_SOLUTION) {
    result.status = PlanStatus::kOk;
    result.steps = planner->plan();
  } else if (cancel && cancel->load()) {
    result.status = PlanStatus::kCancelled;
  } else if (planner->node_limit_hit()) {
    result.status = PlanStatus::kNoPath;
  } else {
    result.status = PlanStatus::kTimeout;
  }
  result.planning_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace rrt
}  // namespace terrain
