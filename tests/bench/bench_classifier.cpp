// Benchmarks of terrain_classifier on seeded synthetic block maps:
//  - blocks classified per second by Random Trees alone and by RT + CRF (items/s), with the
//    paper's layout and with layout "extended" (*Extended: 94 values, the same maps with the
//    descriptors beyond the paper),
//  - CRF inference time for a 20 m x 20 m map (111 x 111 blocks of 18 cm x 3 layers),
//  - incremental CRF update of a small changed patch in that map,
//  - training time of the forest (200 trees, depth 10), the SVM baseline and the CRF theta.
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "terrain/classifier/model.h"
#include "terrain/classifier/synthetic.h"
#include "terrain/core/logging.h"

namespace tc = terrain::classifier;

namespace {

std::vector<tc::BlockSample> Map(uint64_t seed, int nx, int ny, int layers, bool extended = false) {
  tc::SyntheticMapOptions o;
  o.extended_noise = extended ? 0.1 : 0.0;
  o.seed = seed;
  o.nx = nx;
  o.ny = ny;
  o.layers = layers;
  o.patches = nx * ny / 40;
  return tc::MakeSyntheticMap(o);
}

const std::vector<std::vector<tc::BlockSample>>& TrainingMaps() {
  static const std::vector<std::vector<tc::BlockSample>> maps = {Map(11, 24, 24, 2), Map(12, 24, 24, 2),
                                                                 Map(13, 24, 24, 2)};
  return maps;
}

tc::ClassifierOptions Options() {
  tc::ClassifierOptions o;  // paper defaults: 200 trees, depth 10, beta 0.05
  o.set_seed(7);
  return o;
}

const tc::TerrainModel& Model() {
  static const tc::TerrainModel model = [] {
    terrain::log::SetLevel(terrain::log::Level::kWarn);
    return tc::TrainModel(TrainingMaps(), Options());
  }();
  return model;
}

const tc::TerrainModel& ModelExtended() {
  static const tc::TerrainModel model = [] {
    terrain::log::SetLevel(terrain::log::Level::kWarn);
    tc::ClassifierOptions o = Options();
    o.set_layout("extended");
    return tc::TrainModel({Map(11, 24, 24, 2, true), Map(12, 24, 24, 2, true), Map(13, 24, 24, 2, true)}, o);
  }();
  return model;
}

const std::vector<tc::BlockSample>& BigMapExtended() {
  static const std::vector<tc::BlockSample> map = Map(99, 111, 111, 3, true);
  return map;
}

// 20 m x 20 m at 18 cm blocks: 111 x 111 columns, 3 layers.
const std::vector<tc::BlockSample>& BigMap() {
  static const std::vector<tc::BlockSample> map = Map(99, 111, 111, 3);
  return map;
}

// ClassifyMap of `map` with `model` by `method` (items/s = blocks/s; "sweeps" of the CRF).
void ClassifyMapBenchmark(benchmark::State& state, const tc::TerrainModel& model,
                          const std::vector<tc::BlockSample>& map, const std::string& method) {
  for (auto _ : state) {
    auto c = tc::ClassifyMap(model, map, method, model.options.crf());
    benchmark::DoNotOptimize(c.labels.data());
    if (method == tc::kMethodRtCrf) state.counters["sweeps"] = c.crf.sweeps;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(map.size()));
  state.counters["blocks"] = static_cast<double>(map.size());
}

void BM_ClassifyRt(benchmark::State& state) { ClassifyMapBenchmark(state, Model(), BigMap(), tc::kMethodRt); }
BENCHMARK(BM_ClassifyRt)->Unit(benchmark::kMillisecond);

void BM_ClassifyRtCrf(benchmark::State& state) { ClassifyMapBenchmark(state, Model(), BigMap(), tc::kMethodRtCrf); }
BENCHMARK(BM_ClassifyRtCrf)->Unit(benchmark::kMillisecond);

void BM_ClassifyRtExtended(benchmark::State& state) {
  ClassifyMapBenchmark(state, ModelExtended(), BigMapExtended(), tc::kMethodRt);
}
BENCHMARK(BM_ClassifyRtExtended)->Unit(benchmark::kMillisecond);

void BM_ClassifyRtCrfExtended(benchmark::State& state) {
  ClassifyMapBenchmark(state, ModelExtended(), BigMapExtended(), tc::kMethodRtCrf);
}
BENCHMARK(BM_ClassifyRtCrfExtended)->Unit(benchmark::kMillisecond);

void BM_ClassifySvm(benchmark::State& state) { ClassifyMapBenchmark(state, Model(), BigMap(), tc::kMethodSvm); }
BENCHMARK(BM_ClassifySvm)->Unit(benchmark::kMillisecond);

// CRF alone (graph build + loopy BP) on the 20 m x 20 m map, classifier output precomputed.
void BM_CrfInference20m(benchmark::State& state) {
  const auto& model = Model();
  const auto& map = BigMap();
  const cv::Mat p = model.rt->PredictProbabilities(tc::FeatureMatrix(model.metadata.layout, map));
  for (auto _ : state) {
    tc::CrfField field(model.class_count(), model.crf, model.options.crf());
    field.Upsert(map, p);
    const tc::InferenceStats s = field.InferAll();
    state.counters["sweeps"] = s.sweeps;
    state.counters["converged"] = s.converged;
  }
  state.counters["blocks"] = static_cast<double>(map.size());
}
BENCHMARK(BM_CrfInference20m)->Unit(benchmark::kMillisecond);

// Incremental update after a 3 x 3 x 3 patch of the 20 m map changed (update_hops = 4).
void BM_CrfIncrementalUpdate(benchmark::State& state) {
  const auto& model = Model();
  const auto& map = BigMap();
  const cv::Mat p = model.rt->PredictProbabilities(tc::FeatureMatrix(model.metadata.layout, map));
  tc::CrfField field(model.class_count(), model.crf, model.options.crf());
  field.Upsert(map, p);
  field.InferAll();
  std::vector<tc::BlockSample> patch;
  cv::Mat patch_p;
  for (size_t i = 0; i < map.size(); ++i) {
    const auto& k = map[i].key;
    if (k.x >= 50 && k.x < 53 && k.y >= 50 && k.y < 53) {
      patch.push_back(map[i]);
      patch_p.push_back(p.row(static_cast<int>(i)));
    }
  }
  std::vector<tc::BlockKey> keys;
  for (const auto& b : patch) keys.push_back(b.key);
  for (auto _ : state) {
    field.Upsert(patch, patch_p);
    const tc::InferenceStats s = field.Update(keys);
    state.counters["region_blocks"] = static_cast<double>(s.nodes_inferred);
  }
}
BENCHMARK(BM_CrfIncrementalUpdate)->Unit(benchmark::kMillisecond);

const tc::LabelledSet& TrainingSet() {
  static const tc::LabelledSet set =
      tc::BuildLabelledSet(TrainingMaps(), tc::FeatureLayout::Outdoor(), 8, 1);
  return set;
}

void BM_TrainRt(benchmark::State& state) {
  terrain::log::SetLevel(terrain::log::Level::kWarn);
  const auto& set = TrainingSet();
  for (auto _ : state) {
    tc::RandomTreesClassifier rt(tc::FeatureLayout::Outdoor(), 8, Options());
    rt.Train(set.features, set.labels);
  }
  state.counters["samples"] = set.features.rows;
}
BENCHMARK(BM_TrainRt)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_TrainSvm(benchmark::State& state) {
  terrain::log::SetLevel(terrain::log::Level::kWarn);
  const auto& set = TrainingSet();
  for (auto _ : state) {
    tc::SvmClassifier svm(tc::FeatureLayout::Outdoor(), 8, Options());
    svm.Train(set.features, set.labels);
  }
  state.counters["samples"] = set.features.rows;
}
BENCHMARK(BM_TrainSvm)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_LearnCrfTheta(benchmark::State& state) {
  const auto& model = Model();
  std::vector<tc::CrfTrainingMap> maps;
  for (const auto& m : TrainingMaps()) {
    maps.push_back({m, tc::BlockUnaries{model.rt->PredictProbabilities(tc::FeatureMatrix(model.metadata.layout, m)), {}}});
  }
  const tc::CrfOptions& o = model.options.crf();
  for (auto _ : state) {
    auto theta = tc::LearnCrfParameters(maps, tc::CrfParameters::Initial(o, model.class_count()), o);
    benchmark::DoNotOptimize(theta.theta_edge.data());
  }
}
BENCHMARK(BM_LearnCrfTheta)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
