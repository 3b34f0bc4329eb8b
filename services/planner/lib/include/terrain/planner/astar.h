#pragma once
// The upper tier of guided-RRT: A* over the coarse cost map with the transition cost of
// eq. 11 and terrain-class weights, 8-connected, Euclidean heuristic. Time-bounded and
// cancellable; returns a status, never a bool.
//
// Transition cost from cell a to neighbour b (s = planar step length [m], r = coarse cell):
//   c = k1 * (d + (omega_b / omega_ref) * s) + k2 * (sum_i w_i * P_b(c_i)) * s,
//   d = sqrt(s^2 + (h_b - h_a)^2), h = max height under the body window.
// The class and roughness terms are per metre crossed (the paper's eq. 11 is per transition;
// scaling by s keeps diagonal and straight moves consistent). With k1 >= 1, every transition
// costs at least k1 * s, so the heuristic k1 * |goal - cell| is admissible and the path optimal.
// Rejected cells: unknown (unless traverse_unknown), a non-negotiable class under the body
// window (not in geometric-only planning, method B, unless astar.semantic_rejection), or a
// transition the feasibility predictor deems infeasible. Diagonal moves may not cut the corner
// of a rejected cell. Geometric-only costs and rejections read no class probability.
#include <atomic>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "services/planner/lib/planner_options.pb.h"
#include "terrain/planner/cost_map.h"
#include "terrain/planner/feasibility.h"

namespace terrain {
namespace planner {

enum class PlanStatus { kOk, kNoPath, kTimeout, kCancelled, kInvalidRequest };
// "ok", "no_path", "timeout", "cancelled", "invalid_request" (the JSON plan's status values).
const char* PlanStatusName(PlanStatus status);

// Class weights in id order plus the non-negotiable set, after per-request overrides.
struct ClassCosts {
  std::array<double, grid::kMaxClasses> weights{};
  bool geometric_only = false;
};
// Resolves the policy's weights (by class name) and overrides (class id -> weight) against the
// catalogue. Throws std::invalid_argument for an unknown class name or id, or a weight that is
// negative, NaN or above 1000.
ClassCosts ResolveClassCosts(const ClassPolicy& policy, const std::map<uint8_t, double>& overrides,
                             bool geometric_only);

struct AStarRequest {
  Eigen::Vector2d start{0, 0};  // [m]
  Eigen::Vector2d goal{0, 0};   // [m]
  ClassCosts costs;
  const std::atomic<bool>* cancel = nullptr;  // set to true to stop the search
};

struct AStarResult {
  PlanStatus status = PlanStatus::kInvalidRequest;
  std::string message;
  std::vector<Eigen::Vector2d> path;  // [m], start to goal (cell centres, exact endpoints)
  std::vector<std::pair<int, int>> cells;
  double cost = 0;
  size_t expanded = 0;
  double seconds = 0;  // [s]
};

class CoarsePlanner {
 public:
  // `predictor` may be null (no feasibility rejection); it must outlive the planner.
  CoarsePlanner(const PlannerOptions& options, const FeasibilityPredictor* predictor);
  AStarResult Plan(const CostMap& map, const AStarRequest& request) const;

  // Cost of moving from cell a to its neighbour b, or +inf when rejected.
  double TransitionCost(const CostMap& map, int ax, int ay, int bx, int by, const ClassCosts& costs) const;

 private:
  bool Rejected(const CostMap& map, int cx, int cy, const ClassCosts& costs) const;
  PlannerOptions options_;
  const FeasibilityPredictor* predictor_;
};

// What the paper's Table 1 reports of a path.
struct PathStatistics {
  double length_m = 0;                 // planar length [m]
  double mean_spherical_variance = 0;  // mean omega of the cells along the path
  std::vector<double> class_probability;  // per class id: mean P along the path
};
PathStatistics EvaluatePath(const CostMap& map, const std::vector<Eigen::Vector2d>& path,
                            double sample_step = 0.045);

}  // namespace planner
}  // namespace terrain
