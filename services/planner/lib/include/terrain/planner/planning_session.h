#pragma once
// One place that turns a plan query into a plan report over an elevation grid: the planning
// area, the cost map, the A* (and, with the lower tier, the guided RRT). Used by `terrain plan`
// and by the terrain-planner service, so both give the same answers.
#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "services/planner/lib/planner_options.pb.h"
#include "services/planner/rrt/rrt_options.pb.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/planner/astar.h"
#include "terrain/planner/feasibility.h"
#include "terrain/robot/robot.h"
#include "terrain/rrt/guided_rrt.h"

namespace terrain {
namespace planner {

struct PlanQuery {
  std::string id;
  Eigen::Vector3d start{0, 0, 0};  // x, y [m], yaw [rad]
  Eigen::Vector3d goal{0, 0, 0};   // x, y [m], yaw [rad]
  // Method B of Table 1: geometry only. No class enters the cost, the rejection or the lower
  // tier (its terrain models hold no labels); with PlannerOptions.astar.semantic_rejection
  // the A* still rejects the non-negotiable classes by label.
  bool geometric_only = false;
  std::map<uint8_t, double> weight_overrides;  // class id -> w_i
  double time_limit_s = 0;         // [s], 0 = options
  bool full_plan = true;           // lower tier too: guided RRT over the 24-D state
  // Progress of the lower tier (iterations, distance covered of the A* path).
  rrt::ProgressFn progress;
};

struct PlanReport {
  std::string id;
  PlanStatus status = PlanStatus::kInvalidRequest;
  std::string message;
  Eigen::Vector3d start{0, 0, 0}, goal{0, 0, 0};
  bool geometric_only = false;
  bool semantic_rejection = false;    // geometric_only with astar.semantic_rejection
  std::vector<Eigen::Vector2d> path;  // coarse path [m]
  PathStatistics statistics;          // length, mean omega, P(class) along the path
  double planning_time_s = 0;         // [s] whole request
  double cost_map_time_s = 0;         // [s] of which building the cost map
  size_t astar_expanded = 0;
  double astar_cost = 0;
  // Lower tier (full_plan): the full robot states with the transitions between them.
  bool full_plan = false;
  double coarse_length_m = 0;             // [m] A* path
  PathStatistics coarse_statistics;       // of the A* path (statistics: of the full plan)
  std::vector<rrt::PlanStep> steps;       // steps[0] = start state
  rrt::GuidedResult rrt;                  // statistics of the guided RRT (steps moved out)
  std::string failed_tier;                // "astar" or "rrt" when status != ok
};

class PlanningSession {
 public:
  // Validates the options (class names against the catalogue) and trains the feasibility
  // predictor when enabled. Throws std::invalid_argument naming the problem.
  PlanningSession(const PlannerOptions& options, const robot::Robot& robot, double area_margin_m = 2.0,
                  const rrt::GuidedRrtOptions& rrt_options = rrt::GuidedRrtOptions());

  // Plans on `grid`; never throws for a bad query (status kInvalidRequest with a message).
  PlanReport Plan(const grid::ElevationGrid& grid, const PlanQuery& query,
                  const std::atomic<bool>* cancel = nullptr) const;

  const FeasibilityPredictor* predictor() const { return predictor_.get(); }
  const PlannerOptions& options() const { return options_; }

 private:
  PlannerOptions options_;
  double area_margin_m_;
  double body_size_;
  std::unique_ptr<FeasibilityPredictor> predictor_;
  std::unique_ptr<rrt::GuidedRrtPlanner> rrt_;
};

// The documented JSON plan (services/planner/README.md): status, message, start, goal,
// method (and semantic_rejection: true when set), path, length_m, planning_time_s,
// mean_spherical_variance, class_probability, astar, and for full plans states (body, feet,
// support), transitions (phases with support, body_start, body_end and swing trajectories) and
// rrt statistics.
std::string PlanToJson(const PlanReport& report, const classes::Catalogue& catalogue);

}  // namespace planner
}  // namespace terrain
