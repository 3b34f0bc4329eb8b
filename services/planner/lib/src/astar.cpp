#include "terrain/planner/astar.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>

namespace terrain {
namespace planner {

const char* PlanStatusName(PlanStatus status) {
  switch (status) {
    case PlanStatus::kOk: return "ok";
    case PlanStatus::kNoPath: return "no_path";
    case PlanStatus::kTimeout: return "timeout";
    case PlanStatus::kCancelled: return "cancelled";
    case PlanStatus::kInvalidRequest: return "invalid_request";
  }
  return "?";
}

ClassCosts ResolveClassCosts(const ClassPolicy& policy, const std::map<uint8_t, double>& overrides,
                             bool geometric_only) {
  const auto& catalogue = classes::Catalogue::ByName(policy.catalogue());
  ClassCosts costs;
  costs.geometric_only = geometric_only;
  auto check = [](const std::string& what, double w) {
    if (!(w >= 0.0) || w > 1000.0) {
      throw std::invalid_argument("class weight of " + what + " must be in [0, 1000], got " + std::to_string(w));
    }
  };
  for (const auto& cw : policy.weights()) {
    const uint8_t id = catalogue.IdOf(cw.name());
    check(cw.name(), cw.weight());
    costs.weights[id] = cw.weight();
  }
  for (const auto& [id, w] : overrides) {
    if (!catalogue.Contains(id)) {
      throw std::invalid_argument("class weight for id " + std::to_string(id) + ": not in the " +
                                  catalogue.name() + " catalogue");
    }
    check(catalogue.at(id).name, w);
    costs.weights[id] = w;
  }
  return costs;
}

CoarsePlanner::CoarsePlanner(const PlannerOptions& options, const FeasibilityPredictor* predictor)
    : options_(options), predictor_(predictor) {}

bool CoarsePlanner::Rejected(const CostMap& map, int cx, int cy, const ClassCosts& costs) const {
  if (!map.InBounds(cx, cy)) return true;
  const CostCell& c = map.at(cx, cy);
  if (!c.known && !options_.cost_map().traverse_unknown()) return true;
  if (c.non_negotiable && (!costs.geometric_only || options_.astar().semantic_rejection())) return true;
  return false;
}

double CoarsePlanner::TransitionCost(const CostMap& map, int ax, int ay, int bx, int by,
                                     const ClassCosts& costs) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (Rejected(map, bx, by, costs)) return kInf;
  const int dx = bx - ax, dy = by - ay;
  if (dx != 0 && dy != 0 && (Rejected(map, ax + dx, ay, costs) || Rejected(map, ax, ay + dy, costs))) return kInf;
  const CostCell& a = map.at(ax, ay);
  const CostCell& b = map.at(bx, by);
  const double s = map.resolution() * ((dx != 0 && dy != 0) ? M_SQRT2 : 1.0);
  const auto& o = options_.astar();
  if (!b.known) return o.k1() * s * (1.0 + options_.cost_map().unknown_cost());
  if (predictor_ != nullptr && a.known && !predictor_->Feasible(FeaturesOf(a, b))) return kInf;
  const double dh = std::isnan(a.body_max_height) ? 0.0 : static_cast<double>(b.body_max_height) - a.body_max_height;
  const double d = std::sqrt(s * s + dh * dh);
  const double omega = std::isnan(b.omega) ? 1.0 : b.omega / o.omega_reference();
  double semantic = 0.0;
  if (!costs.geometric_only) {
    for (size_t i = 0; i < map.catalogue().size(); ++i) semantic += costs.weights[i] * b.probabilities[i];
  }
  return o.k1() * (d + omega * s) + o.k2() * semantic * s;
}

AStarResult CoarsePlanner::Plan(const CostMap& map, const AStarRequest& request) const {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  AStarResult result;
  auto finish = [&](PlanStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    return result;
  };
  if (!request.start.allFinite() || !request.goal.allFinite()) {
    return finish(PlanStatus::kInvalidRequest, "start and goal must be finite");
  }
  int sx, sy, gx, gy;
  map.CellOf(request.start.x(), request.start.y(), &sx, &sy);
  map.CellOf(request.goal.x(), request.goal.y(), &gx, &gy);
  if (!map.InBounds(sx, sy)) return finish(PlanStatus::kInvalidRequest, "start is outside the map");
  if (!map.InBounds(gx, gy)) return finish(PlanStatus::kInvalidRequest, "goal is outside the map");
  if (Rejected(map, gx, gy, request.costs)) {
    const CostCell& g = map.at(gx, gy);
    return finish(PlanStatus::kNoPath, !g.known ? "goal lies in unknown terrain"
                                                : "goal lies on a non-negotiable class");
  }
  const int w = map.size_x();
  const size_t n = static_cast<size_t>(w) * map.size_y();
  std::vector<double> g(n, std::numeric_limits<double>::infinity());
  std::vector<int32_t> parent(n, -1);
  std::vector<uint8_t> closed(n, 0);
  const double k1 = options_.astar().k1();
  const double gxm = map.CentreX(gx), gym = map.CentreY(gy);
  auto h = [&](int cx, int cy) { return k1 * std::hypot(map.CentreX(cx) - gxm, map.CentreY(cy) - gym); };
  using Entry = std::pair<double, int32_t>;  // f, index
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  const int32_t start = sy * w + sx, goal = gy * w + gx;
  g[static_cast<size_t>(start)] = 0;
  open.push({h(sx, sy), start});
  const auto deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(options_.astar().time_limit_s()));
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  if (request.cancel != nullptr && request.cancel->load()) return finish(PlanStatus::kCancelled, "cancelled");
  while (!open.empty()) {
    const auto [f, index] = open.top();
    open.pop();
    if (closed[static_cast<size_t>(index)]) continue;
    closed[static_cast<size_t>(index)] = 1;
    ++result.expanded;
    if (index == goal) break;
    if ((result.expanded & 255) == 0) {
      if (request.cancel != nullptr && request.cancel->load()) return finish(PlanStatus::kCancelled, "cancelled");
      if (Clock::now() > deadline) return finish(PlanStatus::kTimeout, "A* time limit reached");
    }
    const int cx = index % w, cy = index / w;
    const double gc = g[static_cast<size_t>(index)];
    for (int k = 0; k < 8; ++k) {
      const int nx = cx + kDx[k], ny = cy + kDy[k];
      if (!map.InBounds(nx, ny)) continue;
      const int32_t ni = ny * w + nx;
      if (closed[static_cast<size_t>(ni)]) continue;
      const double c = TransitionCost(map, cx, cy, nx, ny, request.costs);
      if (!std::isfinite(c)) continue;
      const double ng = gc + c;
      if (ng < g[static_cast<size_t>(ni)]) {
        g[static_cast<size_t>(ni)] = ng;
        parent[static_cast<size_t>(ni)] = index;
        open.push({ng + h(nx, ny), ni});
      }
    }
  }
  if (!closed[static_cast<size_t>(goal)]) return finish(PlanStatus::kNoPath, "goal not reachable");
  for (int32_t i = goal; i != -1; i = parent[static_cast<size_t>(i)]) {
    result.cells.push_back({i % w, i / w});
  }
  std::reverse(result.cells.begin(), result.cells.end());
  for (const auto& [cx, cy] : result.cells) result.path.emplace_back(map.CentreX(cx), map.CentreY(cy));
  result.path.front() = request.start;
  if (result.path.size() > 1) result.path.back() = request.goal;
  else result.path.push_back(request.goal);
  result.cost = g[static_cast<size_t>(goal)];
  return finish(PlanStatus::kOk, "");
}

