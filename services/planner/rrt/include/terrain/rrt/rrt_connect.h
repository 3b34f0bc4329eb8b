#pragma once
// RRT-Connect over the full hexapod state (paper section 5, ref. [26]) as an OMPL Planner:
// two trees (rooted at the start and at the goal full state) grown alternately toward
// samples with the legged EXTEND (MotionModel::Extend, which computes footholds and posture;
// OMPL's MotionValidator could not alter states), then CONNECT of the other tree toward the
// new node. The trees meet when a node of one tree is within one EXTEND of the other tree's
// new node and the direct transition between the two full states is valid.
//
// OMPL machinery used: SE2 state space (x, y, yaw) for bounds and the solution path in the
// ProblemDefinition, NearestNeighborsGNAT over the metric sqrt(dx^2 + dy^2 + (w dyaw)^2),
// PlannerTerminationCondition (time limit OR cancel flag), PlannerStatus.
// Sampling: seeded std::mt19937_64; with probability p near the guidance polyline (Gaussian
// across it, yaw around its direction), uniform in the bounding box otherwise.
#include <atomic>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include <ompl/base/Planner.h>

#include "services/planner/rrt/rrt_options.pb.h"
#include "terrain/rrt/motion_model.h"
#include "terrain/rrt/state.h"
#include "terrain/rrt/terrain_model.h"

namespace terrain {
namespace rrt {

// Sampler of (x, y, yaw) targets, biased toward a guidance polyline.
class CorridorSampler {
 public:
  // Box [min_x, max_x] x [min_y, max_y] [m]; guidance [m] may be empty (uniform sampling).
  CorridorSampler(double min_x, double min_y, double max_x, double max_y,
                  std::vector<Eigen::Vector2d> guidance, const RrtOptions& options);
  Pose2 Sample();

 private:
  double min_x_, min_y_, max_x_, max_y_;
  std::vector<Eigen::Vector2d> guidance_;
  std::vector<double> arc_;  // cumulative length [m]
  double bias_, sigma_, yaw_sigma_;
  std::mt19937_64 rng_;
};

// Custom RRT-Connect. setup() must have been called on the SpaceInformation.
class LeggedRrtConnect : public ompl::base::Planner {
 public:
  LeggedRrtConnect(const ompl::base::SpaceInformationPtr& si, const MotionModel& model,
                   const TerrainModel& terrain, const RrtOptions& options,
                   std::unique_ptr<CorridorSampler> sampler);
  ~LeggedRrtConnect() override;

  // The full start and goal states (already validated stances).
  void setStates(const RobotState& start, const RobotState& goal);
  ompl::base::PlannerStatus solve(const ompl::base::PlannerTerminationCondition& ptc) override;
  void clear() override;

  // After an exact solution: the plan from start to goal (steps[0] = start).
  const std::vector<PlanStep>& plan() const { return plan_; }
  uint64_t iterations() const { return iterations_; }
  size_t node_count() const;
  bool node_limit_hit() const { return node_limit_hit_; }

 private:
  struct Motion;
  struct Tree;
  double Distance(const Motion* a, const Motion* b) const;
  Motion* AddMotion(Tree& tree, RobotState state, Transition transition, Motion* parent);
  void BuildPlan(Motion* start_side, Motion* goal_side, Transition connection);

  const MotionModel& model_;
  const TerrainModel& terrain_;
  RrtOptions options_;
  std::unique_ptr<CorridorSampler> sampler_;
  std::unique_ptr<Tree> start_tree_, goal_tree_;
  RobotState start_, goal_;
  bool have_states_ = false;
  std::vector<PlanStep> plan_;
  uint64_t iterations_ = 0;
  bool node_limit_hit_ = false;
};

struct RrtRequest {
  RobotState start;
  RobotState goal;
  std::vector<Eigen::Vector2d> guidance;  // [m]; may be empty
  double time_limit = 0;                  // [s]; <= 0: options.time_limit
  const std::atomic<bool>* cancel = nullptr;
};

struct RrtResult {
  PlanStatus status = PlanStatus::kNoPath;
  std::vector<PlanStep> steps;  // steps[0] = start (empty transition)
  uint64_t iterations = 0;
  size_t nodes = 0;
  double planning_time_s = 0;  // [s]
  TerrainQueryStats terrain_stats;  // clearance pre-checks / FCL queries of this run
};

// Window of terrain a planning run between the poses (and guidance) needs [m].
struct Window {
  double min_x, min_y, max_x, max_y;
};
Window PlanningWindow(const std::vector<Eigen::Vector2d>& points, double margin);

// One RRT-Connect run between two full states on a prepared terrain model.
RrtResult PlanRrtConnect(const MotionModel& model, const TerrainModel& terrain,
                         const RrtRequest& request, const RrtOptions& options);

}  // namespace rrt
}  // namespace terrain
