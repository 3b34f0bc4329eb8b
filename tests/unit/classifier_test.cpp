// Unit tests of terrain_classifier: features, Random Trees votes (eq. 7), SVM baseline,
// CRF (eqs. 8-10) learning and inference, incremental updates, model files, evaluation.
// All data is synthetic and seeded (terrain/classifier/synthetic.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "terrain/testing/files.h"
#include "terrain/classes/catalogue.h"
#include "terrain/classifier/classifier.h"
#include "terrain/classifier/crf.h"
#include "terrain/classifier/evaluation.h"
#include "terrain/classifier/model.h"
#include "terrain/classifier/region_labeller.h"
#include "terrain/classifier/synthetic.h"
#include "terrain/map_types/shard.h"

namespace tc = terrain::classifier;
namespace fs = std::filesystem;

namespace {

tc::ClassifierOptions SmallOptions() {
  tc::ClassifierOptions o;
  o.mutable_random_trees()->set_trees(60);
  o.set_seed(7);
  o.mutable_crf()->set_unary_folds(3);
  return o;
}

std::vector<tc::BlockSample> Map(uint64_t seed, int nx = 24, int ny = 24) {
  tc::SyntheticMapOptions o;
  o.seed = seed;
  o.nx = nx;
  o.ny = ny;
  return tc::MakeSyntheticMap(o);
}

double Accuracy(const std::vector<tc::BlockSample>& map, const std::vector<uint8_t>& labels) {
  int correct = 0, total = 0;
  for (size_t i = 0; i < map.size(); ++i) {
    if (map[i].label == tc::kUnknownLabel) continue;
    ++total;
    correct += labels[i] == map[i].label;
  }
  return static_cast<double>(correct) / std::max(1, total);
}

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "<no exception>";
}

// One trained model shared by the tests (training is the slow part).
class ClassifierTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    train_maps_ = new std::vector<std::vector<tc::BlockSample>>{Map(11), Map(12), Map(13)};
    test_map_ = new std::vector<tc::BlockSample>(Map(99));
    model_ = new tc::TerrainModel(tc::TrainModel(*train_maps_, SmallOptions()));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete test_map_;
    delete train_maps_;
  }
  static std::vector<std::vector<tc::BlockSample>>* train_maps_;
  static std::vector<tc::BlockSample>* test_map_;
  static tc::TerrainModel* model_;
};
std::vector<std::vector<tc::BlockSample>>* ClassifierTest::train_maps_ = nullptr;
std::vector<tc::BlockSample>* ClassifierTest::test_map_ = nullptr;
tc::TerrainModel* ClassifierTest::model_ = nullptr;

}  // namespace

TEST(Features, LayoutsAndOrder) {
  EXPECT_EQ(tc::FeatureLayout::Outdoor().length, 65);
  EXPECT_EQ(tc::FeatureLayout::Indoor().length, 2);
  EXPECT_THROW(tc::FeatureLayout::ByName("attic"), std::invalid_argument);
  tc::BlockSample b;
  b.median_height = 0.25f;
  b.hue_histogram[3] = 1.f;
  b.saturation_histogram[31] = 1.f;
  b.mean_hue = 0.4f;
  b.mean_saturation = 0.6f;
  std::vector<float> f(65);
  tc::ExtractFeatures(tc::FeatureLayout::Outdoor(), b, f.data());
  EXPECT_FLOAT_EQ(f[0], 0.25f);
  EXPECT_FLOAT_EQ(f[1 + 3], 1.f);
  EXPECT_FLOAT_EQ(f[1 + 32 + 31], 1.f);
  tc::ExtractFeatures(tc::FeatureLayout::Indoor(), b, f.data());
  EXPECT_FLOAT_EQ(f[0], 0.4f);
  EXPECT_FLOAT_EQ(f[1], 0.6f);
}

TEST(Features, BadInputsRejected) {
  tc::BlockSample b;
  b.key = {4, 5, 6};
  b.hue_histogram[7] = std::numeric_limits<float>::quiet_NaN();
  const std::string e = ErrorOf([&] { tc::FeatureMatrix(tc::FeatureLayout::Outdoor(), {b}); });
  EXPECT_NE(e.find("(4, 5, 6)"), std::string::npos) << e;
  EXPECT_NE(e.find("hue_histogram[7] is not finite"), std::string::npos) << e;

  const std::string wrong = ErrorOf([] {
    tc::ValidateFeatureMatrix(tc::FeatureLayout::Outdoor(), cv::Mat::zeros(3, 10, CV_32F));
  });
  EXPECT_NE(wrong.find("have 10 values"), std::string::npos) << wrong;
  EXPECT_NE(wrong.find("needs 65"), std::string::npos) << wrong;

  cv::Mat m = cv::Mat::zeros(2, 65, CV_32F);
  m.at<float>(1, 9) = std::numeric_limits<float>::infinity();
  const std::string inf = ErrorOf([&] { tc::ValidateFeatureMatrix(tc::FeatureLayout::Outdoor(), m); });
  EXPECT_NE(inf.find("feature vector 1 value 9 is not finite"), std::string::npos) << inf;
}

TEST(RandomTrees, ProbabilitiesAreVoteFractions) {
  const auto map = Map(5, 16, 16);
  const auto set = tc::BuildLabelledSet({map}, tc::FeatureLayout::Outdoor(), 8, 1);
  tc::ClassifierOptions o;
  o.mutable_random_trees()->set_trees(31);
  o.mutable_random_trees()->set_max_depth(6);
  tc::RandomTreesClassifier rt(tc::FeatureLayout::Outdoor(), 8, o);
  rt.Train(set.features, set.labels);
  ASSERT_EQ(rt.tree_count(), 31);
  const cv::Mat p = rt.PredictProbabilities(set.features);
  ASSERT_EQ(p.cols, 8);
  // Walk every tree ourselves and count its leaf's class.
  const auto forest = rt.forest();
  const auto& roots = forest->getRoots();
  const auto& nodes = forest->getNodes();
  const auto& splits = forest->getSplits();
  for (int i = 0; i < set.features.rows; ++i) {
    std::vector<int> votes(8, 0);
    const float* x = set.features.ptr<float>(i);
    for (int root : roots) {
      int n = root;
      while (nodes[n].split >= 0) {
        const auto& s = splits[nodes[n].split];
        n = x[s.varIdx] <= s.c ? nodes[n].left : nodes[n].right;
      }
      ++votes[static_cast<int>(std::lround(nodes[n].value))];
    }
    double sum = 0.0;
    for (int c = 0; c < 8; ++c) {
      EXPECT_NEAR(p.at<float>(i, c), votes[c] / 31.0, 1e-6) << "sample " << i << " class " << c;
      sum += p.at<float>(i, c);
    }
    EXPECT_NEAR(sum, 1.0, 1e-5);
  }
}

TEST(RandomTrees, TrainingIsReproducible) {
  const auto map = Map(6, 12, 12);
  const auto set = tc::BuildLabelledSet({map}, tc::FeatureLayout::Outdoor(), 8, 1);
  tc::ClassifierOptions o;
  o.mutable_random_trees()->set_trees(20);
  tc::RandomTreesClassifier a(tc::FeatureLayout::Outdoor(), 8, o), b(tc::FeatureLayout::Outdoor(), 8, o);
  a.Train(set.features, set.labels);
  b.Train(set.features, set.labels);
  EXPECT_EQ(cv::norm(a.PredictProbabilities(set.features), b.PredictProbabilities(set.features),
                     cv::NORM_INF), 0.0);
}

TEST_F(ClassifierTest, SvmProbabilitiesAreDistributions) {
  const cv::Mat f = tc::FeatureMatrix(model_->metadata.layout, *test_map_);
  const cv::Mat p = model_->svm->PredictProbabilities(f);
  for (int i = 0; i < p.rows; ++i) {
    EXPECT_NEAR(cv::sum(p.row(i))[0], 1.0, 1e-4);
  }
  EXPECT_GT(model_->svm->temperature(), 0.0);
}

TEST_F(ClassifierTest, OrderingSvmRtCrf) {
  const tc::CrfOptions& crf = model_->options.crf();
  const double svm = Accuracy(*test_map_, tc::ClassifyMap(*model_, *test_map_, "svm", crf).labels);
  const double rt = Accuracy(*test_map_, tc::ClassifyMap(*model_, *test_map_, "rt", crf).labels);
  const double rt_crf = Accuracy(*test_map_, tc::ClassifyMap(*model_, *test_map_, "rt_crf", crf).labels);
  std::cout << "held-out synthetic map accuracy: svm " << svm << ", rt " << rt << ", rt_crf "
            << rt_crf << "\n";
  EXPECT_GT(rt, svm + 0.03);    // height matters only for some classes
  EXPECT_GT(rt_crf, rt + 0.03);  // spatially coherent labels, isolated feature errors
}

