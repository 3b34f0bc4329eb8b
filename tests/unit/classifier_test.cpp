// Unit tests of terrain_classifier (issue 6): features, Random Trees votes (eq. 7), SVM baseline,
// CRF (eqs. 8-10) learning and inference, incremental updates, model files, evaluation.
// All data is synthetic and seeded (terrain/classifier/synthetic.h).
#include <algorithm>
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

#include "terrain/classes/catalogue.h"
#include "terrain/classifier/classifier.h"
#include "terrain/classifier/crf.h"
#include "terrain/classifier/evaluation.h"
#include "terrain/classifier/model.h"
#include "terrain/classifier/synthetic.h"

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

std::string TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() /
                     ("classifier_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p.string();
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
  held_out[0].probabilities =
      model_->rt->PredictProbabilities(tc::FeatureMatrix(model_->metadata.layout, *test_map_));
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

TEST_F(ClassifierTest, SaveLoadRoundTrip) {
  const std::string dir = TempDir("roundtrip");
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
  const std::string dir = TempDir("mismatch");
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
  const std::string dir = TempDir("corrupt");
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
  const auto report =
      tc::EvaluateModel(*model_, {*test_map_}, model_->options.crf(), 1, tc::UnlabelledBlocks::kLeftOut);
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
  }
  std::cout << tc::ToText(report[2].second, "rt_crf");
  const std::string png = TempDir("confusion") + ".png";
  tc::WriteConfusionPng(png, report);
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  EXPECT_GT(img.cols, 3 * 400);
  fs::remove(png);
}

// Blocks without ground truth are scored in neither mode; kLeftOut classifies the labelled
// blocks alone (RT+CRF equals ClassifyMap of the labelled sub-map), kClassified the whole map
// (RT+CRF equals ClassifyMap of the whole map, unlabelled blocks being CRF neighbours).
TEST_F(ClassifierTest, EvaluationLeavesOutOrClassifiesUnlabelledBlocks) {
  std::vector<tc::BlockSample> map = *test_map_;
  std::vector<tc::BlockSample> labelled;
  std::vector<uint8_t> truth;
  for (tc::BlockSample& b : map) {
    if (b.key.x < 8) b.label = tc::kUnknownLabel;  // a strip without ground truth, as the apron
    if (b.label != tc::kUnknownLabel) labelled.push_back(b);
    truth.push_back(b.label);
  }
  ASSERT_GT(labelled.size(), 0u);
  ASSERT_LT(labelled.size(), map.size());
  const tc::CrfOptions& crf = model_->options.crf();
  const auto left_out = tc::EvaluateModel(*model_, {map}, crf, 1, tc::UnlabelledBlocks::kLeftOut);
  const auto classified = tc::EvaluateModel(*model_, {map}, crf, 1, tc::UnlabelledBlocks::kClassified);
  ASSERT_EQ(left_out.size(), 3u);
  ASSERT_EQ(classified.size(), 3u);
  for (size_t m = 0; m < 3; ++m) {
    EXPECT_EQ(left_out[m].second.evaluated, static_cast<int64_t>(labelled.size())) << left_out[m].first;
    EXPECT_EQ(classified[m].second.evaluated, static_cast<int64_t>(labelled.size())) << classified[m].first;
  }
  // Per-block methods do not depend on the other blocks.
  EXPECT_EQ(left_out[1].second.confusion, classified[1].second.confusion);
  tc::Evaluation expected_left_out(model_->metadata.class_names), expected_classified(model_->metadata.class_names);
  std::vector<uint8_t> labelled_truth;
  for (const auto& b : labelled) labelled_truth.push_back(b.label);
  expected_left_out.Add(labelled_truth, tc::ClassifyMap(*model_, labelled, tc::kMethodRtCrf, crf).labels);
  expected_classified.Add(truth, tc::ClassifyMap(*model_, map, tc::kMethodRtCrf, crf).labels);
  EXPECT_EQ(left_out[2].second.confusion, expected_left_out.confusion);
  EXPECT_EQ(classified[2].second.confusion, expected_classified.confusion);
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
