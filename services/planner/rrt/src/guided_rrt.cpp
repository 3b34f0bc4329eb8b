#include "terrain/rrt/guided_rrt.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "terrain/core/logging.h"
#include "terrain/rrt/rrt_connect.h"
#include "terrain/rrt/terrain_model.h"

namespace terrain {
namespace rrt {

namespace {

using Clock = std::chrono::steady_clock;

struct Polyline {
  std::vector<Eigen::Vector2d> points;
  std::vector<double> arc;  // cumulative [m]

  explicit Polyline(std::vector<Eigen::Vector2d> p) : points(std::move(p)) {
    arc.push_back(0.0);
    for (size_t i = 1; i < points.size(); ++i) arc.push_back(arc.back() + (points[i] - points[i - 1]).norm());
  }
  double length() const { return arc.back(); }
  Eigen::Vector2d At(double s) const {
    s = std::clamp(s, 0.0, length());
    for (size_t i = 1; i < points.size(); ++i) {
      if (s <= arc[i] || i + 1 == points.size()) {
        const double len = arc[i] - arc[i - 1];
        const double t = len > 1e-12 ? (s - arc[i - 1]) / len : 0.0;
        return points[i - 1] + std::clamp(t, 0.0, 1.0) * (points[i] - points[i - 1]);
      }
    }
    return points.back();
  }
  // Arc length of the closest point to p [m].
  double Project(const Eigen::Vector2d& p) const {
    double best = std::numeric_limits<double>::infinity(), best_s = 0;
    for (size_t i = 1; i < points.size(); ++i) {
      const Eigen::Vector2d d = points[i] - points[i - 1];
      const double len2 = d.squaredNorm();
      const double t = len2 > 1e-12 ? std::clamp((p - points[i - 1]).dot(d) / len2, 0.0, 1.0) : 0.0;
      const double dist = (points[i - 1] + t * d - p).norm();
      if (dist < best) {
        best = dist;
        best_s = arc[i - 1] + t * std::sqrt(len2);
      }
    }
    return best_s;
  }
  // Points between arc lengths s0 and s1 (ends included).
  std::vector<Eigen::Vector2d> Between(double s0, double s1) const {
    std::vector<Eigen::Vector2d> out{At(s0)};
    for (size_t i = 0; i < points.size(); ++i) {
      if (arc[i] > s0 && arc[i] < s1) out.push_back(points[i]);
    }
    out.push_back(At(s1));
    return out;
  }
};

double BodyDistance(const RobotState& a, const RobotState& b) {
  return std::hypot(a.body.x - b.body.x, a.body.y - b.body.y);
}

}  // namespace

GuidedRrtPlanner::GuidedRrtPlanner(const robot::Robot& robot, const GuidedRrtOptions& options)
    : options_(options), model_(robot, options.rrt()) {}

std::optional<RobotState> GuidedRrtPlanner::StanceAt(const grid::ElevationGrid& grid, const Pose2& pose,
                                                     bool use_labels) const {
  const double m = model_.Reach() + 0.05;
  const TerrainModel terrain(grid, pose.x - m, pose.y - m, pose.x + m, pose.y + m,
                             model_.robot().description().foot_radius(),
                             options_.rrt().foothold().edge_radius(), use_labels);
  return model_.Stance(terrain, pose, nullptr, true);
}

GuidedResult GuidedRrtPlanner::Plan(const grid::ElevationGrid& grid, const GuidedRequest& request) const {
  const auto t0 = Clock::now();
  const auto deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(options_.time_limit()));
  const RrtOptions& ro = options_.rrt();
  const double foot_radius = model_.robot().description().foot_radius();
  GuidedResult result;
  auto finish = [&](PlanStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.planning_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    result.length_m = 0;
    for (size_t i = 1; i < result.steps.size(); ++i) result.length_m += BodyDistance(result.steps[i - 1].state, result.steps[i].state);
    return result;
  };

  // Guidance polyline from the start to the goal.
  const Eigen::Vector2d start_xy(request.start.body.x, request.start.body.y);
  const Eigen::Vector2d goal_xy(request.goal.x, request.goal.y);
  std::vector<Eigen::Vector2d> pts = request.guidance;
  if (pts.empty() || (pts.front() - start_xy).norm() > 1e-6) pts.insert(pts.begin(), start_xy);
  if ((pts.back() - goal_xy).norm() > 1e-6) pts.push_back(goal_xy);
  const Polyline path(pts);

  const double window_margin = ro.bounds_margin() + model_.Reach();
  // Start stance valid?
  {
    const TerrainModel terrain(grid, start_xy.x() - window_margin, start_xy.y() - window_margin,
                               start_xy.x() + window_margin, start_xy.y() + window_margin, foot_radius,
                               ro.foothold().edge_radius(), request.use_labels);
    if (!model_.CheckStance(terrain, request.start.body, request.start.feet, request.start.support)) {
      return finish(PlanStatus::kInvalidStart, "start state is not a stable, reachable, collision-free stance");
    }
  }
  result.steps.push_back({request.start, {}});
  RobotState current = request.start;
  double s_current = 0;
  GuidedProgress progress;
  progress.total_distance = path.length();
  auto last_log = Clock::now();