TEST_F(ClassifierTest, LearnedThetaImprovesPseudoLikelihood) {
  const auto& s = model_->metadata.crf_learning;
  EXPECT_GT(s.labelled_blocks, 1000u);
  EXPECT_GT(s.final_pll, s.initial_pll + 0.01) << s.initial_pll << " -> " << s.final_pll;
  // On held-out data too.
  std::vector<tc::CrfTrainingMap> held_out(1);
  held_out[0].samples = *test_map_;
  held_out[0].unaries =
      tc::ComputeUnaries(*model_, tc::FeatureMatrix(model_->metadata.layout, *test_map_));
  const double initial = tc::PseudoLogLikelihood(
      held_out, tc::CrfParameters::Initial(model_->options.crf(), model_->class_count()));
  const double learned = tc::PseudoLogLikelihood(held_out, model_->crf);
  std::cout << "held-out pseudo-log-likelihood: initial " << initial << ", learned " << learned << "\n";
  EXPECT_GT(learned, initial);
  for (double t : model_->crf.theta_node) EXPECT_GE(t, 0.0);
  // The cross-fitted check of TrainModel: RT alone and with the learned CRF on unseen tiles.
  EXPECT_GT(s.unary_accuracy, 0.5);
  EXPECT_LE(s.unary_accuracy, 1.0);
  EXPECT_GT(s.crf_accuracy, s.unary_accuracy) << s.unary_accuracy << " -> " << s.crf_accuracy;
  EXPECT_LE(s.crf_accuracy, 1.0);
}

TEST_F(ClassifierTest, IncrementalEqualsFullInference) {
  const tc::CrfOptions crf = model_->options.crf();
  std::vector<tc::BlockSample> map = *test_map_;
  const cv::Mat f = tc::FeatureMatrix(model_->metadata.layout, map);
  cv::Mat p = model_->rt->PredictProbabilities(f);
  tc::CrfField field(model_->class_count(), model_->crf, crf);
  field.Upsert(map, p);
  field.InferAll();
  // Change a 3 x 3 x 2 patch: new classifier output (confident grass).
  std::vector<tc::BlockSample> changed;
  cv::Mat changed_p;
  for (size_t i = 0; i < map.size(); ++i) {
    const auto& k = map[i].key;
    if (k.x >= 10 && k.x < 13 && k.y >= 6 && k.y < 9) {
      cv::Mat row = cv::Mat::zeros(1, model_->class_count(), CV_32F);
      row.at<float>(0) = 0.9f;
      row.at<float>(1) = 0.1f;
      row.copyTo(p.row(static_cast<int>(i)));
      changed.push_back(map[i]);
      changed_p.push_back(row);
    }
  }
  ASSERT_EQ(changed.size(), 18u);
  field.Upsert(changed, changed_p);
  std::vector<tc::BlockKey> keys;
  for (const auto& b : changed) keys.push_back(b.key);
  const tc::InferenceStats inc = field.Update(keys, 6);
  EXPECT_LT(inc.nodes_inferred, map.size() / 2);

  tc::InferenceStats full_stats;
  const std::vector<uint8_t> full = tc::InferLabels(map, p, model_->crf, crf, &full_stats);
  EXPECT_TRUE(full_stats.converged);
  size_t differ = 0;
  for (size_t i = 0; i < map.size(); ++i) differ += field.Label(map[i].key) != full[i];
  EXPECT_LE(differ, map.size() / 200) << differ << " of " << map.size() << " labels differ";
  // The changed patch itself is relabelled as full inference labels it.
  for (size_t i = 0; i < map.size(); ++i) {
    const auto& k = map[i].key;
    if (k.x >= 10 && k.x < 13 && k.y >= 6 && k.y < 9) {
      EXPECT_EQ(field.Label(k), full[i]);
    }
  }
  tc::CrfField fresh(model_->class_count(), model_->crf, crf);
  fresh.Upsert(map, p);
  fresh.InferAll();
  EXPECT_NEAR(field.Energy(), fresh.Energy(), 0.01 * std::abs(fresh.Energy()));
  std::cout << "incremental: " << inc.nodes_inferred << " of " << map.size() << " blocks, "
            << inc.sweeps << " sweeps, " << differ << " labels differ from full inference\n";
}

// --- RegionLabeller: the service's incremental labelling, without DDS --------------------------

namespace {

// The map cut into regions of `r` blocks per edge, as the octree publishes them.
std::vector<tc::RegionBatch> Regions(const std::vector<tc::BlockSample>& map, int r) {
  auto floor_div = [](int32_t a, int32_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); };
  std::map<terrain::map_types::RegionKey, tc::RegionBatch> by_key;
  for (const tc::BlockSample& s : map) {
    const terrain::map_types::RegionKey k{floor_div(s.key.x, r), floor_div(s.key.y, r),
                                          floor_div(s.key.z, r)};
    tc::RegionBatch& b = by_key[k];
    b.region = k;
    b.shard = terrain::map_types::ShardOf(k);
    b.map_version = 1;
    b.samples.push_back(s);
  }
  std::vector<tc::RegionBatch> out;
  for (auto& [k, b] : by_key) {
    std::sort(b.samples.begin(), b.samples.end(),
              [](const tc::BlockSample& a, const tc::BlockSample& c) {
                return tc::BlockKeyLess()(a.key, c.key);
              });
    out.push_back(std::move(b));
  }
  return out;
}

// Offers the regions one by one (a Process after each, as batches trickle in), then lets the
// input settle; returns the last published label of every block.
std::map<tc::BlockKey, uint8_t> Settle(const tc::TerrainModel& model,
                                       const std::vector<tc::RegionBatch>& regions,
                                       size_t* publications) {
  tc::RegionLabellerOptions o;
  o.method = tc::kMethodRtCrf;
  o.settle_s = 1.0;
  o.crf = model.options.crf();
  tc::RegionLabeller labeller(model, o);
  const auto all = [](uint32_t) { return true; };
  std::map<tc::BlockKey, uint8_t> labels;
  auto take = [&](const tc::RegionLabeller::Step& step) {
    for (const tc::RegionLabels& l : step.to_publish) {
      for (size_t i = 0; i < l.keys.size(); ++i) labels[l.keys[i]] = l.labels[i];
      labeller.MarkPublished(l);
      ++*publications;
    }
  };
  auto t = std::chrono::steady_clock::time_point{} + std::chrono::hours(1);
  for (const tc::RegionBatch& r : regions) {
    EXPECT_EQ(labeller.Offer(r), tc::RegionLabeller::OfferStatus::kAccepted);
    take(labeller.Process(t, all));
    t += std::chrono::milliseconds(100);
  }
  // The same state again is a duplicate and changes nothing.
  EXPECT_EQ(labeller.Offer(regions.front()), tc::RegionLabeller::OfferStatus::kDuplicate);
  const tc::RegionLabeller::Step quiet = labeller.Process(t, all);
  EXPECT_TRUE(quiet.to_publish.empty());
  const tc::RegionLabeller::Step settled = labeller.Process(t + std::chrono::seconds(2), all);
  EXPECT_TRUE(settled.ran);
  EXPECT_TRUE(settled.full_inference);
  take(settled);
  EXPECT_FALSE(labeller.Process(t + std::chrono::seconds(4), all).ran);  // nothing left to do
  EXPECT_EQ(labeller.region_count(), regions.size());
  return labels;
}

}  // namespace

TEST_F(ClassifierTest, RegionLabellerSettlesToTheOfflineLabelsInAnyArrivalOrder) {
  const std::vector<tc::BlockSample>& map = *test_map_;
  std::vector<tc::RegionBatch> regions = Regions(map, 8);
  ASSERT_GE(regions.size(), 9u);
  size_t forward_publications = 0, backward_publications = 0;
  const auto forward = Settle(*model_, regions, &forward_publications);
  std::reverse(regions.begin(), regions.end());
  const auto backward = Settle(*model_, regions, &backward_publications);
  EXPECT_GE(forward_publications, regions.size());  // every region at least once

  const tc::MapClassification offline =
      tc::ClassifyMap(*model_, map, tc::kMethodRtCrf, model_->options.crf());
  ASSERT_EQ(forward.size(), map.size());
  ASSERT_EQ(backward.size(), map.size());
  size_t differ_offline = 0, differ_order = 0;
  for (size_t i = 0; i < map.size(); ++i) {
    differ_offline += forward.at(map[i].key) != offline.labels[i];
    differ_order += forward.at(map[i].key) != backward.at(map[i].key);
  }
  EXPECT_EQ(differ_order, 0u) << "settled labels depend on the arrival order";
  EXPECT_EQ(differ_offline, 0u) << "settled labels differ from ClassifyMap";
}

