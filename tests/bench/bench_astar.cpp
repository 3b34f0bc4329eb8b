// bench_astar: A* over a 30 m x 30 m coarse grid (333 x 333 = 111 k cells of 9 cm) with mixed
// terrain classes and gentle relief; the cost map build is measured separately.
//   build/bin/bench_astar [--benchmark_min_time=1]
#include <benchmark/benchmark.h>

#include <cmath>

#include "terrain/classes/catalogue.h"
#include "terrain/planner/astar.h"
#include "terrain/planner/cost_map.h"

namespace {

namespace oc = terrain::classes::outdoor;

std::unique_ptr<terrain::grid::ElevationGrid> MakeGrid() {
  auto g = std::make_unique<terrain::grid::ElevationGrid>();
  const int n = static_cast<int>(30.0 / g->resolution());
  for (int iy = 0; iy < n; ++iy) {
    for (int ix = 0; ix < n; ++ix) {
      const double x = g->CellCentreX(ix), y = g->CellCentreY(iy);
      uint8_t label = oc::kGrass;
      if (std::abs(std::sin(x * 0.4) * 6 + 15 - y) < 1.2) label = oc::kPavement;
      else if (std::abs(x - 20) < 1.0) label = oc::kAsphalt;
      else if (std::hypot(x - 8, y - 22) < 2.0) label = oc::kBushes;
      else if (std::fmod(x * 7 + y * 3, 11.0) < 1.0) label = oc::kLeaves;
      g->SetCell({ix, iy}, static_cast<float>(0.05 * std::sin(x * 0.7) * std::cos(y * 0.5)), label);
    }
  }
  return g;
}

terrain::planner::PlannerOptions Options() {
  terrain::planner::PlannerOptions o;
  o.mutable_classes()->set_catalogue("outdoor");
  for (const auto& [name, w] : std::vector<std::pair<std::string, double>>{{"grass", 2}, {"leaves", 2.5}}) {
    auto* cw = o.mutable_classes()->add_weights();
    cw->set_name(name);
    cw->set_weight(w);
  }
  for (const char* n : {"bushes", "trees", "wall"}) o.mutable_classes()->add_non_negotiable(n);
  return o;
}

const terrain::grid::ElevationGrid& Grid() {
  static const auto grid = MakeGrid();
  return *grid;
}

void BM_CostMapBuild30m(benchmark::State& state) {
  const auto o = Options();
  for (auto _ : state) {
    auto map = terrain::planner::CostMap::Build(Grid(), 0, 0, 30, 30, 0.3, o);
    benchmark::DoNotOptimize(map);
  }
  state.counters["coarse_cells"] = 333.0 * 333.0;
}
BENCHMARK(BM_CostMapBuild30m)->Unit(benchmark::kMillisecond);

void BM_AStar30m(benchmark::State& state) {
  const auto o = Options();
  const auto map = terrain::planner::CostMap::Build(Grid(), 0, 0, 30, 30, 0.3, o);
  terrain::planner::CoarsePlanner planner(o, nullptr);
  terrain::planner::AStarRequest r;
  r.start = {0.5, 0.5};
  r.goal = {29.5, 29.5};
  r.costs = terrain::planner::ResolveClassCosts(o.classes(), {}, state.range(0) != 0);
  size_t expanded = 0;
  for (auto _ : state) {
    const auto result = planner.Plan(map, r);
    if (result.status != terrain::planner::PlanStatus::kOk) state.SkipWithError(result.message.c_str());
    expanded = result.expanded;
  }
  state.counters["expanded"] = static_cast<double>(expanded);
  state.SetLabel(state.range(0) ? "geometric" : "semantic");
}
BENCHMARK(BM_AStar30m)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
