#include "terrain/classifier/model.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "terrain/config/options_file.h"
#include "terrain/core/atomic_file.h"
#include "terrain/core/logging.h"

namespace terrain {
namespace classifier {

namespace fs = std::filesystem;

namespace {

constexpr const char* kLog = "classifier";
constexpr const char* kRtFile = "rt.yml.gz";
constexpr const char* kSvmFile = "svm.yml.gz";
// SaveModel's temporary names (OpenCV picks the format from the ending).
constexpr const char* kRtTempFile = "rt.tmp.yml.gz";
constexpr const char* kSvmTempFile = "svm.tmp.yml.gz";
constexpr const char* kNoClassFile = "no_class.yml.gz";
constexpr const char* kNoClassTempFile = "no_class.tmp.yml.gz";
constexpr const char* kMetadataFile = "model.json";

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s = "[";
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s + "]";
}

nlohmann::ordered_json StatsJson(const TrainingStats& t) {
  nlohmann::ordered_json j;
  j["method"] = t.method;
  j["samples"] = t.samples;
  j["class_counts"] = t.class_counts;
  j["training_accuracy"] = t.training_accuracy;
  j["seconds"] = t.seconds;
  j["values"] = t.values;
  return j;
}

TrainingStats StatsFromJson(const nlohmann::json& j) {
  TrainingStats t;
  t.method = j.at("method").get<std::string>();
  t.samples = j.at("samples").get<int>();
  t.class_counts = j.at("class_counts").get<std::vector<int>>();
  t.training_accuracy = j.at("training_accuracy").get<double>();
  t.seconds = j.at("seconds").get<double>();
  t.values = j.at("values").get<std::map<std::string, double>>();
  return t;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Progress of a long training run: every `period` seconds one log line with the current phase
// and how long it and the whole run have taken (OpenCV's training calls report nothing, and
// the forest of a large training set takes minutes). Stops with the object.
class TrainingProgress {
 public:
  explicit TrainingProgress(double period_s) : start_(std::chrono::steady_clock::now()) {
    if (period_s <= 0) return;
    thread_ = std::thread([this, period_s] {
      std::unique_lock<std::mutex> lock(mutex_);
      while (!wake_.wait_for(lock, std::chrono::duration<double>(period_s), [this] { return done_; })) {
        log::Info(kLog) << "training: " << phase_ << " (" << static_cast<int>(SecondsSince(phase_start_))
                        << " s in this step, " << static_cast<int>(SecondsSince(start_)) << " s in all)";
      }
    });
  }
  ~TrainingProgress() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  TrainingProgress(const TrainingProgress&) = delete;
  TrainingProgress& operator=(const TrainingProgress&) = delete;

  void Phase(std::string phase) {
    std::lock_guard<std::mutex> lock(mutex_);
    phase_ = std::move(phase);
    phase_start_ = std::chrono::steady_clock::now();
  }

 private:
  const std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool done_ = false;
  std::string phase_ = "starting";
  std::chrono::steady_clock::time_point phase_start_ = std::chrono::steady_clock::now();
  std::thread thread_;
};

}  // namespace

const Classifier& TerrainModel::ClassifierFor(const std::string& method) const {
  if (method == kMethodRt || method == kMethodRtCrf) {
    if (!rt) throw ModelError("the model has no random trees classifier");
    return *rt;
  }
  if (method == kMethodSvm) {
    if (!svm) throw ModelError("the model has no svm classifier");
    return *svm;
  }
  throw std::invalid_argument("unknown classification method '" + method +
                              "' (expected svm, rt or rt_crf)");
}

// ---------------------------------------------------------------------------------------------
void SaveModel(const TerrainModel& model, const std::string& directory) {
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec) throw ModelError("cannot create model directory " + directory + ": " + ec.message());
  const ModelMetadata& m = model.metadata;
  nlohmann::ordered_json j;
  j["format_version"] = m.format_version;
  j["model_id"] = m.model_id;
  j["catalogue"] = m.catalogue;
  j["classes"] = m.class_names;
  j["feature_layout"] = {{"name", m.layout.name}, {"length", m.layout.length},
                         {"version", m.layout.version}};
  // Every file is written under a temporary name first and renamed into place only once all are
  // complete, model.json (what LoadModel reads first) last: an interrupted save leaves the
  // previous model loadable, never a mix of a half-written and an old file.
  nlohmann::ordered_json files = nlohmann::ordered_json::object();
  std::vector<std::pair<std::string, std::string>> renames;  // temporary -> final path
  const auto save_classifier = [&](const auto& classifier, const char* key, const char* file, const char* temp) {
    const std::string temp_path = (fs::path(directory) / temp).string();
    classifier.Save(temp_path);
    renames.emplace_back(temp_path, (fs::path(directory) / file).string());
    files[key] = file;
  };
  if (model.rt) save_classifier(*model.rt, "rt", kRtFile, kRtTempFile);
  if (model.svm) save_classifier(*model.svm, "svm", kSvmFile, kSvmTempFile);
  if (model.no_class) save_classifier(*model.no_class, "no_class", kNoClassFile, kNoClassTempFile);
  j["files"] = files;
  nlohmann::ordered_json training = nlohmann::ordered_json::array();
  for (const TrainingStats& t : m.training) training.push_back(StatsJson(t));
  j["training"] = training;
  const CrfParameters& c = model.crf;
  j["crf"] = {{"theta_node", c.theta_node},
              {"theta_node_layout", "class-major: [class][poorly observed, well observed]"},
              {"theta_edge", c.theta_edge},
              {"theta_edge_layout", "[horizontal, vertical][mean_r, mean_g, mean_b, median_height]"},
              {"theta_pair", c.theta_pair},
              {"beta", c.beta},
              {"rgb_scale", c.rgb_scale},
              {"height_scale", c.height_scale},
              {"min_probability", c.min_probability},
              {"observation_points", c.observation_points},
              {"belief_temperature", c.belief_temperature},
              {"learning",
               {{"initial_pseudo_log_likelihood", m.crf_learning.initial_pll},
                {"final_pseudo_log_likelihood", m.crf_learning.final_pll},
                {"iterations", m.crf_learning.iterations},
                {"labelled_blocks", m.crf_learning.labelled_blocks},
                {"graph_blocks", m.crf_learning.graph_blocks},
                {"seconds", m.crf_learning.seconds},
                {"cross_fitted_rt_accuracy", m.crf_learning.unary_accuracy},
                {"cross_fitted_rt_crf_accuracy", m.crf_learning.crf_accuracy},
                {"cross_fitted_ece_at_unit_temperature", m.crf_learning.ece_at_unit_temperature},
                {"cross_fitted_ece", m.crf_learning.ece}}}};
  j["options"] = m.options_text;
  const std::string path = (fs::path(directory) / kMetadataFile).string();
  try {
    AtomicFile metadata(path);
    metadata.Write(j.dump(2) + "\n");
    metadata.Finish();
    for (const auto& [temp_path, final_path] : renames) {
      fs::rename(temp_path, final_path, ec);
      if (ec) throw ModelError("cannot rename " + temp_path + " to " + final_path + ": " + ec.message());
    }
    metadata.Commit();
  } catch (const FileError& e) {
    throw ModelError(std::string("cannot write the model: ") + e.what());
  }
  log::Info(kLog) << "saved model " << m.model_id << " to " << directory;
}

TerrainModel LoadModel(const std::string& directory) {
  const std::string path = (fs::path(directory) / kMetadataFile).string();
  if (!fs::is_directory(directory)) throw ModelError("model directory missing: " + directory);
  if (!fs::is_regular_file(path)) throw ModelError("model file missing: " + path);
  TerrainModel model;
  ModelMetadata& m = model.metadata;
  nlohmann::json files;
  try {
    std::ifstream in(path);
    const nlohmann::json j = nlohmann::json::parse(in);
    m.format_version = j.at("format_version").get<int>();
    if (m.format_version != kModelFormatVersion) {
      throw ModelError("model " + directory + ": format version " +
                       std::to_string(m.format_version) + " is not the supported version " +
                       std::to_string(kModelFormatVersion) + " (train the model again with `terrain train`)");
    }
    m.model_id = j.at("model_id").get<std::string>();
    m.catalogue = j.at("catalogue").get<std::string>();
    m.class_names = j.at("classes").get<std::vector<std::string>>();
    const nlohmann::json& layout = j.at("feature_layout");
    m.layout.name = layout.at("name").get<std::string>();
    m.layout.length = layout.at("length").get<int>();
    m.layout.version = layout.at("version").get<int>();
    // Extended layouts derive which values they read from the name.
    if (m.layout.NeedsExtended()) {
      FeatureLayout parsed;
      try {
        parsed = FeatureLayout::ByName(m.layout.name);
      } catch (const std::invalid_argument& e) {
        throw ModelError("model " + directory + ": " + e.what());
      }
      if (parsed != m.layout) {
        throw ModelError("model " + directory + ": feature layout " + m.layout.Describe() +
                         " is not this version's " + parsed.Describe() + " (train the model again)");
      }
      m.layout = parsed;
    }
    files = j.at("files");
    for (const nlohmann::json& t : j.at("training")) m.training.push_back(StatsFromJson(t));
    const nlohmann::json& crf = j.at("crf");
    model.crf.theta_node = crf.at("theta_node").get<std::vector<double>>();
    const auto edge = crf.at("theta_edge").get<std::vector<double>>();
    if (edge.size() != model.crf.theta_edge.size()) {
      throw ModelError("corrupt model metadata " + path + ": theta_edge needs " +
                       std::to_string(model.crf.theta_edge.size()) + " values");
    }
    std::copy(edge.begin(), edge.end(), model.crf.theta_edge.begin());
    model.crf.theta_pair = crf.at("theta_pair").get<std::vector<double>>();
    model.crf.observation_points = crf.at("observation_points").get<double>();
    // Models before the temperature publish the plain marginals.
    model.crf.belief_temperature = crf.value("belief_temperature", 1.0);
    model.crf.beta = crf.at("beta").get<double>();
    model.crf.rgb_scale = crf.at("rgb_scale").get<double>();
    model.crf.height_scale = crf.at("height_scale").get<double>();
    model.crf.min_probability = crf.at("min_probability").get<double>();
    const nlohmann::json& learning = crf.at("learning");
    m.crf_learning.initial_pll = learning.at("initial_pseudo_log_likelihood").get<double>();
    m.crf_learning.final_pll = learning.at("final_pseudo_log_likelihood").get<double>();
    m.crf_learning.iterations = learning.at("iterations").get<int>();
    m.crf_learning.labelled_blocks = learning.at("labelled_blocks").get<size_t>();
    m.crf_learning.graph_blocks = learning.at("graph_blocks").get<size_t>();
    m.crf_learning.seconds = learning.at("seconds").get<double>();
    m.crf_learning.unary_accuracy = learning.value("cross_fitted_rt_accuracy", -1.0);  // older models: absent
    m.crf_learning.crf_accuracy = learning.value("cross_fitted_rt_crf_accuracy", -1.0);
    m.crf_learning.ece_at_unit_temperature = learning.value("cross_fitted_ece_at_unit_temperature", -1.0);
    m.crf_learning.ece = learning.value("cross_fitted_ece", -1.0);
    m.options_text = j.at("options").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    throw ModelError("corrupt model metadata " + path + ": " + e.what());
  }
  if (m.class_names.size() < 2 || m.class_names.size() > 255) {
    throw ModelError("corrupt model metadata " + path + ": needs 2..255 class names");
  }
  try {
    model.crf.Validate(static_cast<int>(m.class_names.size()));
  } catch (const std::invalid_argument& e) {
    throw ModelError("corrupt model metadata " + path + ": " + e.what());
  }
  try {
    config::ParseText(m.options_text, path + " (options)", &model.options);
  } catch (const config::ConfigError& e) {
    throw ModelError("corrupt model metadata " + path + ": " + e.what());
  }
  const int k = static_cast<int>(m.class_names.size());
  if (files.contains("rt")) {
    model.rt = std::make_unique<RandomTreesClassifier>(m.layout, k, model.options);
    model.rt->Load((fs::path(directory) / files["rt"].get<std::string>()).string());
  }
  if (files.contains("svm")) {
    model.svm = std::make_unique<SvmClassifier>(m.layout, k, model.options);
    model.svm->Load((fs::path(directory) / files["svm"].get<std::string>()).string());
  }
  if (files.contains("no_class")) {
    model.no_class = std::make_unique<RandomTreesClassifier>(m.layout, 2, model.options);
    model.no_class->Load((fs::path(directory) / files["no_class"].get<std::string>()).string());
  }
  if (!model.rt && !model.svm) throw ModelError("model " + directory + " holds no classifier");
  return model;
}

void CheckCompatible(const ModelMetadata& m, const FeatureLayout& expected_layout,
                     const classes::Catalogue& expected, const std::string& source) {
  if (m.layout != expected_layout) {
    throw ModelError("model " + source + ": feature layout " + m.layout.Describe() +
                     " does not match the expected layout " + expected_layout.Describe());
  }
  if (m.catalogue != expected.name() || m.class_names != expected.Names()) {
    throw ModelError("model " + source + ": class list '" + m.catalogue + "' " +
                     JoinNames(m.class_names) + " does not match the expected '" +
                     expected.name() + "' " + JoinNames(expected.Names()));
  }
}

TerrainModel LoadModel(const std::string& directory, const FeatureLayout& expected_layout,
                       const classes::Catalogue& expected_catalogue) {
  // Check the metadata before the (larger) classifier files.
  TerrainModel model = LoadModel(directory);
  CheckCompatible(model.metadata, expected_layout, expected_catalogue, directory);
  return model;
}

// ---------------------------------------------------------------------------------------------
LabelledSet BuildLabelledSet(const std::vector<std::vector<BlockSample>>& maps,
                             const FeatureLayout& layout, int class_count, int min_point_count) {
  LabelledSet set;
  set.class_counts.assign(class_count, 0);
  size_t rows = 0;
  for (size_t m = 0; m < maps.size(); ++m) {
    for (size_t i = 0; i < maps[m].size(); ++i) {
      const BlockSample& s = maps[m][i];
      if (s.label == kUnknownLabel || static_cast<int>(s.point_count) < min_point_count) continue;
      if (s.label >= class_count) {
        throw std::invalid_argument("map " + std::to_string(m) + " block " + ToString(s.key) +
                                    ": label " + std::to_string(s.label) +
                                    " is not one of the " + std::to_string(class_count) +
                                    " class ids");
      }
      set.origin.emplace_back(static_cast<int>(m), static_cast<int>(i));
      ++rows;
    }
  }
  set.features = cv::Mat(static_cast<int>(rows), layout.length, CV_32F);
  set.labels = cv::Mat(static_cast<int>(rows), 1, CV_32S);
  for (size_t r = 0; r < rows; ++r) {
    const BlockSample& s = maps[set.origin[r].first][set.origin[r].second];
    try {
      ExtractFeatures(layout, s, set.features.ptr<float>(static_cast<int>(r)));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("map " + std::to_string(set.origin[r].first) + ": " + e.what());
    }
    set.labels.at<int>(static_cast<int>(r)) = s.label;
    ++set.class_counts[s.label];
  }
  return set;
}

int CrossFittingFold(int map_index, const BlockKey& key, int folds, int tile_blocks, uint64_t seed) {
  if (folds < 1 || tile_blocks < 1) {
    throw std::invalid_argument("cross-fitting needs folds >= 1 and tiles of >= 1 block");
  }
  auto floor_div = [](int32_t a, int32_t b) {
    return static_cast<int64_t>(a >= 0 ? a / b : -((-static_cast<int64_t>(a) + b - 1) / b));
  };
  uint64_t h = seed ^ 0xC0FFEEULL;
  for (const int64_t v : {static_cast<int64_t>(map_index), floor_div(key.x, tile_blocks),
                          floor_div(key.y, tile_blocks)}) {
    h ^= static_cast<uint64_t>(v) + 0x9E3779B97F4A7C15ULL + (h << 6) + (h >> 2);
    h *= 0xBF58476D1CE4E5B9ULL;
    h ^= h >> 31;
  }
  return static_cast<int>(h % static_cast<uint64_t>(folds));
}

std::vector<int> CrossFittingFolds(const std::vector<std::vector<BlockSample>>& maps,
                                   const LabelledSet& set, int folds, int tile_blocks,
                                   uint64_t seed) {
  if (folds < 1 || tile_blocks < 1) {
    throw std::invalid_argument("cross-fitting needs folds >= 1 and tiles of >= 1 block");
  }
  std::vector<int> fold(set.origin.size());
  for (size_t r = 0; r < set.origin.size(); ++r) {
    const BlockKey& key = maps[set.origin[r].first][set.origin[r].second].key;
    fold[r] = CrossFittingFold(set.origin[r].first, key, folds, tile_blocks, seed);
  }
  return fold;
}

BlockUnaries ComputeUnaries(const TerrainModel& model, const cv::Mat& features) {
  BlockUnaries u;
  if (!model.rt) throw ModelError("the model has no random trees classifier");
  u.probabilities = model.rt->PredictProbabilities(features);
  if (model.no_class && features.rows > 0) {
    const cv::Mat v = model.no_class->PredictProbabilities(features);
    u.no_class.resize(features.rows);
    for (int i = 0; i < features.rows; ++i) u.no_class[i] = v.at<float>(i, 1);
  }
  return u;
}

namespace {

// Rows of `set` whose fold is not f, as a training matrix.
void FoldTrainingData(const LabelledSet& set, const std::vector<int>& fold, int f, cv::Mat* x, cv::Mat* y,
                      int* distinct_labels) {
  std::vector<int> in;
  for (int r = 0; r < set.features.rows; ++r) {
    if (fold[r] != f) in.push_back(r);
  }
  *x = cv::Mat(static_cast<int>(in.size()), set.features.cols, CV_32F);
  *y = cv::Mat(static_cast<int>(in.size()), 1, CV_32S);
  std::vector<int> distinct;
  for (size_t r = 0; r < in.size(); ++r) {
    set.features.row(in[r]).copyTo(x->row(static_cast<int>(r)));
    y->at<int>(static_cast<int>(r)) = set.labels.at<int>(in[r]);
    distinct.push_back(set.labels.at<int>(in[r]));
  }
  std::sort(distinct.begin(), distinct.end());
  *distinct_labels = static_cast<int>(std::unique(distinct.begin(), distinct.end()) - distinct.begin());
}

// Fills out[m] (maps[m].size() rows) with the probabilities of a forest trained without fold f
// for the blocks of fold f, for every fold: each block of every map (labelled or not) gets a
// prediction of a forest that never saw its tile. `set` holds the training rows and their
// origins; `fallback` predicts a fold whose training part lacks a second class.
void CrossFit(const std::vector<std::vector<BlockSample>>& maps, const LabelledSet& set, const FeatureLayout& layout,
              int class_count, const ClassifierOptions& options, const CrfOptions& crf, uint64_t seed_offset,
              const RandomTreesClassifier& fallback, const char* what, TrainingProgress* progress,
              std::vector<cv::Mat>* out) {
  const int folds = crf.unary_folds();
  out->assign(maps.size(), cv::Mat());
  for (size_t m = 0; m < maps.size(); ++m) {
    (*out)[m] = cv::Mat(static_cast<int>(maps[m].size()), class_count, CV_32F, cv::Scalar(0));
  }
  auto predict_into = [&](const RandomTreesClassifier& forest, int f) {
    for (size_t m = 0; m < maps.size(); ++m) {
      std::vector<BlockSample> blocks;
      std::vector<int> rows;
      for (size_t i = 0; i < maps[m].size(); ++i) {
        if (folds <= 1 || CrossFittingFold(static_cast<int>(m), maps[m][i].key, folds, crf.unary_fold_tile_blocks(),
                                           options.seed()) == f) {
          blocks.push_back(maps[m][i]);
          rows.push_back(static_cast<int>(i));
        }
      }
      if (blocks.empty()) continue;
      const cv::Mat p = forest.PredictProbabilities(FeatureMatrix(layout, blocks));
      for (size_t r = 0; r < rows.size(); ++r) p.row(static_cast<int>(r)).copyTo((*out)[m].row(rows[r]));
    }
  };
  if (folds <= 1) {
    predict_into(fallback, 0);
    return;
  }
  const std::vector<int> fold = CrossFittingFolds(maps, set, folds, crf.unary_fold_tile_blocks(), options.seed());
  for (int f = 0; f < folds; ++f) {
    cv::Mat x, y;
    int distinct = 0;
    FoldTrainingData(set, fold, f, &x, &y, &distinct);
    if (distinct < 2) {
      predict_into(fallback, f);
      continue;
    }
    ClassifierOptions fold_options = options;
    fold_options.set_seed(options.seed() + seed_offset + f);
    std::ostringstream phase;
    phase << what << ": random trees of fold " << f + 1 << " of " << folds << " on " << x.rows << " blocks";
    progress->Phase(phase.str());
    RandomTreesClassifier forest(layout, class_count, fold_options);
    forest.Train(x, y);
    predict_into(forest, f);
    log::Info(kLog) << what << ": fold " << f + 1 << " of " << folds << " done";
  }
}

// The no-class detector's options: a forest of NoClassOptions' size, otherwise as RT.
ClassifierOptions NoClassForestOptions(const ClassifierOptions& options) {
  ClassifierOptions o = options;
  o.mutable_random_trees()->set_trees(options.no_class().trees());
  o.mutable_random_trees()->set_max_depth(options.no_class().max_depth());
  o.set_balancing(NO_BALANCING);
  return o;
}

// A training phase's name: "<what> on <samples> blocks".
std::string Describe(const char* what, int samples) {
  std::ostringstream text;
  text << what << " on " << samples << " blocks";
  return text.str();
}

// Trains the model's random trees and RBF-SVM on the labelled set.
void TrainRtAndSvm(const LabelledSet& set, const FeatureLayout& layout, int k,
                   const ClassifierOptions& options, std::chrono::steady_clock::time_point start,
                   TrainingProgress* progress, TerrainModel* model) {
  ModelMetadata& m = model->metadata;
  progress->Phase(Describe("random trees", set.features.rows) + " (" +
                  std::to_string(options.random_trees().trees()) + " trees)");
  model->rt = std::make_unique<RandomTreesClassifier>(layout, k, options);
  m.training.push_back(model->rt->Train(set.features, set.labels));
  log::Info(kLog) << "random trees trained (" << SecondsSince(start) << " s)";
  progress->Phase(Describe("RBF-SVM", options.svm_max_samples() > 0
                                          ? std::min(set.features.rows, options.svm_max_samples())
                                          : set.features.rows) + " (one machine per class)");
  model->svm = std::make_unique<SvmClassifier>(layout, k, options);
  m.training.push_back(model->svm->Train(set.features, set.labels));
  log::Info(kLog) << "svm trained (" << SecondsSince(start) << " s)";
}

// The maps relabelled for the no-class detector: labelled blocks 0, blocks of no known class 1,
// the others unknown; `*no_class_examples` counts the blocks of no known class.
std::vector<std::vector<BlockSample>> NoClassMaps(const std::vector<std::vector<BlockSample>>& maps,
                                                  size_t* no_class_examples) {
  std::vector<std::vector<BlockSample>> binary_maps = maps;
  for (auto& map : binary_maps) {
    for (BlockSample& b : map) {
      if (b.label != kUnknownLabel) {
        b.label = 0;
      } else if (b.no_class) {
        b.label = 1;
        ++*no_class_examples;
      }
    }
  }
  return binary_maps;
}

// The no-class detector: labelled blocks (0) against blocks of no known class (1), trained when
// it is enabled and the maps have such blocks. Returns its training set (empty without one).
LabelledSet TrainNoClassDetector(const std::vector<std::vector<BlockSample>>& maps,
                                 const FeatureLayout& layout, const ClassifierOptions& options,
                                 const ClassifierOptions& no_class_options,
                                 std::chrono::steady_clock::time_point start,
                                 TrainingProgress* progress, TerrainModel* model) {
  std::vector<std::vector<BlockSample>> binary_maps;
  LabelledSet binary;
  size_t no_class_examples = 0;
  if (options.no_class().enabled()) binary_maps = NoClassMaps(maps, &no_class_examples);
  if (no_class_examples > 0) {
    binary = BuildLabelledSet(binary_maps, layout, 2, options.min_point_count());
    progress->Phase(Describe("no-class detector", binary.features.rows) + " (" +
                    std::to_string(no_class_examples) + " of no known class)");
    model->no_class = std::make_unique<RandomTreesClassifier>(layout, 2, no_class_options);
    TrainingStats stats = model->no_class->Train(binary.features, binary.labels);
    stats.method = "no_class";
    model->metadata.training.push_back(stats);
    log::Info(kLog) << "no-class detector trained on " << no_class_examples << " blocks of no known class ("
                    << SecondsSince(start) << " s)";
  } else {
    log::Info(kLog) << "no block of no known class in the training maps: no no-class detector";
  }
  return binary;
}

// The CRF's training maps: every block of every map with its cross-fitted unaries (see
// CrfOptions::unary_folds); `set` and `binary` are the training sets of RT and the no-class
// detector.
std::vector<CrfTrainingMap> CrfTrainingMaps(const std::vector<std::vector<BlockSample>>& maps,
                                            const LabelledSet& set, const LabelledSet& binary,
                                            const FeatureLayout& layout, int k,
                                            const ClassifierOptions& options,
                                            const ClassifierOptions& no_class_options,
                                            TrainingProgress* progress, const TerrainModel& model) {
  const CrfOptions& crf = options.crf();
  std::vector<cv::Mat> probabilities, no_class;
  CrossFit(maps, set, layout, k, options, crf, 1000, *model.rt, "CRF unaries", progress,
           &probabilities);
  if (model.no_class) {
    CrossFit(maps, binary, layout, 2, no_class_options, crf, 2000, *model.no_class, "CRF no-class unaries",
             progress, &no_class);
  }
  std::vector<CrfTrainingMap> crf_maps(maps.size());
  for (size_t mi = 0; mi < maps.size(); ++mi) {
    crf_maps[mi].samples = maps[mi];
    crf_maps[mi].unaries.probabilities = probabilities[mi];
    if (model.no_class) {
      crf_maps[mi].unaries.no_class.resize(maps[mi].size());
      for (size_t i = 0; i < maps[mi].size(); ++i) {
        crf_maps[mi].unaries.no_class[i] = no_class[mi].at<float>(static_cast<int>(i), 1);
      }
    }
  }
  return crf_maps;
}

// Learns the CRF's theta by pseudo-likelihood, then the published probabilities' temperature
// on the same graphs (LBP's marginals are over-confident where the graph has cycles).
void LearnCrf(const std::vector<CrfTrainingMap>& crf_maps, const CrfOptions& crf, int k,
              TrainingProgress* progress, TerrainModel* model) {
  ModelMetadata& m = model->metadata;
  progress->Phase("CRF theta by pseudo-likelihood");
  model->crf = LearnCrfParameters(crf_maps, CrfParameters::Initial(crf, k), crf, &m.crf_learning);
  progress->Phase("CRF belief temperature");
  model->crf.belief_temperature = FitBeliefTemperature(
      crf_maps, model->crf, crf, &m.crf_learning.ece_at_unit_temperature, &m.crf_learning.ece);
  log::Info(kLog) << "CRF probabilities: temperature " << model->crf.belief_temperature
                  << ", cross-fitted expected calibration error " << m.crf_learning.ece_at_unit_temperature << " -> "
                  << m.crf_learning.ece;
}

// The learned CRF against RT on the same cross-fitted unaries, every block of the maps
// classified and the labelled ones scored (the service path): a check that theta helps, and
// the CV estimate of its gain (stored in the model's metadata).
void CheckCrfGain(const std::vector<CrfTrainingMap>& crf_maps, const CrfOptions& crf, int k,
                  TerrainModel* model) {
  ModelMetadata& m = model->metadata;
  Evaluation unary_check(m.class_names), crf_check(m.class_names);
  for (const CrfTrainingMap& cm : crf_maps) {
    if (cm.samples.empty()) continue;
    std::vector<uint8_t> truth(cm.samples.size()), argmax(cm.samples.size());
    for (size_t i = 0; i < cm.samples.size(); ++i) {
      const float* p = cm.unaries.probabilities.ptr<float>(static_cast<int>(i));
      argmax[i] = static_cast<uint8_t>(std::max_element(p, p + k) - p);
      truth[i] = cm.samples[i].label;
    }
    unary_check.Add(truth, argmax);
    crf_check.Add(truth, InferLabels(cm.samples, cm.unaries, model->crf, crf));
  }
  if (crf_check.evaluated > 0) {
    m.crf_learning.unary_accuracy = unary_check.accuracy;
    m.crf_learning.crf_accuracy = crf_check.accuracy;
    const bool worse = crf_check.correct < unary_check.correct;
    log::Line(worse ? log::Level::kWarn : log::Level::kInfo, kLog)
        << "CRF on the cross-fitted unaries of the training maps (service path, " << crf_check.evaluated
        << " labelled blocks scored): RT " << 100.0 * unary_check.accuracy << " % -> RT+CRF "
        << 100.0 * crf_check.accuracy << " %"
        << (worse ? "; the CRF makes RT worse: check the training maps and the CRF options" : "");
  }
}

}  // namespace

TerrainModel TrainModel(const std::vector<std::vector<BlockSample>>& maps,
                        const ClassifierOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  try {
    config::Validate(options, "classifier options");
  } catch (const config::ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
  const FeatureLayout layout = FeatureLayout::ByName(options.layout());
  const classes::Catalogue& catalogue = classes::Catalogue::ByName(options.catalogue());
  const int k = static_cast<int>(catalogue.size());
  const LabelledSet set = BuildLabelledSet(maps, layout, k, options.min_point_count());
  if (set.features.rows == 0) {
    throw std::invalid_argument("no labelled block with at least " +
                                std::to_string(options.min_point_count()) +
                                " points in the training maps");
  }
  size_t blocks = 0;
  for (const auto& map : maps) blocks += map.size();
  log::Info(kLog) << "training on " << set.features.rows << " labelled blocks of " << maps.size()
                  << " maps (" << blocks << " blocks in all)";

  TerrainModel model;
  model.options = options;
  ModelMetadata& m = model.metadata;
  m.catalogue = catalogue.name();
  m.class_names = catalogue.Names();
  m.layout = layout;
  m.options_text = config::ToText(options);

  TrainingProgress progress(options.progress_period());
  TrainRtAndSvm(set, layout, k, options, start, &progress, &model);
  const ClassifierOptions no_class_options = NoClassForestOptions(options);
  const LabelledSet binary =
      TrainNoClassDetector(maps, layout, options, no_class_options, start, &progress, &model);
  const std::vector<CrfTrainingMap> crf_maps =
      CrfTrainingMaps(maps, set, binary, layout, k, options, no_class_options, &progress, model);
  LearnCrf(crf_maps, options.crf(), k, &progress, &model);
  CheckCrfGain(crf_maps, options.crf(), k, &model);

  std::ostringstream id;
  id << catalogue.name() << "-" << layout.name << "-v" << layout.version << "-seed"
     << options.seed() << "-n" << set.features.rows;
  m.model_id = id.str();
  log::Info(kLog) << "model " << m.model_id << " trained in " << SecondsSince(start) << " s";
  return model;
}

MapClassification ClassifyMap(const TerrainModel& model, const std::vector<BlockSample>& map,
                              const std::string& method, const CrfOptions& crf_options) {
  const Classifier& classifier = model.ClassifierFor(method);
  MapClassification out;
  if (map.empty()) {
    out.probabilities = cv::Mat(0, model.class_count(), CV_32F);
    return out;
  }
  const cv::Mat features = FeatureMatrix(model.metadata.layout, map);
  if (method != kMethodRtCrf) {
    out.probabilities = classifier.PredictProbabilities(features);
    out.labels.resize(map.size());
    for (int i = 0; i < out.probabilities.rows; ++i) {
      const float* row = out.probabilities.ptr<float>(i);
      out.labels[i] = static_cast<uint8_t>(std::max_element(row, row + out.probabilities.cols) - row);
    }
    return out;
  }
  const BlockUnaries unaries = ComputeUnaries(model, features);
  CrfField field(model.class_count(), model.crf, crf_options);
  field.Upsert(map, unaries);
  out.crf = field.InferAll();
  out.probabilities = cv::Mat(static_cast<int>(map.size()), model.class_count(), CV_32F);
  out.labels.resize(map.size());
  for (size_t i = 0; i < map.size(); ++i) {
    out.labels[i] = field.Label(map[i].key);
    const std::vector<float> p = field.Probabilities(map[i].key);
    std::copy(p.begin(), p.end(), out.probabilities.ptr<float>(static_cast<int>(i)));
  }
  return out;
}

const char* ProtocolName(EvaluationProtocol protocol) {
  return protocol == EvaluationProtocol::kServicePath ? "service path" : "labelled-only";
}

std::vector<MethodEvaluation> EvaluateModel(const TerrainModel& model,
                                            const std::vector<std::vector<BlockSample>>& maps,
                                            const CrfOptions& crf_options, int min_point_count,
                                            EvaluationProtocol protocol) {
  for (size_t m = 0; m < maps.size(); ++m) {
    const bool labelled = std::any_of(maps[m].begin(), maps[m].end(), [&](const BlockSample& s) {
      return s.label != kUnknownLabel && static_cast<int>(s.point_count) >= min_point_count;
    });
    if (!labelled) {
      throw std::invalid_argument("evaluation map " + std::to_string(m) + " (of " + std::to_string(maps.size()) +
                                  ") has no block with ground truth and at least " +
                                  std::to_string(min_point_count) + " points: nothing to score");
    }
  }
  std::vector<MethodEvaluation> report;
  std::vector<std::string> methods;
  if (model.svm) methods.push_back(kMethodSvm);
  if (model.rt) {
    methods.push_back(kMethodRt);
    methods.push_back(kMethodRtCrf);
  }
  for (const std::string& method : methods) {
    MethodEvaluation result{method, Evaluation(model.metadata.class_names), Calibration()};
    for (const std::vector<BlockSample>& full : maps) {
      std::vector<BlockSample> map;
      map.reserve(full.size());
      for (const BlockSample& s : full) {
        if (protocol == EvaluationProtocol::kLabelledOnly &&
            (s.label == kUnknownLabel || static_cast<int>(s.point_count) < min_point_count)) {
          continue;
        }
        map.push_back(s);
      }
      const MapClassification c = ClassifyMap(model, map, method, crf_options);
      std::vector<uint8_t> truth(map.size());
      for (size_t i = 0; i < map.size(); ++i) {
        truth[i] = static_cast<int>(map[i].point_count) >= min_point_count ? map[i].label : kUnknownLabel;
      }
      result.evaluation.Add(truth, c.labels);
      result.calibration.Add(c.probabilities, c.labels, truth);
    }
    report.push_back(std::move(result));
  }
  return report;
}

}  // namespace classifier
}  // namespace terrain