// While more input waits (backlog), the CRF update waits for it, up to crf_coalesce_max_s:
// nothing is published for the deferred regions; the update over the union of every region is
// then InferAll (the settled state: the offline labels, the same BP messages as ClassifyMap,
// no settle pass left to run). A backlog that never ends does not hold the labels back beyond
// crf_coalesce_max_s.
TEST_F(ClassifierTest, RegionLabellerCoalescesTheCrfWhileABacklogWaits) {
  const std::vector<tc::BlockSample>& map = *test_map_;
  const std::vector<tc::RegionBatch> regions = Regions(map, 8);
  ASSERT_GE(regions.size(), 9u);
  const tc::MapClassification offline =
      tc::ClassifyMap(*model_, map, tc::kMethodRtCrf, model_->options.crf());
  tc::RegionLabellerOptions o;
  o.method = tc::kMethodRtCrf;
  o.settle_s = 1.0;
  o.crf_coalesce_max_s = 0.25;
  o.crf = model_->options.crf();
  const auto all = [](uint32_t) { return true; };
  const auto t0 = std::chrono::steady_clock::time_point{} + std::chrono::hours(1);
  {
    tc::RegionLabeller labeller(*model_, o);
    bool waiting = true;
    const auto backlog = [&waiting] { return waiting; };
    // The first cycle builds the (empty) field; the regions then arrive one per cycle while
    // more wait.
    labeller.Process(t0, all, backlog);
    for (size_t r = 0; r < regions.size(); ++r) {
      labeller.Offer(regions[r]);
      waiting = r + 1 < regions.size();
      const auto step = labeller.Process(t0 + std::chrono::milliseconds(r), all, backlog);
      EXPECT_TRUE(step.ran);
      if (waiting) {
        EXPECT_TRUE(step.crf_deferred) << "region " << r;
        EXPECT_TRUE(step.to_publish.empty()) << "region " << r;
      } else {
        EXPECT_FALSE(step.crf_deferred);
        EXPECT_TRUE(step.full_inference);  // every block: InferAll
        ASSERT_EQ(step.to_publish.size(), regions.size());
        std::map<tc::BlockKey, uint8_t> labels;
        for (const tc::RegionLabels& l : step.to_publish) {
          for (size_t i = 0; i < l.keys.size(); ++i) labels[l.keys[i]] = l.labels[i];
          labeller.MarkPublished(l);
        }
        size_t differ = 0;
        for (size_t i = 0; i < map.size(); ++i) differ += labels.at(map[i].key) != offline.labels[i];
        EXPECT_EQ(differ, 0u);
        EXPECT_EQ(step.crf.messages, offline.crf.messages);
      }
    }
    EXPECT_EQ(labeller.totals().deferred, regions.size() - 1);
    EXPECT_EQ(labeller.totals().incremental_runs, 0u);
    // Settled already: the quiet period runs nothing more.
    EXPECT_FALSE(labeller.Process(t0 + std::chrono::seconds(5), all, backlog).ran);
  }
  {
    // A backlog that never ends: the CRF runs once a change has waited crf_coalesce_max_s.
    tc::RegionLabeller labeller(*model_, o);
    const auto backlog = [] { return true; };
    labeller.Process(t0, all, backlog);
    labeller.Offer(regions[0]);
    EXPECT_TRUE(labeller.Process(t0 + std::chrono::milliseconds(10), all, backlog).crf_deferred);
    labeller.Offer(regions[1]);
    EXPECT_TRUE(labeller.Process(t0 + std::chrono::milliseconds(200), all, backlog).crf_deferred);
    const auto step = labeller.Process(t0 + std::chrono::milliseconds(300), all, backlog);
    EXPECT_FALSE(step.crf_deferred);
    EXPECT_EQ(step.to_publish.size(), 2u);
  }
}

TEST_F(ClassifierTest, RegionLabellerPublishesOnlyOwnRegionsAndRejectsBadOptions) {
  const std::vector<tc::RegionBatch> regions = Regions(*test_map_, 8);
  tc::RegionLabellerOptions o;
  o.method = tc::kMethodRt;
  tc::RegionLabeller labeller(*model_, o);
  const uint32_t mine = regions.front().shard;
  const auto own = [mine](uint32_t shard) { return shard == mine; };
  for (const tc::RegionBatch& r : regions) labeller.Offer(r);
  const tc::RegionLabeller::Step step = labeller.Process(std::chrono::steady_clock::now(), own);
  ASSERT_FALSE(step.to_publish.empty());
  for (const tc::RegionLabels& l : step.to_publish) EXPECT_EQ(l.shard, mine);
  EXPECT_EQ(step.to_publish.size(), labeller.CountRegions(own));
  // rt: labels are the classifier's argmax, published with its probabilities.
  const tc::RegionLabels& l = step.to_publish.front();
  for (size_t i = 0; i < l.keys.size(); ++i) {
    const float* row = l.probabilities.ptr<float>(static_cast<int>(i));
    EXPECT_EQ(l.labels[i], std::max_element(row, row + l.probabilities.cols) - row);
  }
  o.method = "knn";
  EXPECT_NE(ErrorOf([&] { tc::RegionLabeller bad(*model_, o); }).find("unknown method 'knn'"),
            std::string::npos);
  o.method = tc::kMethodRt;
  o.region_size_blocks = 0;
  EXPECT_NE(ErrorOf([&] { tc::RegionLabeller bad(*model_, o); }).find("region_size_blocks"),
            std::string::npos);
}

TEST_F(ClassifierTest, SaveLoadRoundTrip) {
  const std::string dir = terrain::testing::FreshTempDir("classifier_test_roundtrip", false).string();
  tc::SaveModel(*model_, dir);
  EXPECT_TRUE(fs::exists(fs::path(dir) / "rt.yml.gz"));
  EXPECT_TRUE(fs::exists(fs::path(dir) / "svm.yml.gz"));
  EXPECT_TRUE(fs::exists(fs::path(dir) / "model.json"));
  // Saved again over itself: the temporary files are renamed away, nothing else is left.
  tc::SaveModel(*model_, dir);
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.insert(entry.path().filename().string());
  EXPECT_EQ(names, (std::set<std::string>{"model.json", "rt.yml.gz", "svm.yml.gz"}));
  const tc::TerrainModel loaded = tc::LoadModel(dir, tc::FeatureLayout::Outdoor(),
                                                terrain::classes::Catalogue::Outdoor());
  EXPECT_EQ(loaded.metadata.model_id, model_->metadata.model_id);
  EXPECT_EQ(loaded.crf.theta_node, model_->crf.theta_node);
  EXPECT_EQ(loaded.metadata.crf_learning.crf_accuracy, model_->metadata.crf_learning.crf_accuracy);
  EXPECT_EQ(loaded.metadata.crf_learning.unary_accuracy, model_->metadata.crf_learning.unary_accuracy);
  const cv::Mat f = tc::FeatureMatrix(model_->metadata.layout, *test_map_);
  EXPECT_EQ(cv::norm(loaded.rt->PredictProbabilities(f), model_->rt->PredictProbabilities(f),
                     cv::NORM_INF), 0.0);
  EXPECT_LT(cv::norm(loaded.svm->PredictProbabilities(f), model_->svm->PredictProbabilities(f),
                     cv::NORM_INF), 1e-5);
  const auto crf = model_->options.crf();
  EXPECT_EQ(tc::ClassifyMap(loaded, *test_map_, "rt_crf", crf).labels,
            tc::ClassifyMap(*model_, *test_map_, "rt_crf", crf).labels);
  EXPECT_EQ(tc::ClassifyMap(loaded, *test_map_, "svm", crf).labels,
            tc::ClassifyMap(*model_, *test_map_, "svm", crf).labels);
  fs::remove_all(dir);
}

TEST_F(ClassifierTest, MismatchedModelRefused) {
  const std::string dir = terrain::testing::FreshTempDir("classifier_test_mismatch", false).string();
  tc::SaveModel(*model_, dir);
  const std::string layout = ErrorOf([&] {
    tc::LoadModel(dir, tc::FeatureLayout::Indoor(), terrain::classes::Catalogue::Outdoor());
  });
  EXPECT_NE(layout.find("feature layout 'outdoor' v1 (65 values) does not match the expected "
                        "layout 'indoor' v1 (2 values)"), std::string::npos) << layout;
  const std::string classes = ErrorOf([&] {
    tc::LoadModel(dir, tc::FeatureLayout::Outdoor(), terrain::classes::Catalogue::Indoor());
  });
  EXPECT_NE(classes.find("class list 'outdoor' [grass, bushes"), std::string::npos) << classes;
  EXPECT_NE(classes.find("expected 'indoor' [floor, grass"), std::string::npos) << classes;
  fs::remove_all(dir);
}

