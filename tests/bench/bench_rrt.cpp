// Benchmark of the lower planning tier: a guided-RRT plan of ~15 m on a synthetic,
// gently rough terrain with a straight-ish guidance path, over 20 seeds. Prints JSON:
// planning time per plan, metres planned per second, success rate, and whether every plan
// passed the independent plan checker (tests/plan_check).
// Usage: bench_rrt [--seeds N] [--length M] [--no-check] [--out FILE]
// Target: a full 15 m plan in <= 10 s on a 2-core machine (stretch <= 3 s).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "plan_check_adapter.h"
#include "terrain/core/resources.h"
#include "terrain/plan_check/plan_checker.h"
#include "terrain/rrt/guided_rrt.h"

namespace {

using terrain::grid::ElevationGrid;

// Gently rough terrain: two long waves (+-2.5 cm), seeded cell noise (+-3 mm) and scattered
// seeded stones (round bumps 2-4 cm high, 4-8 cm radius, ~0.6 per m^2) the legs step over or
// around.
std::unique_ptr<ElevationGrid> MakeTerrain(double length, uint64_t seed) {
  auto g = std::make_unique<ElevationGrid>();
  const double r = g->resolution();
  terrain::grid::RegionRaster region;
  region.resolution = r;
  const int ix0 = static_cast<int>(std::floor(-1.0 / r)), iy0 = static_cast<int>(std::floor(-2.0 / r));
  region.origin_x = ix0 * r;
  region.origin_y = iy0 * r;
  region.size_x = static_cast<uint32_t>(std::ceil((length + 2.0) / r));
  region.size_y = static_cast<uint32_t>(std::ceil(4.0 / r));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> noise(-0.003, 0.003);
  struct Stone { double x, y, r, h; };
  std::vector<Stone> stones;
  const int stone_count = static_cast<int>(0.6 * (length + 2.0) * 4.0);
  std::uniform_real_distribution<double> ux(-1.0, length + 1.0), uy(-2.0, 2.0), ur(0.04, 0.08), uh(0.02, 0.04);
  for (int i = 0; i < stone_count; ++i) stones.push_back({ux(rng), uy(rng), ur(rng), uh(rng)});
  for (uint32_t row = 0; row < region.size_y; ++row) {
    for (uint32_t col = 0; col < region.size_x; ++col) {
      const double x = (ix0 + static_cast<int>(col) + 0.5) * r, y = (iy0 + static_cast<int>(row) + 0.5) * r;
      double h = 0.015 * std::sin(0.9 * x + 0.4 * y) + 0.01 * std::sin(2.3 * x - 1.7 * y) + noise(rng);
      double bump = 0;
      for (const Stone& s : stones) {
        const double d2 = ((x - s.x) * (x - s.x) + (y - s.y) * (y - s.y)) / (s.r * s.r);
        if (d2 < 1) bump = std::max(bump, s.h * std::sqrt(1 - d2));
      }
      h += bump;
      region.heights.push_back(static_cast<float>(h));
      region.labels.push_back(6);  // pavement
    }
  }
  g->WriteRegion(region);
  return g;
}

using terrain::plan_check::ToCheck;

}  // namespace

int main(int argc, char** argv) {
  int seeds = 20;
  double length = 15.0;
  bool check = true;
  std::string out_path;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) seeds = std::stoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--length") && i + 1 < argc) length = std::stod(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-check")) check = false;
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out_path = argv[++i];
    else {
      std::cerr << "usage: bench_rrt [--seeds N] [--length M] [--no-check] [--out FILE]\n";
      return 2;
    }
  }
  const auto robot = terrain::robot::Robot::Load(terrain::ResourcePath("robots/messor2.pbtxt"));
  const auto grid = MakeTerrain(length, 7);
  terrain::rrt::GuidedRrtOptions options;
  options.set_time_limit(60.0);
  const terrain::rrt::Pose2 start_pose{0.0, 0.0, 0.0};
  const terrain::rrt::Pose2 goal{length, 0.5, 0.0};
  // Straight-ish guidance: an A*-like polyline with small lateral wiggles every 1.5 m.
  std::vector<Eigen::Vector2d> guidance;
  for (double x = 0; x < length; x += 1.5) {
    guidance.emplace_back(x, 0.5 * x / length + 0.1 * std::sin(x));
  }
  guidance.emplace_back(goal.x, goal.y);

  nlohmann::json runs = nlohmann::json::array();
  int successes = 0, checked_ok = 0;
  double total_time = 0, total_length = 0, max_time = 0;
  std::vector<double> times;
  for (int seed = 1; seed <= seeds; ++seed) {
    options.mutable_rrt()->set_seed(static_cast<uint64_t>(seed));
    const terrain::rrt::GuidedRrtPlanner planner(robot, options);
    const auto t0 = std::chrono::steady_clock::now();
    auto start = planner.StanceAt(*grid, start_pose);
    if (!start) {
      std::cerr << "no start stance\n";
      return 1;
    }
    terrain::rrt::GuidedRequest request;
    request.start = *start;
    request.goal = goal;
    request.guidance = guidance;
    const auto result = planner.Plan(*grid, request);
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const bool ok = result.status == terrain::rrt::PlanStatus::kOk;
    nlohmann::json run = {{"seed", seed},
                          {"status", terrain::rrt::PlanStatusName(result.status)},
                          {"planning_time_s", t},
                          {"length_m", result.length_m},
                          {"states", result.steps.size()},
                          {"iterations", result.iterations},
                          {"rrt_runs", result.rrt_runs},
                          {"failed_runs", result.failed_runs},
                          {"nodes", result.nodes},
                          {"fcl_queries", result.fcl_queries},
                          {"prechecks_passed", result.prechecks_passed}};
    if (ok) {
      ++successes;
      total_time += t;
      total_length += result.length_m;
      max_time = std::max(max_time, t);
      times.push_back(t);
      if (check) {
        const auto report = terrain::plan_check::CheckPlan(robot.description(), *grid, ToCheck(result.steps));
        run["checker_ok"] = report.ok();
        run["min_clearance_m"] = report.min_clearance;
        if (report.ok()) ++checked_ok;
        else std::cerr << "seed " << seed << ": " << report.Summary() << "\n";
      }
    }
    std::cerr << "seed " << seed << ": " << run.dump() << "\n";
    runs.push_back(run);
  }
  std::sort(times.begin(), times.end());
  nlohmann::json summary = {
      {"benchmark", "guided_rrt_gently_rough_with_stones"},
      {"guidance_length_m", length},
      {"seeds", seeds},
      {"success_rate", static_cast<double>(successes) / seeds},
      {"mean_planning_time_s", successes ? total_time / successes : 0.0},
      {"median_planning_time_s", times.empty() ? 0.0 : times[times.size() / 2]},
      {"max_planning_time_s", max_time},
      {"metres_per_second", total_time > 0 ? total_length / total_time : 0.0},
      {"checker_passed", check ? nlohmann::json(checked_ok) : nlohmann::json("skipped")},
      {"runs", runs}};
  std::cout << summary.dump(2) << std::endl;
  if (!out_path.empty()) std::ofstream(out_path) << summary.dump(2) << std::endl;
  return 0;
}
