#pragma once
// Guided-RRT driver (paper Algorithm 3) over a guidance path (the upper tier's A* path):
// temporary goal on the path at least rrt_distance ahead of the robot's position along it
// (+increment after each failed RRT), full goal stance (footholds + posture) for it, RRT-Connect
// to it, commit ("execute") execute_distance of the resulting path, replan from the committed
// state, until the final goal is reached (success) or an RRT toward the final goal itself
// fails (no path). Time-bounded and cancellable.
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "services/planner/rrt/rrt_options.pb.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/robot/robot.h"
#include "terrain/rrt/motion_model.h"
#include "terrain/rrt/state.h"

namespace terrain {
namespace rrt {

struct GuidedProgress {
  uint64_t iterations = 0;     // RRT iterations so far
  int replans = 0;             // RRT runs so far (successful or not)
  double distance_covered = 0; // along the guidance path [m]
  double total_distance = 0;   // guidance path length [m]
};
using ProgressFn = std::function<void(const GuidedProgress&)>;

struct GuidedRequest {
  RobotState start;                       // full start state (see StartState)
  Pose2 goal;                             // x, y [m], yaw [rad]
  std::vector<Eigen::Vector2d> guidance;  // [m], from (near) the start to (near) the goal
  const std::atomic<bool>* cancel = nullptr;
  ProgressFn progress;                    // called after every RRT run
  // False: plan on the geometry alone (method B): the terrain models hold no class labels, so
  // nothing of the classes (e.g. the AUTO gait's compliant classes) enters the plan.
  bool use_labels = true;
};

struct GuidedResult {
  PlanStatus status = PlanStatus::kNoPath;
  std::string message;
  std::vector<PlanStep> steps;  // steps[0] = start
  double length_m = 0;          // body path length [m]
  double planning_time_s = 0;   // [s]
  uint64_t iterations = 0;      // RRT iterations, all runs
  int rrt_runs = 0;
  int failed_runs = 0;
  int replans = 0;              // successful RRT runs whose path was (partly) committed
  size_t nodes = 0;             // tree nodes, all runs
  uint64_t fcl_queries = 0;     // FCL distance queries (box + capsule), all runs
  uint64_t prechecks_passed = 0;  // clearance checks settled by the height pre-check
};

class GuidedRrtPlanner {
 public:
  // Throws std::invalid_argument for inconsistent options.
  GuidedRrtPlanner(const robot::Robot& robot, const GuidedRrtOptions& options);

  // Stance (footholds + posture) at a 3-D pose, e.g. for the start; nullopt if none is stable,
  // reachable and collision-free.
  std::optional<RobotState> StanceAt(const grid::ElevationGrid& grid, const Pose2& pose,
                                     bool use_labels = true) const;

  GuidedResult Plan(const grid::ElevationGrid& grid, const GuidedRequest& request) const;

  const MotionModel& model() const { return model_; }

 private:
  GuidedRrtOptions options_;
  MotionModel model_;
};

}  // namespace rrt
}  // namespace terrain