TEST_F(ClassifierTest, MissingOrCorruptFilesGiveClearErrors) {
  const std::string dir = terrain::testing::FreshTempDir("classifier_test_corrupt", false).string();
  EXPECT_NE(ErrorOf([&] { tc::LoadModel(dir); }).find("model directory missing"), std::string::npos);
  tc::SaveModel(*model_, dir);
  fs::remove(fs::path(dir) / "rt.yml.gz");
  std::string e = ErrorOf([&] { tc::LoadModel(dir); });
  EXPECT_NE(e.find("model file missing: " + (fs::path(dir) / "rt.yml.gz").string()), std::string::npos) << e;

  tc::SaveModel(*model_, dir);
  { std::ofstream(fs::path(dir) / "svm.yml.gz") << "this is not a model"; }
  e = ErrorOf([&] { tc::LoadModel(dir); });
  EXPECT_NE(e.find("corrupt svm file"), std::string::npos) << e;

  tc::SaveModel(*model_, dir);
  { std::ofstream(fs::path(dir) / "rt.yml.gz") << "%YAML:1.0\nfoo: [1, 2\n"; }
  e = ErrorOf([&] { tc::LoadModel(dir); });
  EXPECT_NE(e.find("corrupt random trees file"), std::string::npos) << e;

  tc::SaveModel(*model_, dir);
  { std::ofstream(fs::path(dir) / "model.json") << "{\"format_version\": 1, "; }
  e = ErrorOf([&] { tc::LoadModel(dir); });
  EXPECT_NE(e.find("corrupt model metadata"), std::string::npos) << e;
  fs::remove_all(dir);
}

TEST_F(ClassifierTest, PredictRejectsBadInput) {
  cv::Mat bad = cv::Mat::zeros(2, 65, CV_32F);
  bad.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(ErrorOf([&] { model_->rt->PredictProbabilities(bad); }).find("not finite"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { model_->svm->PredictProbabilities(cv::Mat::zeros(2, 64, CV_32F)); })
                .find("needs 65"), std::string::npos);
  tc::RandomTreesClassifier untrained(tc::FeatureLayout::Outdoor(), 8, SmallOptions());
  EXPECT_THROW(untrained.PredictProbabilities(cv::Mat::zeros(1, 65, CV_32F)), std::logic_error);
}

TEST_F(ClassifierTest, EvaluationJsonAndPng) {
  const auto report = tc::EvaluateModel(*model_, {*test_map_}, model_->options.crf(), 1,
                                        tc::EvaluationProtocol::kServicePath);
  ASSERT_EQ(report.size(), 3u);
  const auto j = nlohmann::json::parse(tc::ReportJson(report));
  for (const char* m : {"svm", "rt", "rt_crf"}) {
    ASSERT_TRUE(j.contains(m)) << m;
    const double a = j[m]["accuracy"].get<double>();
    EXPECT_GE(a, 0.0);
    EXPECT_LE(a, 1.0);
    EXPECT_TRUE(j[m]["per_class"].contains("pavement"));
    EXPECT_EQ(j[m]["confusion"]["matrix"].size(), 8u);
    int64_t total = 0;
    for (const auto& row : j[m]["confusion"]["matrix"]) for (const auto& v : row) total += v.get<int64_t>();
    EXPECT_EQ(total, static_cast<int64_t>(test_map_->size()));
    // The reliability table: every scored block in one bin, ECE in 0..1.
    int64_t binned = 0;
    for (const auto& b : j[m]["calibration"]["bins"]) binned += b["count"].get<int64_t>();
    EXPECT_EQ(binned, total);
    EXPECT_GE(j[m]["calibration"]["ece"].get<double>(), 0.0);
    EXPECT_LE(j[m]["calibration"]["ece"].get<double>(), 1.0);
  }
  std::cout << tc::ToText(report[2].evaluation, "rt_crf") << tc::ToText(report[2].calibration, "rt_crf");
  const std::string png = terrain::testing::FreshTempDir("classifier_test_confusion", false).string() + ".png";
  std::vector<std::pair<std::string, tc::Evaluation>> titled;
  for (const auto& m : report) titled.emplace_back(m.method, m.evaluation);
  tc::WriteConfusionPng(png, titled);
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  EXPECT_GT(img.cols, 3 * 400);
  fs::remove(png);
}

// Blocks without ground truth are scored in neither protocol; labelled-only classifies the
// labelled blocks alone (RT+CRF equals ClassifyMap of the labelled sub-map), the service path
// the whole map (RT+CRF equals ClassifyMap of the whole map, unlabelled blocks being CRF
// neighbours).
TEST_F(ClassifierTest, EvaluationProtocolsServicePathAndLabelledOnly) {
  std::vector<tc::BlockSample> map = *test_map_;
  std::vector<tc::BlockSample> labelled;
  std::vector<uint8_t> truth;
  for (tc::BlockSample& b : map) {
    if (b.key.x < 8) b.label = tc::kUnknownLabel;  // a strip without ground truth
    if (b.label != tc::kUnknownLabel) labelled.push_back(b);
    truth.push_back(b.label);
  }
  ASSERT_GT(labelled.size(), 0u);
  ASSERT_LT(labelled.size(), map.size());
  const tc::CrfOptions& crf = model_->options.crf();
  const auto left_out = tc::EvaluateModel(*model_, {map}, crf, 1, tc::EvaluationProtocol::kLabelledOnly);
  const auto service = tc::EvaluateModel(*model_, {map}, crf, 1, tc::EvaluationProtocol::kServicePath);
  ASSERT_EQ(left_out.size(), 3u);
  ASSERT_EQ(service.size(), 3u);
  for (size_t m = 0; m < 3; ++m) {
    EXPECT_EQ(left_out[m].evaluation.evaluated, static_cast<int64_t>(labelled.size())) << left_out[m].method;
    EXPECT_EQ(service[m].evaluation.evaluated, static_cast<int64_t>(labelled.size())) << service[m].method;
  }
  // Per-block methods do not depend on the other blocks.
  EXPECT_EQ(left_out[1].evaluation.confusion, service[1].evaluation.confusion);
  tc::Evaluation expected_left_out(model_->metadata.class_names), expected_service(model_->metadata.class_names);
  std::vector<uint8_t> labelled_truth;
  for (const auto& b : labelled) labelled_truth.push_back(b.label);
  expected_left_out.Add(labelled_truth, tc::ClassifyMap(*model_, labelled, tc::kMethodRtCrf, crf).labels);
  expected_service.Add(truth, tc::ClassifyMap(*model_, map, tc::kMethodRtCrf, crf).labels);
  EXPECT_EQ(left_out[2].evaluation.confusion, expected_left_out.confusion);
  EXPECT_EQ(service[2].evaluation.confusion, expected_service.confusion);
  EXPECT_STREQ(tc::ProtocolName(tc::EvaluationProtocol::kServicePath), "service path");
  EXPECT_STREQ(tc::ProtocolName(tc::EvaluationProtocol::kLabelledOnly), "labelled-only");
}

// Bad input: a map without any ground truth cannot be scored.
TEST_F(ClassifierTest, EvaluationRefusesAMapWithoutLabelledBlocks) {
  std::vector<tc::BlockSample> unlabelled = *test_map_;
  for (auto& b : unlabelled) b.label = tc::kUnknownLabel;
  EXPECT_NE(ErrorOf([&] {
              tc::EvaluateModel(*model_, {*test_map_, unlabelled}, model_->options.crf(), 1,
                                tc::EvaluationProtocol::kServicePath);
            }).find("evaluation map 1 (of 2) has no block with ground truth"),
            std::string::npos);
}

// progress_period: TrainModel logs its current step while OpenCV trains (which reports nothing).
TEST(Training, ReportsProgress) {
  tc::ClassifierOptions o = SmallOptions();
  o.mutable_random_trees()->set_trees(40);
  o.set_progress_period(0.01);
  ::testing::internal::CaptureStderr();
  tc::TrainModel({Map(21), Map(22)}, o);
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find("training: random trees on "), std::string::npos) << log;
  EXPECT_NE(log.find(" s in all)"), std::string::npos) << log;
  o.set_progress_period(0);
  ::testing::internal::CaptureStderr();
  tc::TrainModel({Map(21), Map(22)}, o);
  EXPECT_EQ(::testing::internal::GetCapturedStderr().find("training: "), std::string::npos);
}

TEST(Evaluation, CountsAndMetrics) {
  tc::Evaluation e({"a", "b"});
  e.Add({0, 0, 1, 1, 255}, {0, 1, 1, 1, 0});
  EXPECT_EQ(e.evaluated, 4);
  EXPECT_DOUBLE_EQ(e.accuracy, 0.75);
  EXPECT_DOUBLE_EQ(e.per_class[0].recall, 0.5);
  EXPECT_DOUBLE_EQ(e.per_class[1].precision, 2.0 / 3.0);
  EXPECT_EQ(e.confusion[0][1], 1);
  EXPECT_THROW(e.Add({0}, {0, 1}), std::invalid_argument);
}