  while (true) {
    const bool at_goal = BodyDistance(current, RobotState{{request.goal.x, request.goal.y, 0, 0, 0, request.goal.yaw}, {}, {}}) <= ro.goal_tolerance() &&
                         std::abs(WrapAngle(current.body.yaw - request.goal.yaw)) <= ro.goal_yaw_tolerance();
    if (at_goal && result.steps.size() > 1) break;
    double distance = options_.rrt_distance();
    int attempts = 0;
    RrtResult rrt;
    bool final_goal = false;
    while (true) {
      if (request.cancel && request.cancel->load()) return finish(PlanStatus::kCancelled, "cancelled");
      const double remaining = std::chrono::duration<double>(deadline - Clock::now()).count();
      if (remaining <= 0) return finish(PlanStatus::kTimeout, "time limit reached");
      const double s_temp = s_current + distance;
      final_goal = s_temp >= path.length() - 1e-6;
      Pose2 temp = request.goal;
      if (!final_goal) {
        const Eigen::Vector2d p = path.At(s_temp);
        const Eigen::Vector2d ahead = path.At(s_temp + 0.3), behind = path.At(s_temp - 0.3);
        temp = {p.x(), p.y(), std::atan2(ahead.y() - behind.y(), ahead.x() - behind.x())};
      }
      std::vector<Eigen::Vector2d> corridor = path.Between(s_current, final_goal ? path.length() : s_temp);
      corridor.insert(corridor.begin(), Eigen::Vector2d(current.body.x, current.body.y));
      std::vector<Eigen::Vector2d> win_pts = corridor;
      win_pts.emplace_back(temp.x, temp.y);
      const Window w = PlanningWindow(win_pts, window_margin);
      const TerrainModel terrain(grid, w.min_x, w.min_y, w.max_x, w.max_y, foot_radius, ro.foothold().edge_radius(),
                                 request.use_labels);
      std::optional<RobotState> temp_state = model_.Stance(terrain, temp, nullptr, true);
      if (temp_state) {
        RrtRequest rr;
        rr.start = current;
        rr.goal = *temp_state;
        rr.guidance = corridor;
        rr.time_limit = std::min(ro.time_limit(), remaining);
        rr.cancel = request.cancel;
        RrtOptions run_options = ro;
        run_options.set_seed(ro.seed() + static_cast<uint64_t>(result.rrt_runs) * 7919u);
        rrt = PlanRrtConnect(model_, terrain, rr, run_options);
        ++result.rrt_runs;
        result.iterations += rrt.iterations;
        result.nodes += rrt.nodes;
        result.fcl_queries += rrt.terrain_stats.fcl_box_queries + rrt.terrain_stats.fcl_capsule_queries;
        result.prechecks_passed += rrt.terrain_stats.prechecks_passed;
        progress.iterations = result.iterations;
        progress.replans = result.rrt_runs;
        if (rrt.status == PlanStatus::kOk) break;
        ++result.failed_runs;
        if (rrt.status == PlanStatus::kCancelled) return finish(PlanStatus::kCancelled, "cancelled");
        if (Clock::now() >= deadline) return finish(PlanStatus::kTimeout, "time limit reached");
      } else if (final_goal) {
        return finish(PlanStatus::kInvalidGoal, "no stable, collision-free stance at the goal");
      }
      if (final_goal) {
        return finish(PlanStatus::kNoPath, "RRT-Connect to the goal failed (" +
                                               std::string(PlanStatusName(rrt.status)) + ")");
      }
      if (++attempts >= options_.max_attempts()) {
        return finish(PlanStatus::kNoPath, "no RRT path to a temporary goal after " +
                                               std::to_string(attempts) + " attempts");
      }
      distance += options_.increment();
    }
    // Execute (commit) execute_distance of the path, or all of it at the final goal.
    double covered = 0;
    for (size_t i = 1; i < rrt.steps.size(); ++i) {
      covered += BodyDistance(rrt.steps[i - 1].state, rrt.steps[i].state);
      result.steps.push_back(rrt.steps[i]);
      if (!final_goal && covered >= options_.execute_distance()) break;
    }
    ++result.replans;
    current = result.steps.back().state;
    s_current = std::max(s_current, path.Project(Eigen::Vector2d(current.body.x, current.body.y)));
    progress.distance_covered = final_goal ? path.length() : s_current;
    if (request.progress) request.progress(progress);
    if (std::chrono::duration<double>(Clock::now() - last_log).count() >= options_.progress_period()) {
      last_log = Clock::now();
      log::Info("rrt") << "guided RRT: " << progress.distance_covered << " / " << progress.total_distance
                       << " m, " << progress.iterations << " iterations, " << result.rrt_runs << " RRT runs";
    }
    if (final_goal) break;
  }
  return finish(PlanStatus::kOk, "ok");
}

}  // namespace rrt
}  // namespace terrain
