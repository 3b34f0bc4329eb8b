// Elevation grid benchmarks on a 30 m x 30 m map at 1.5 cm (2000 x 2000 cells):
// fine-grid update rate from voxel columns (cells/s), coarse-cell queries cold and cached,
// spherical variance and footprint max-height queries over a robot-body-sized patch.
//   bench_grid [--benchmark_filter=...]
#include <cmath>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "terrain/elevation_grid/elevation_grid.h"

namespace {

using terrain::grid::CoarseIndex;
using terrain::grid::ElevationGrid;
using terrain::grid::ElevationGridOptions;
using terrain::grid::Footprint;
using terrain::grid::VoxelColumns;

constexpr double kRes = 0.015;     // [m]
constexpr double kSide = 30.0;     // map side [m]
constexpr int kCells = 2000;       // cells a side (kSide / kRes)
constexpr int kRegion = 96;        // columns a side of one octree region (8 blocks x 12 voxels)
constexpr uint64_t kSeed = 20240607;

// Terrain surface height [m]: gentle hills plus rocks.
double Surface(int ix, int iy) {
  const double x = ix * kRes, y = iy * kRes;
  return 0.15 * std::sin(0.7 * x) * std::cos(0.5 * y) + 0.03 * std::sin(7.0 * x + 3.0 * y);
}

// Voxel columns of region (rx, ry): ground voxel plus 0-3 voxels above (vegetation), one of
// them sometimes above the robot (branches). `shift` raises every voxel (a changed map).
VoxelColumns MakeRegion(int rx, int ry, int shift, std::mt19937_64& rng) {
  VoxelColumns c;
  c.resolution = kRes;
  c.origin_key_x = rx * kRegion;
  c.origin_key_y = ry * kRegion;
  c.size_x = kRegion;
  c.size_y = kRegion;
  c.column_start.reserve(kRegion * kRegion + 1);
  c.column_start.push_back(0);
  std::uniform_int_distribution<int> extra(0, 3);
  for (int y = 0; y < kRegion; ++y) {
    for (int x = 0; x < kRegion; ++x) {
      const int ix = c.origin_key_x + x, iy = c.origin_key_y + y;
      const int32_t k = static_cast<int32_t>(std::floor(Surface(ix, iy) / kRes)) + shift;
      const uint8_t label = static_cast<uint8_t>(((ix / 60) + (iy / 60)) % 8);
      c.z_index.push_back(k);
      c.labels.push_back(label);
      const int n = extra(rng);
      for (int i = 1; i <= n; ++i) {
        c.z_index.push_back(k + i * (i == 3 ? 20 : 2));
        c.labels.push_back(label);
      }
      c.column_start.push_back(static_cast<uint32_t>(c.z_index.size()));
    }
  }
  return c;
}

const std::vector<VoxelColumns>& Regions(int shift) {
  static std::vector<VoxelColumns> regions[2];
  auto& r = regions[shift];
  if (r.empty()) {
    std::mt19937_64 rng(kSeed + shift);
    const int n = (kCells + kRegion - 1) / kRegion;
    for (int ry = 0; ry < n; ++ry)
      for (int rx = 0; rx < n; ++rx) r.push_back(MakeRegion(rx, ry, shift, rng));
  }
  return r;
}

void Fill(ElevationGrid& g) {
  for (const auto& r : Regions(0)) g.UpdateFromColumns(r);
}

ElevationGrid& FilledGrid() {
  static ElevationGrid grid;
  static bool filled = false;
  if (!filled) {
    Fill(grid);
    filled = true;
  }
  return grid;
}

// Fine-grid update rate: whole 96 x 96 regions, every cell changing (alternating maps).
void BM_UpdateFromColumns(benchmark::State& state) {
  ElevationGrid& g = FilledGrid();
  const auto& a = Regions(0);
  const auto& b = Regions(1);
  // The counter persists across the runs Google Benchmark makes, so every batch differs from
  // what the grid holds (alternating the two maps region by region).
  static size_t i = 0;
  size_t cells = 0, changed = 0;
  for (auto _ : state) {
    const auto& r = ((i / a.size()) % 2 == 0 ? b : a)[i % a.size()];
    const auto s = g.UpdateFromColumns(r);
    cells += s.columns;
    changed += s.cells_changed;
    ++i;
  }
  state.SetItemsProcessed(static_cast<int64_t>(cells));
  state.counters["cells/s"] = benchmark::Counter(static_cast<double>(cells), benchmark::Counter::kIsRate);
  state.counters["changed_fraction"] = cells ? double(changed) / cells : 0.0;
}
BENCHMARK(BM_UpdateFromColumns)->Unit(benchmark::kMicrosecond);

// Cold coarse queries: a grid whose cache holds one entry, sequential distinct cells.
void BM_CoarseQueryCold(benchmark::State& state) {
  static ElevationGrid* grid = [] {
    ElevationGridOptions o;
    o.set_max_cached_coarse_cells(1);
    static ElevationGrid g(o);
    Fill(g);
    return &g;
  }();
  const int n = kCells / 6;
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(grid->Coarse(CoarseIndex{i % n, (i / n) % n}));
    ++i;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CoarseQueryCold);

// Cached coarse queries over a warmed 10 m x 10 m window, random order (seeded), one View.
void BM_CoarseQueryCached(benchmark::State& state) {
  ElevationGrid& g = FilledGrid();
  constexpr int kWindow = 111;  // coarse cells a side (10 m)
  {
    const auto view = g.Read();
    for (int y = 0; y < kWindow; ++y)
      for (int x = 0; x < kWindow; ++x) view.Coarse(CoarseIndex{x, y});
  }
  std::mt19937_64 rng(kSeed);
  std::vector<CoarseIndex> order(4096);
  std::uniform_int_distribution<int> d(0, kWindow - 1);
  for (auto& c : order) c = CoarseIndex{d(rng), d(rng)};
  const bool per_call_lock = state.range(0) != 0;
  size_t i = 0;
  if (per_call_lock) {
    for (auto _ : state) benchmark::DoNotOptimize(g.Coarse(order[i++ % order.size()]));
  } else {
    const auto view = g.Read();
    for (auto _ : state) benchmark::DoNotOptimize(view.Coarse(order[i++ % order.size()]));
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(per_call_lock ? "lock per call" : "one View");
}
BENCHMARK(BM_CoarseQueryCached)->Arg(0)->Arg(1);

// Spherical variance over the robot body (0.299 x 0.205 m), random poses.
void BM_SphericalVariance(benchmark::State& state) {
  ElevationGrid& g = FilledGrid();
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> pos(0.5, kSide - 0.5), yaw(-M_PI, M_PI);
  std::vector<Footprint> poses(1024);
  const bool rotated = state.range(0) != 0;
  for (auto& p : poses) p = Footprint{pos(rng), pos(rng), rotated ? yaw(rng) : 0.0, 0.299, 0.205};
  const auto view = g.Read();
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(view.SphericalVariance(poses[i++ % poses.size()]));
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(rotated ? "random yaw" : "axis-aligned");
}
BENCHMARK(BM_SphericalVariance)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Max height under the rotated body footprint.
void BM_MaxHeightUnderFootprint(benchmark::State& state) {
  ElevationGrid& g = FilledGrid();
  std::mt19937_64 rng(kSeed + 1);
  std::uniform_real_distribution<double> pos(0.5, kSide - 0.5), yaw(-M_PI, M_PI);
  std::vector<Footprint> poses(1024);
  for (auto& p : poses) p = Footprint{pos(rng), pos(rng), yaw(rng), 0.299, 0.205};
  const auto view = g.Read();
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(view.MaxHeightUnder(poses[i++ % poses.size()]));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_MaxHeightUnderFootprint)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