TEST(LabelledSet, SkipsUnknownAndRejectsBadLabels) {
  auto map = Map(3, 6, 6);
  map[0].label = tc::kUnknownLabel;
  map[1].point_count = 0;
  const auto set = tc::BuildLabelledSet({map}, tc::FeatureLayout::Outdoor(), 8, 1);
  EXPECT_EQ(set.features.rows, static_cast<int>(map.size()) - 2);
  map[5].label = 9;
  const std::string e = ErrorOf([&] { tc::BuildLabelledSet({map}, tc::FeatureLayout::Outdoor(), 8, 1); });
  EXPECT_NE(e.find("label 9 is not one of the 8 class ids"), std::string::npos) << e;
}

TEST(LabelledSet, CrossFittingFoldsAreSpatialTilesOfEveryMap) {
  // Three maps; class 7 occurs only in the last (as walls occur only in the plaza preset).
  std::vector<std::vector<tc::BlockSample>> maps = {Map(1, 30, 30), Map(2, 30, 30), Map(3, 30, 30)};
  for (auto& m : maps) {
    for (auto& b : m) {
      if (b.label == 7) b.label = 6;
    }
  }
  for (size_t i = 0; i < maps[2].size(); i += 5) maps[2][i].label = 7;
  const tc::LabelledSet set = tc::BuildLabelledSet(maps, tc::FeatureLayout::Outdoor(), 8, 1);
  const std::vector<int> fold = tc::CrossFittingFolds(maps, set, 3, 6, 42);
  ASSERT_EQ(fold.size(), set.origin.size());
  EXPECT_EQ(fold, tc::CrossFittingFolds(maps, set, 3, 6, 42));  // seeded, reproducible
  EXPECT_NE(fold, tc::CrossFittingFolds(maps, set, 3, 6, 43));
  std::vector<std::vector<std::set<int>>> classes_outside(3, std::vector<std::set<int>>(1));
  std::map<std::tuple<int, int, int>, std::set<int>> folds_of_tile;
  std::vector<std::set<int>> maps_in_fold(3);
  for (size_t r = 0; r < fold.size(); ++r) {
    ASSERT_GE(fold[r], 0);
    ASSERT_LT(fold[r], 3);
    const auto& b = maps[set.origin[r].first][set.origin[r].second];
    folds_of_tile[{set.origin[r].first, b.key.x / 6, b.key.y / 6}].insert(fold[r]);
    maps_in_fold[fold[r]].insert(set.origin[r].first);
    for (int f = 0; f < 3; ++f) {
      if (f != fold[r]) classes_outside[f][0].insert(set.labels.at<int>(static_cast<int>(r)));
    }
  }
  for (const auto& [tile, folds] : folds_of_tile) EXPECT_EQ(folds.size(), 1u);  // a tile is one fold
  for (int f = 0; f < 3; ++f) {
    EXPECT_EQ(maps_in_fold[f].size(), 3u) << "fold " << f;           // every map in every fold
    EXPECT_EQ(classes_outside[f][0].count(7), 1u) << "fold " << f;   // the rare class is trained
  }
  EXPECT_THROW(tc::CrossFittingFolds(maps, set, 0, 6, 1), std::invalid_argument);
}

TEST(Crf, RejectsBadInput) {
  const auto map = Map(4, 5, 5);
  tc::CrfOptions o;
  const auto params = tc::CrfParameters::Initial(o, 8);
  tc::CrfField field(8, params, o);
  EXPECT_THROW(field.Upsert(map, cv::Mat::ones(3, 8, CV_32F)), std::invalid_argument);
  auto bad = map;
  bad[2].mean_rgb[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(field.Upsert(bad, cv::Mat::ones(static_cast<int>(map.size()), 8, CV_32F) / 8),
               std::invalid_argument);
  auto dup = map;
  dup[1].key = dup[0].key;
  EXPECT_NE(ErrorOf([&] { tc::InferLabels(dup, cv::Mat::ones(static_cast<int>(map.size()), 8, CV_32F) / 8, params, o); })
                .find("two blocks share the key (0, 0, 0)"), std::string::npos);
  auto negative = params;
  negative.theta_edge[3] = -1;
  EXPECT_THROW(tc::CrfField(8, negative, o), std::invalid_argument);
}

TEST(Crf, SmoothsIsolatedErrorOnChain) {
  // A 1-D chain of 5 identical-looking blocks; the middle one is weakly classified otherwise.
  std::vector<tc::BlockSample> chain(5);
  for (int i = 0; i < 5; ++i) chain[i].key = {i, 0, 0};
  cv::Mat p(5, 2, CV_32F);
  for (int i = 0; i < 5; ++i) {
    p.at<float>(i, 0) = i == 2 ? 0.4f : 0.9f;
    p.at<float>(i, 1) = 1.f - p.at<float>(i, 0);
  }
  tc::CrfOptions o;
  auto params = tc::CrfParameters::Initial(o, 2);
  params.theta_edge = {0.25, 0.25, 0.25, 0.25};
  const auto labels = tc::InferLabels(chain, p, params, o);
  EXPECT_EQ(labels, std::vector<uint8_t>(5, 0));
  params.theta_edge = {0, 0, 0, 0};
  EXPECT_EQ(tc::InferLabels(chain, p, params, o)[2], 1);
}

namespace {

// Exact marginals of a small field by enumerating every labelling, from the energy of crf.h.
std::vector<std::vector<double>> BruteForceMarginals(const std::vector<tc::BlockSample>& blocks,
                                                     const tc::BlockUnaries& unaries,
                                                     const tc::CrfParameters& p, int L) {
  const size_t n = blocks.size();
  const auto nbr = tc::BuildNeighbourhood(blocks);
  std::vector<std::vector<double>> marginal(n, std::vector<double>(L, 0.0));
  std::vector<int> s(n, 0);
  double z = 0.0;
  const auto known = [&](size_t i) { return unaries.no_class.empty() ? 1.0 : 1.0 - unaries.no_class[i]; };
  for (;;) {
    double e = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const double q = p.ObservationQuality(blocks[i].point_count);
      const double trust = p.theta_node[s[i] * 2] * (1 - q) + p.theta_node[s[i] * 2 + 1] * q;
      e += trust * -std::log(std::max<double>(unaries.probabilities.at<float>(static_cast<int>(i), s[i]), p.min_probability));
      const auto fi = tc::InferenceFeatures(blocks[i], p);
      for (int d = 0; d < 6; d += 2) {  // each edge once, from its lower end
        const int j = nbr[i][d];
        if (j < 0 || s[i] == s[j]) continue;
        const auto fj = tc::InferenceFeatures(blocks[j], p);
        double w = 0.0;
        for (int k = 0; k < 4; ++k) {
          const double diff = fi[k] - fj[k];
          w += p.theta_edge[tc::EdgeTypeOf(d) * 4 + k] * std::exp(-p.beta * diff * diff);
        }
        const int pair = tc::CrfParameters::PairIndex(L, d, s[i], s[j]);
        e += known(i) * known(j) * (w + (p.theta_pair.empty() ? 0.0 : p.theta_pair[pair]));
      }
    }
    const double weight = std::exp(-e);
    z += weight;
    for (size_t i = 0; i < n; ++i) marginal[i][s[i]] += weight;
    size_t k = 0;
    while (k < n && ++s[k] == L) s[k++] = 0;
    if (k == n) break;
  }
  for (auto& m : marginal) for (double& v : m) v /= z;
  return marginal;
}

std::vector<tc::BlockSample> Chain(int n, int direction_axis) {
  std::vector<tc::BlockSample> chain(n);
  for (int i = 0; i < n; ++i) {
    chain[i].key = {direction_axis == 0 ? i : 0, 0, direction_axis == 2 ? i : 0};
    chain[i].point_count = 50 + 300 * i;
    chain[i].mean_rgb = {100.f + 10 * i, 90.f, 80.f};
    chain[i].median_height = 0.05f * i;
  }
  return chain;
}

}  // namespace