PathStatistics EvaluatePath(const CostMap& map, const std::vector<Eigen::Vector2d>& path, double sample_step) {
  PathStatistics stats;
  stats.class_probability.assign(map.catalogue().size(), 0.0);
  size_t samples = 0, omega_samples = 0;
  double omega_sum = 0;
  auto sample = [&](const Eigen::Vector2d& p) {
    int cx, cy;
    map.CellOf(p.x(), p.y(), &cx, &cy);
    if (!map.InBounds(cx, cy)) return;
    const CostCell& c = map.at(cx, cy);
    ++samples;
    for (size_t i = 0; i < stats.class_probability.size(); ++i) stats.class_probability[i] += c.probabilities[i];
    if (!std::isnan(c.omega)) {
      omega_sum += c.omega;
      ++omega_samples;
    }
  };
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const double segment = (path[i + 1] - path[i]).norm();
    stats.length_m += segment;
    const int steps = std::max(1, static_cast<int>(std::ceil(segment / sample_step)));
    for (int k = 0; k < steps; ++k) sample(path[i] + (path[i + 1] - path[i]) * (static_cast<double>(k) / steps));
  }
  if (!path.empty()) sample(path.back());
  if (samples > 0) for (auto& p : stats.class_probability) p /= samples;
  stats.mean_spherical_variance = omega_samples > 0 ? omega_sum / omega_samples : 0.0;
  return stats;
}

}  // namespace planner
}  // namespace terrain
