#include "terrain/planner/planning_session.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace terrain {
namespace planner {

PlanningSession::PlanningSession(const PlannerOptions& options, const robot::Robot& robot,
                                 double area_margin_m, const rrt::GuidedRrtOptions& rrt_options)
    : options_(options), area_margin_m_(area_margin_m),
      rrt_(std::make_unique<rrt::GuidedRrtPlanner>(robot, rrt_options)) {
  // Fails early on unknown class names.
  ResolveClassCosts(options_.classes(), {}, false);
  for (const auto& name : options_.classes().non_negotiable()) {
    classes::Catalogue::ByName(options_.classes().catalogue()).IdOf(name);
  }
  const auto& body = robot.description().body();
  body_size_ = options_.cost_map().body_size() > 0 ? options_.cost_map().body_size()
                                                  : std::max(body.length(), body.width());
  if (options_.feasibility().enabled()) {
    predictor_ = std::make_unique<FeasibilityPredictor>(FeasibilityPredictor::Train(robot, options_.feasibility()));
  }
}

PlanReport PlanningSession::Plan(const grid::ElevationGrid& grid, const PlanQuery& query,
                                 const std::atomic<bool>* cancel) const {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  PlanReport report;
  report.id = query.id;
  report.start = query.start;
  report.goal = query.goal;
  report.geometric_only = query.geometric_only;
  report.semantic_rejection = query.geometric_only && options_.astar().semantic_rejection();
  auto done = [&](PlanStatus status, std::string message) {
    report.status = status;
    report.message = std::move(message);
    report.planning_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return report;
  };
  if (!query.start.allFinite() || !query.goal.allFinite()) {
    return done(PlanStatus::kInvalidRequest, "start and goal must be finite numbers");
  }
  ClassCosts costs;
  try {
    costs = ResolveClassCosts(options_.classes(), query.weight_overrides, query.geometric_only);
  } catch (const std::exception& e) {
    return done(PlanStatus::kInvalidRequest, e.what());
  }
  if (!(query.time_limit_s >= 0) || query.time_limit_s > 3600) {
    return done(PlanStatus::kInvalidRequest, "time limit must be in [0, 3600] s");
  }
  // Planning area: the known map, which must contain start and goal.
  grid::CellIndex lo, hi;
  {
    const auto view = grid.Read();
    if (!view.KnownBounds(&lo, &hi)) return done(PlanStatus::kNoPath, "the map is empty");
  }
  const double r = grid.resolution();
  const double min_x = lo.x * r, min_y = lo.y * r, max_x = (hi.x + 1) * r, max_y = (hi.y + 1) * r;
  for (const auto& [name, p] : {std::pair<const char*, const Eigen::Vector3d*>{"start", &query.start}, {"goal", &query.goal}}) {
    if (p->x() < min_x - area_margin_m_ || p->x() > max_x + area_margin_m_ ||
        p->y() < min_y - area_margin_m_ || p->y() > max_y + area_margin_m_) {
      return done(PlanStatus::kInvalidRequest, std::string(name) + " is outside the map");
    }
  }
  const auto t_map = Clock::now();
  CostMap map;
  try {
    map = CostMap::Build(grid, std::min({min_x, query.start.x(), query.goal.x()}) - 0.5,
                         std::min({min_y, query.start.y(), query.goal.y()}) - 0.5,
                         std::max({max_x, query.start.x(), query.goal.x()}) + 0.5,
                         std::max({max_y, query.start.y(), query.goal.y()}) + 0.5, body_size_, options_);
  } catch (const std::exception& e) {
    return done(PlanStatus::kInvalidRequest, e.what());
  }
  report.cost_map_time_s = std::chrono::duration<double>(Clock::now() - t_map).count();
  PlannerOptions options = options_;
  if (query.time_limit_s > 0) options.mutable_astar()->set_time_limit_s(query.time_limit_s);
  CoarsePlanner planner(options, predictor_.get());
  AStarRequest request;
  request.start = query.start.head<2>();
  request.goal = query.goal.head<2>();
  request.costs = costs;
  request.cancel = cancel;
  const AStarResult result = planner.Plan(map, request);
  report.astar_expanded = result.expanded;
  report.astar_cost = result.cost;
  if (result.status != PlanStatus::kOk) {
    report.failed_tier = "astar";
    return done(result.status, result.message);
  }
  report.path = result.path;
  report.statistics = EvaluatePath(map, result.path);
  report.coarse_length_m = report.statistics.length_m;
  report.coarse_statistics = report.statistics;
  if (!query.full_plan) return done(PlanStatus::kOk, "");

  // Lower tier: guided RRT along the A* path (Algorithm 3).
  report.full_plan = true;
  // Method B plans the full motion on the heights alone: no labels reach the lower tier.
  const bool use_labels = !query.geometric_only;
  const auto start = rrt_->StanceAt(grid, rrt::Pose2{query.start.x(), query.start.y(), query.start.z()}, use_labels);
  if (!start) {
    report.failed_tier = "rrt";
    return done(PlanStatus::kNoPath, "no stable, collision-free stance at the start");
  }
  rrt::GuidedRequest guided;
  guided.start = *start;
  guided.goal = rrt::Pose2{query.goal.x(), query.goal.y(), query.goal.z()};
  guided.guidance = result.path;
  guided.cancel = cancel;
  guided.progress = query.progress;
  guided.use_labels = use_labels;
  report.rrt = rrt_->Plan(grid, guided);
  report.steps = std::move(report.rrt.steps);
  report.rrt.steps.clear();
  switch (report.rrt.status) {
    case rrt::PlanStatus::kOk: break;
    case rrt::PlanStatus::kTimeout:
      report.failed_tier = "rrt";
      return done(PlanStatus::kTimeout, report.rrt.message);
    case rrt::PlanStatus::kCancelled:
      report.failed_tier = "rrt";
      return done(PlanStatus::kCancelled, report.rrt.message);
    default:
      report.failed_tier = "rrt";
      return done(PlanStatus::kNoPath, std::string(rrt::PlanStatusName(report.rrt.status)) + ": " + report.rrt.message);
  }
  // The full plan's body path replaces the coarse one for length and the statistics.
  std::vector<Eigen::Vector2d> body_path;
  for (const auto& step : report.steps) body_path.emplace_back(step.state.body.x, step.state.body.y);
  const PathStatistics full = EvaluatePath(map, body_path);
  report.statistics = full;
  return done(PlanStatus::kOk, "");
}

std::string PlanToJson(const PlanReport& report, const classes::Catalogue& catalogue) {
  nlohmann::ordered_json j;
  j["status"] = PlanStatusName(report.status);
  j["message"] = report.message;
  if (!report.id.empty()) j["request_id"] = report.id;
  j["start"] = {report.start.x(), report.start.y(), report.start.z()};
  j["goal"] = {report.goal.x(), report.goal.y(), report.goal.z()};
  j["method"] = report.geometric_only ? "geometric" : "semantic";
  if (report.semantic_rejection) j["semantic_rejection"] = true;
  nlohmann::ordered_json path = nlohmann::ordered_json::array();
  for (const auto& p : report.path) path.push_back({p.x(), p.y()});
  j["path"] = path;
  j["length_m"] = report.statistics.length_m;
  j["planning_time_s"] = report.planning_time_s;
  j["mean_spherical_variance"] = report.statistics.mean_spherical_variance;
  nlohmann::ordered_json probability = nlohmann::ordered_json::object();
  for (size_t i = 0; i < report.statistics.class_probability.size() && i < catalogue.size(); ++i) {
    probability[catalogue.classes()[i].name] = report.statistics.class_probability[i];
  }
  j["class_probability"] = probability;
  j["astar"] = {{"expanded", report.astar_expanded},
                {"cost", report.astar_cost},
                {"cost_map_time_s", report.cost_map_time_s},
                {"length_m", report.coarse_length_m}};
  if (!report.failed_tier.empty()) j["failed_tier"] = report.failed_tier;
  if (report.full_plan) {
    auto vec = [](const Eigen::Vector3d& v) { return nlohmann::ordered_json::array({v.x(), v.y(), v.z()}); };
    nlohmann::ordered_json states = nlohmann::ordered_json::array();
    nlohmann::ordered_json transitions = nlohmann::ordered_json::array();
    for (size_t i = 0; i < report.steps.size(); ++i) {
      const rrt::RobotState& s = report.steps[i].state;
      nlohmann::ordered_json state;
      state["body"] = {{"x", s.body.x}, {"y", s.body.y}, {"z", s.body.z},
                       {"roll", s.body.roll}, {"pitch", s.body.pitch}, {"yaw", s.body.yaw}};
      nlohmann::ordered_json feet = nlohmann::ordered_json::array();
      for (const auto& f : s.feet) feet.push_back(vec(f));
      state["feet"] = feet;
      state["support"] = s.support;
      states.push_back(state);
      if (i == 0) continue;
      // Transition i-1 -> i: its phases, each with the swing trajectory of every moving leg.
      nlohmann::ordered_json phases = nlohmann::ordered_json::array();
      auto pose = [](const robot::BodyPose& b) {
        return nlohmann::ordered_json{{"x", b.x}, {"y", b.y}, {"z", b.z}, {"roll", b.roll}, {"pitch", b.pitch}, {"yaw", b.yaw}};
      };
      for (const auto& phase : report.steps[i].transition.phases) {
        nlohmann::ordered_json ph;
        ph["support"] = phase.support;
        ph["body_start"] = pose(phase.body_start);
        ph["body_end"] = pose(phase.body_end);
        nlohmann::ordered_json swings = nlohmann::ordered_json::array();
        for (int leg = 0; leg < robot::kLegCount; ++leg) {
          if (phase.swing[static_cast<size_t>(leg)].empty()) continue;
          nlohmann::ordered_json points = nlohmann::ordered_json::array();
          for (const auto& p : phase.swing[static_cast<size_t>(leg)]) points.push_back(vec(p));
          swings.push_back({{"leg", leg}, {"points", points}});
        }
        ph["swings"] = swings;
        phases.push_back(ph);
      }
      transitions.push_back({{"from", i - 1}, {"to", i}, {"phases", phases}});
    }
    j["states"] = states;
    j["transitions"] = transitions;
    j["rrt"] = {{"planning_time_s", report.rrt.planning_time_s}, {"iterations", report.rrt.iterations},
                {"rrt_runs", report.rrt.rrt_runs}, {"failed_runs", report.rrt.failed_runs},
                {"replans", report.rrt.replans}, {"nodes", report.rrt.nodes}};
  }
  // The request id and messages come from the wire and need not be UTF-8: replace bad bytes
  // (U+FFFD) instead of throwing (fuzz finding, tests/fuzz/README.md).
  return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

}  // namespace planner
}  // namespace terrain