// Sum-product BP is exact on a tree: on chains (horizontal and vertical, Potts and class pairs,
// with a no-class neighbour) the published probabilities equal the enumerated marginals.
TEST(Crf, SumProductGivesTheExactMarginalsOfAChain) {
  const int L = 3;
  tc::CrfOptions o;
  o.set_max_iterations(200);
  o.set_tolerance(1e-7);
  for (int axis : {0, 2}) {
    for (bool pairs : {false, true}) {
      auto chain = Chain(4, axis);
      tc::BlockUnaries u;
      u.probabilities = (cv::Mat_<float>(4, 3) << 0.6f, 0.3f, 0.1f, 0.2f, 0.5f, 0.3f, 0.45f, 0.45f, 0.1f, 0.1f, 0.2f, 0.7f);
      u.no_class = {0.f, 0.1f, 0.f, 0.8f};
      o.set_class_pairs(pairs);
      auto params = tc::CrfParameters::Initial(o, L);
      params.theta_node = {0.8, 1.2, 1.0, 0.7, 0.9, 1.1};
      params.theta_edge = {0.5, 0.4, 0.3, 0.6, 0.2, 0.7, 0.1, 0.3};
      if (pairs) {
        for (size_t k = 0; k < params.theta_pair.size(); ++k) params.theta_pair[k] = 0.1 * static_cast<double>(k % 5);
      }
      tc::CrfField field(L, params, o);
      field.Upsert(chain, u);
      const auto stats = field.InferAll();
      EXPECT_TRUE(stats.converged);
      const auto exact = BruteForceMarginals(chain, u, params, L);
      for (size_t i = 0; i < chain.size(); ++i) {
        const auto p = field.Probabilities(chain[i].key);
        for (int l = 0; l < L; ++l) {
          EXPECT_NEAR(p[l], exact[i][l], 2e-4) << "axis " << axis << " pairs " << pairs << " block " << i << " class " << l;
        }
        const int argmax = static_cast<int>(std::max_element(exact[i].begin(), exact[i].end()) - exact[i].begin());
        EXPECT_EQ(field.Label(chain[i].key), argmax);
      }
    }
  }
}

// Energies far beyond exp()'s range (class-pair penalties of thousands of nats between blocks
// whose unaries disagree) must not turn the sum-product messages into inf or NaN: the messages
// are summed in the log domain.
TEST(Crf, SumProductMessagesStayFiniteUnderHugeEnergies) {
  const int L = 3;
  tc::CrfOptions o;
  o.set_class_pairs(true);
  for (int axis : {0, 2}) {
    auto chain = Chain(4, axis);
    tc::BlockUnaries u;
    u.probabilities = (cv::Mat_<float>(4, 3) << 0.98f, 0.01f, 0.01f, 0.01f, 0.98f, 0.01f, 0.01f, 0.01f, 0.98f, 0.98f, 0.01f, 0.01f);
    u.no_class = {0.f, 0.f, 0.f, 0.f};
    auto params = tc::CrfParameters::Initial(o, L);
    params.theta_edge = {50, 50, 50, 50, 50, 50, 50, 50};
    for (double& w : params.theta_pair) w = 3000.0;
    tc::CrfField field(L, params, o);
    field.Upsert(chain, u);
    field.InferAll();
    for (const auto& b : chain) {
      const auto p = field.Probabilities(b.key);
      double sum = 0.0;
      for (int l = 0; l < L; ++l) {
        ASSERT_TRUE(std::isfinite(p[l])) << "axis " << axis << " class " << l;
        sum += p[l];
      }
      EXPECT_NEAR(sum, 1.0, 1e-4);
      EXPECT_GE(field.Label(b.key), 0);
    }
  }
}

// The published probabilities are the marginals tempered by belief_temperature:
// P_T(l) proportional to P_1(l)^(1/T), the same labels; FitBeliefTemperature picks the T that
// makes over-confident marginals (strong edges over noisy unaries) fit the truth better, and
// lowers their calibration error.
TEST(Crf, BeliefTemperatureTempersTheMarginalsAndIsFittedToTheTruth) {
  const int L = 3;
  tc::CrfOptions o;
  o.set_class_pairs(false);
  auto chain = Chain(6, 0);
  tc::BlockUnaries u;
  u.probabilities = (cv::Mat_<float>(6, 3) << 0.5f, 0.3f, 0.2f, 0.4f, 0.4f, 0.2f, 0.3f, 0.5f, 0.2f, 0.6f, 0.2f, 0.2f,
                     0.2f, 0.5f, 0.3f, 0.5f, 0.25f, 0.25f);
  auto params = tc::CrfParameters::Initial(o, L);
  tc::CrfField at_one(L, params, o);
  at_one.Upsert(chain, u);
  at_one.InferAll();
  params.belief_temperature = 2.0;
  tc::CrfField at_two(L, params, o);
  at_two.Upsert(chain, u);
  at_two.InferAll();
  for (const auto& b : chain) {
    const auto p1 = at_one.Probabilities(b.key);
    const auto p2 = at_two.Probabilities(b.key);
    double z = 0.0;
    for (int l = 0; l < L; ++l) z += std::sqrt(p1[l]);
    for (int l = 0; l < L; ++l) EXPECT_NEAR(p2[l], std::sqrt(p1[l]) / z, 1e-5);
    EXPECT_EQ(at_one.Label(b.key), at_two.Label(b.key));
  }
  params.belief_temperature = 0.01;
  EXPECT_NE(ErrorOf([&] { params.Validate(L); }).find("belief_temperature"), std::string::npos);

  // Over-confident marginals: a strongly smoothing CRF over RT-like unaries of a synthetic map
  // whose RT is often wrong.
  std::vector<tc::CrfTrainingMap> maps(1);
  maps[0].samples = Map(41);
  const int K = 8;
  maps[0].unaries.probabilities = cv::Mat(static_cast<int>(maps[0].samples.size()), K, CV_32F);
  uint64_t state = 12345;
  for (size_t i = 0; i < maps[0].samples.size(); ++i) {
    float* row = maps[0].unaries.probabilities.ptr<float>(static_cast<int>(i));
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const bool wrong = (state >> 33) % 4 == 0;
    const int truth = maps[0].samples[i].label < K ? maps[0].samples[i].label : 0;
    const int guess = wrong ? (truth + 1) % K : truth;
    for (int l = 0; l < K; ++l) row[l] = l == guess ? 0.65f : 0.05f;
  }
  auto strong = tc::CrfParameters::Initial(o, K);
  for (double& w : strong.theta_edge) w = 2.0;
  double before = -1, after = -1;
  const double t = tc::FitBeliefTemperature(maps, strong, o, &before, &after);
  EXPECT_GT(t, 1.0);
  EXPECT_LT(t, 9.9);  // inside the search range
  EXPECT_LT(after, before);
  EXPECT_THROW(tc::FitBeliefTemperature({}, strong, o), std::invalid_argument);
}

// The pseudo-likelihood's analytic gradient (what learning ascends) equals central finite
// differences in every parameter: node trusts of both observation levels, the horizontal and
// vertical edge weights and the class pairs, on a map with unlabelled blocks (their expected
// disagreement) and no-class probabilities.
TEST(Crf, PseudoLikelihoodGradientMatchesFiniteDifferences) {
  const int K = 8;
  std::vector<tc::CrfTrainingMap> maps(1);
  maps[0].samples = Map(51, 10, 10);
  const int n = static_cast<int>(maps[0].samples.size());
  maps[0].unaries.probabilities = cv::Mat(n, K, CV_32F);
  maps[0].unaries.no_class.resize(static_cast<size_t>(n));
  uint64_t state = 99;
  const auto next = [&state] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (int i = 0; i < n; ++i) {
    float* row = maps[0].unaries.probabilities.ptr<float>(i);
    double z = 0.0;
    for (int l = 0; l < K; ++l) z += (row[l] = static_cast<float>(0.05 + next()));
    for (int l = 0; l < K; ++l) row[l] = static_cast<float>(row[l] / z);
    maps[0].unaries.no_class[static_cast<size_t>(i)] = static_cast<float>(0.3 * next());
    maps[0].samples[static_cast<size_t>(i)].point_count = static_cast<uint32_t>(20 + 400 * next());
    if (next() < 0.25) maps[0].samples[static_cast<size_t>(i)].label = tc::kUnknownLabel;
  }
  tc::CrfOptions o;
  o.set_class_pairs(true);
  auto params = tc::CrfParameters::Initial(o, K);
  for (double& v : params.theta_node) v = 0.5 + next();
  for (double& v : params.theta_edge) v = 0.1 + next();
  for (double& v : params.theta_pair) v = 0.1 + 0.5 * next();
  const std::vector<double> grad = tc::PseudoLogLikelihoodGradient(maps, params);
  ASSERT_EQ(grad.size(), params.theta_node.size() + params.theta_edge.size() + params.theta_pair.size());
  const double h = 1e-4;
  size_t index = 0;
  const auto check = [&](double& parameter, const std::string& name) {
    const double saved = parameter;
    parameter = saved + h;
    const double up = tc::PseudoLogLikelihood(maps, params);
    parameter = saved - h;
    const double down = tc::PseudoLogLikelihood(maps, params);
    parameter = saved;
    const double numeric = (up - down) / (2 * h);
    EXPECT_NEAR(grad[index], numeric, 1e-6 + 1e-4 * std::abs(numeric)) << name;
    ++index;
  };
  for (size_t k = 0; k < params.theta_node.size(); ++k) check(params.theta_node[k], "theta_node " + std::to_string(k));
  for (size_t k = 0; k < params.theta_edge.size(); ++k) check(params.theta_edge[k], "theta_edge " + std::to_string(k));
  for (size_t k = 0; k < params.theta_pair.size(); ++k) check(params.theta_pair[k], "theta_pair " + std::to_string(k));
}

TEST(Crf, PairIndexIsOneToOneAndSymmetricOnlyHorizontally) {
  const int L = 8;
  std::set<int> seen;
  for (int d : {0, 4}) {
    for (int s = 0; s < L; ++s) {
      for (int t = 0; t < L; ++t) {
        const int p = tc::CrfParameters::PairIndex(L, d, s, t);
        if (s == t) {
          EXPECT_EQ(p, -1);
          continue;
        }
        ASSERT_GE(p, 0);
        ASSERT_LT(p, tc::CrfParameters::PairCount(L));
        // The same pair seen from the other block: -x for +x, -z for +z.
        EXPECT_EQ(tc::CrfParameters::PairIndex(L, d + 1, t, s), p);
        if (d == 0) {
          EXPECT_EQ(tc::CrfParameters::PairIndex(L, d, t, s), p);  // horizontal: unordered
          if (s < t) seen.insert(p);
        } else {
          EXPECT_NE(tc::CrfParameters::PairIndex(L, d, t, s), p);  // vertical: below / above
          seen.insert(p);
        }
      }
    }
  }
  EXPECT_EQ(static_cast<int>(seen.size()), tc::CrfParameters::PairCount(L));
}

// A block that belongs to no known class does not pull its neighbour to its own guess, and a
// poorly observed block follows its neighbours where a well observed one keeps its label.
TEST(Crf, NoClassNeighboursAndPoorlyObservedBlocks) {
  tc::CrfOptions o;
  o.set_class_pairs(false);
  auto params = tc::CrfParameters::Initial(o, 2);
  params.theta_edge.fill(0.6);
  auto chain = Chain(3, 0);
  for (auto& b : chain) {
    b.mean_rgb = {100.f, 90.f, 80.f};
    b.median_height = 0.f;
    b.point_count = 5000;
  }
  // Block 0 is sure of class 1, block 1 mildly prefers class 0, block 2 is sure of class 0.
  tc::BlockUnaries u;
  u.probabilities = (cv::Mat_<float>(3, 2) << 0.02f, 0.98f, 0.6f, 0.4f, 0.98f, 0.02f);
  u.no_class = {0.f, 0.f, 0.f};
  params.theta_edge.fill(1.5);
  tc::CrfField smoothing(2, params, o);
  smoothing.Upsert(chain, u);
  smoothing.InferAll();
  // With block 0 a known class the two strong neighbours balance; block 1 keeps its own mild
  // preference. Block 0 of no known class: block 1 sees only block 2 and agrees with it strongly.
  const float with_known = smoothing.Probabilities(chain[1].key)[0];
  u.no_class = {0.99f, 0.f, 0.f};
  tc::CrfField cut(2, params, o);
  cut.Upsert(chain, u);
  cut.InferAll();
  const float with_no_class = cut.Probabilities(chain[1].key)[0];
  EXPECT_GT(with_no_class, with_known + 0.1f) << with_known << " -> " << with_no_class;

  // Observation: trust 0.2 when poorly observed, 2 when well observed.
  for (size_t l = 0; l < 2; ++l) {
    params.theta_node[l * 2] = 0.2;
    params.theta_node[l * 2 + 1] = 2.0;
  }
  params.theta_edge.fill(0.15);  // Potts weight 0.6 per neighbour
  u.no_class.clear();
  u.probabilities = (cv::Mat_<float>(3, 2) << 0.9f, 0.1f, 0.3f, 0.7f, 0.9f, 0.1f);  // middle disagrees
  chain[1].point_count = 5;
  tc::CrfField poor(2, params, o);
  poor.Upsert(chain, u);
  poor.InferAll();
  EXPECT_EQ(poor.Label(chain[1].key), 0);  // follows its neighbours
  chain[1].point_count = 100000;
  tc::CrfField well(2, params, o);
  well.Upsert(chain, u);
  well.InferAll();
  EXPECT_EQ(well.Label(chain[1].key), 1);  // keeps its own label
}

TEST(Calibration, ReliabilityTableAndExpectedError) {
  tc::Calibration c(10);
  // Four blocks at confidence 0.95 (3 right) and two at 0.55 (1 right), one unscored.
  cv::Mat p = (cv::Mat_<float>(7, 2) << 0.95f, 0.05f, 0.95f, 0.05f, 0.95f, 0.05f, 0.05f, 0.95f,
               0.55f, 0.45f, 0.45f, 0.55f, 0.5f, 0.5f);
  c.Add(p, {0, 0, 0, 1, 0, 1, 0}, {0, 0, 0, 0, 0, 0, 255});
  EXPECT_EQ(c.evaluated, 6);
  EXPECT_EQ(c.bins[9].count, 4);
  EXPECT_EQ(c.bins[9].correct, 3);
  EXPECT_EQ(c.bins[5].count, 2);
  EXPECT_EQ(c.bins[5].correct, 1);
  // (4 |0.95 - 0.75| + 2 |0.55 - 0.5|) / 6
  EXPECT_NEAR(c.ExpectedError(), (4 * 0.2 + 2 * 0.05) / 6, 1e-6);
  EXPECT_THROW(c.Add(p, {0, 0}, {0, 0}), std::invalid_argument);
  EXPECT_THROW(c.Add(p.rowRange(0, 1), {2}, {0}), std::invalid_argument);
}

// Training with a frame of no-class blocks around the maps (the simulator's apron) gives the
// model a no-class detector that finds them on a new map, is saved and loaded with the model,
// and keeps the CRF from smoothing the frame's guess into the map's border.
TEST(Training, NoClassDetectorFromNoClassBlocks) {
  std::vector<std::vector<tc::BlockSample>> maps;
  for (uint64_t seed : {21, 22}) {
    tc::SyntheticMapOptions so;
    so.seed = seed;
    so.no_class_border = 3;
    maps.push_back(tc::MakeSyntheticMap(so));
  }
  tc::ClassifierOptions options = SmallOptions();
  options.mutable_no_class()->set_trees(20);
  const tc::TerrainModel model = tc::TrainModel(maps, options);
  ASSERT_TRUE(model.no_class);
  tc::SyntheticMapOptions so;
  so.seed = 23;
  so.no_class_border = 3;
  const auto test = tc::MakeSyntheticMap(so);
  const tc::BlockUnaries u = tc::ComputeUnaries(model, tc::FeatureMatrix(model.metadata.layout, test));
  ASSERT_EQ(u.no_class.size(), test.size());
  double frame = 0, inside = 0;
  int n_frame = 0, n_inside = 0;
  for (size_t i = 0; i < test.size(); ++i) {
    (test[i].no_class ? frame : inside) += u.no_class[i];
    ++(test[i].no_class ? n_frame : n_inside);
  }
  EXPECT_GT(frame / n_frame, 0.8);
  EXPECT_LT(inside / n_inside, 0.2);
  const std::string dir = terrain::testing::FreshTempDir("classifier_test_no_class_model", false).string();
  tc::SaveModel(model, dir);
  EXPECT_TRUE(fs::exists(fs::path(dir) / "no_class.yml.gz"));
  const tc::TerrainModel loaded = tc::LoadModel(dir);
  ASSERT_TRUE(loaded.no_class);
  const tc::BlockUnaries lu = tc::ComputeUnaries(loaded, tc::FeatureMatrix(loaded.metadata.layout, test));
  EXPECT_EQ(lu.no_class, u.no_class);
  EXPECT_EQ(loaded.crf.theta_pair, model.crf.theta_pair);
  EXPECT_EQ(loaded.crf.belief_temperature, model.crf.belief_temperature);
  EXPECT_GE(model.metadata.crf_learning.ece, 0.0);
  EXPECT_LE(model.metadata.crf_learning.ece, model.metadata.crf_learning.ece_at_unit_temperature + 1e-9);
  // A model of the previous format is refused with the reason.
  {
    std::ifstream in(fs::path(dir) / "model.json");
    nlohmann::json j = nlohmann::json::parse(in);
    j["format_version"] = 1;
    std::ofstream(fs::path(dir) / "model.json") << j.dump();
  }
  EXPECT_NE(ErrorOf([&] { tc::LoadModel(dir); }).find("format version 1 is not the supported version 2"),
            std::string::npos);
  fs::remove_all(dir);
  // Without no-class examples no detector is trained.
  const tc::TerrainModel plain = tc::TrainModel({Map(31), Map(32)}, SmallOptions());
  EXPECT_FALSE(plain.no_class);
}

// ---------------------------------------------------------------------------------------------
// Layout "extended" (issue 23): f_out plus the octree's descriptors beyond the paper.

namespace {

std::vector<tc::BlockSample> ExtendedMap(uint64_t seed, double noise = 0.1) {
  tc::SyntheticMapOptions o;
  o.seed = seed;
  o.extended_noise = noise;
  return tc::MakeSyntheticMap(o);
}

}  // namespace

TEST(Features, ExtendedLayoutsAndGroups) {
  const tc::FeatureLayout e = tc::FeatureLayout::Extended();
  EXPECT_EQ(e.length, 65 + tc::kExtendedFeatureCount);
  EXPECT_EQ(e.Describe(), "'extended' v2 (94 values)");
  EXPECT_EQ(tc::FeatureLayout::ByName("extended"), e);
  EXPECT_TRUE(e.NeedsExtended());
  EXPECT_FALSE(tc::FeatureLayout::Outdoor().NeedsExtended());
  const tc::FeatureLayout sg = tc::FeatureLayout::ByName("extended/ground+shape");
  EXPECT_EQ(sg.length, 65 + 4 + 1);
  EXPECT_EQ(sg.extended_indices, (std::vector<int>{0, 1, 2, 3, 18}));  // groups in fixed order
  // The context group: the last 10 values; without it, the 84 values of version 1.
  const tc::FeatureLayout cx = tc::FeatureLayout::ByName("extended/context");
  EXPECT_EQ(cx.extended_indices, (std::vector<int>{19, 20, 21, 22, 23, 24, 25, 26, 27, 28}));
  const tc::FeatureLayout no_context = tc::FeatureLayout::ByName("extended/shape+extent+spread+value+chroma+ground");
  EXPECT_EQ(no_context.length, 84);
  EXPECT_EQ(no_context.Describe(), "'extended/shape+extent+spread+value+chroma+ground' v2 (84 values)");
  const tc::FeatureLayout nh = tc::FeatureLayout::ByName("extended/nohist+chroma");
  EXPECT_EQ(nh.length, 1 + 3);
  EXPECT_NE(ErrorOf([] { tc::FeatureLayout::ByName("extended/shape+colour"); })
                .find("feature layout 'extended/shape+colour': unknown group 'colour'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { tc::FeatureLayout::ByName("extended/shape+shape"); }).find("lists group 'shape' twice"),
            std::string::npos);
  // The paper's values come first and equal layout outdoor's; the groups follow.
  tc::BlockSample b = ExtendedMap(3)[5];
  std::vector<float> fe(static_cast<size_t>(e.length)), fo(65), fg(static_cast<size_t>(sg.length));
  tc::ExtractFeatures(e, b, fe.data());
  tc::ExtractFeatures(tc::FeatureLayout::Outdoor(), b, fo.data());
  tc::ExtractFeatures(sg, b, fg.data());
  EXPECT_TRUE(std::equal(fo.begin(), fo.end(), fe.begin()));
  std::vector<int> all = e.extended_indices;  // every descriptor once, in group order
  std::sort(all.begin(), all.end());
  for (int i = 0; i < tc::kExtendedFeatureCount; ++i) EXPECT_EQ(all[static_cast<size_t>(i)], i);
  for (size_t k = 0; k < e.extended_indices.size(); ++k) {
    EXPECT_EQ(fe[65 + k], b.extended[static_cast<size_t>(e.extended_indices[k])]);
  }
  EXPECT_EQ(fg[69], b.extended[18]);
  // A block computed without the descriptors is refused by an extended layout (and is fine for
  // the paper's).
  b.extended.clear();
  const std::string missing = ErrorOf([&] { tc::ExtractFeatures(e, b, fe.data()); });
  EXPECT_NE(missing.find("feature layout 'extended' v2 (94 values) needs the 29 extended block features, the block has 0"),
            std::string::npos)
      << missing;
  // A block of a map written before the context group (19 values) is refused too, even by a
  // layout without the context group (one count per version).
  b.extended.assign(19, 0.5f);
  const std::string first_slice = ErrorOf([&] { tc::ExtractFeatures(no_context, b, fe.data()); });
  EXPECT_NE(first_slice.find("needs the 29 extended block features, the block has 19 (a map or feature batch computed "
                             "without them, or before the context group: rebuild the map"),
            std::string::npos)
      << first_slice;
  EXPECT_NO_THROW(tc::ExtractFeatures(tc::FeatureLayout::Outdoor(), b, fo.data()));
  b.extended.assign(tc::kExtendedFeatureCount, 0.f);
  b.extended[7] = std::nanf("");
  EXPECT_NE(ErrorOf([&] { tc::ExtractFeatures(e, b, fe.data()); }).find("feature extended[7] is not finite"),
            std::string::npos);
}

TEST(Features, SyntheticExtendedValuesLeaveTheOtherValuesAlone) {
  const auto plain = Map(4), extended = ExtendedMap(4);
  ASSERT_EQ(plain.size(), extended.size());
  for (size_t i = 0; i < plain.size(); ++i) {
    EXPECT_TRUE(plain[i].extended.empty());
    ASSERT_EQ(extended[i].extended.size(), static_cast<size_t>(tc::kExtendedFeatureCount));
    EXPECT_EQ(plain[i].hue_histogram, extended[i].hue_histogram);
    EXPECT_EQ(plain[i].median_height, extended[i].median_height);
    EXPECT_EQ(plain[i].mean_rgb, extended[i].mean_rgb);
  }
}

TEST(ExtendedLayout, TrainsSavesLoadsAndRefusesMismatchedModelsAndMaps) {
  std::vector<std::vector<tc::BlockSample>> maps = {ExtendedMap(11), ExtendedMap(12)};
  tc::ClassifierOptions options = SmallOptions();
  options.set_layout("extended");
  const tc::TerrainModel model = tc::TrainModel(maps, options);
  EXPECT_EQ(model.metadata.layout, tc::FeatureLayout::Extended());
  EXPECT_NE(model.metadata.model_id.find("extended"), std::string::npos) << model.metadata.model_id;
  // The descriptors here carry the true class where the histograms are confused (15 % of the
  // blocks): the extended layout must beat the paper's on the same maps.
  tc::ClassifierOptions paper_options = SmallOptions();
  const tc::TerrainModel paper = tc::TrainModel(maps, paper_options);
  const auto test = ExtendedMap(99);
  const auto crf = model.options.crf();
  const double acc_extended = Accuracy(test, tc::ClassifyMap(model, test, "rt", crf).labels);
  const double acc_paper = Accuracy(test, tc::ClassifyMap(paper, test, "rt", crf).labels);
  EXPECT_GT(acc_extended, acc_paper + 0.05) << "extended " << acc_extended << " paper " << acc_paper;

  const std::string dir = terrain::testing::FreshTempDir("classifier_test_extended", false).string();
  tc::SaveModel(model, dir);
  const tc::TerrainModel loaded = tc::LoadModel(dir, tc::FeatureLayout::Extended(), terrain::classes::Catalogue::Outdoor());
  EXPECT_EQ(loaded.metadata.layout.extended_indices, tc::FeatureLayout::Extended().extended_indices);
  EXPECT_EQ(tc::ClassifyMap(loaded, test, "rt_crf", crf).labels, tc::ClassifyMap(model, test, "rt_crf", crf).labels);
  // A model of one layout where the other is expected.
  const std::string expected_paper =
      ErrorOf([&] { tc::LoadModel(dir, tc::FeatureLayout::Outdoor(), terrain::classes::Catalogue::Outdoor()); });
  EXPECT_NE(expected_paper.find("feature layout 'extended' v2 (94 values) does not match the expected layout "
                                "'outdoor' v1 (65 values)"),
            std::string::npos)
      << expected_paper;
  // A model of the layout's first version (84 values, before the context group) is refused.
  {
    const std::string v1_dir = dir + "_v1";
    fs::remove_all(v1_dir);
    fs::copy(dir, v1_dir, fs::copy_options::recursive);
    std::ifstream in(v1_dir + "/model.json");
    nlohmann::json j = nlohmann::json::parse(in);
    in.close();
    j["feature_layout"]["version"] = 1;
    j["feature_layout"]["length"] = 84;
    std::ofstream(v1_dir + "/model.json") << j.dump(2);
    const std::string v1 =
        ErrorOf([&] { tc::LoadModel(v1_dir, tc::FeatureLayout::Extended(), terrain::classes::Catalogue::Outdoor()); });
    EXPECT_NE(v1.find("feature layout 'extended' v1 (84 values) is not this version's 'extended' v2 (94 values) "
                      "(train the model again)"),
              std::string::npos)
        << v1;
    fs::remove_all(v1_dir);
  }
  // A map computed without the descriptors (an older map, or a batch without them).
  const std::string old_map = ErrorOf([&] { tc::ClassifyMap(loaded, Map(99), "rt_crf", crf); });
  EXPECT_NE(old_map.find("needs the 29 extended block features, the block has 0"), std::string::npos) << old_map;
  // The paper's layout is indifferent to the descriptors: same labels with and without them.
  EXPECT_EQ(tc::ClassifyMap(paper, test, "rt_crf", crf).labels, tc::ClassifyMap(paper, Map(99), "rt_crf", crf).labels);
  fs::remove_all(dir);
}
