#include "terrain/classifier/classifier.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>

#include "terrain/core/logging.h"

namespace terrain {
namespace classifier {

namespace {

constexpr const char* kLog = "classifier";

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Labels as a contiguous N x 1 CV_32S matrix; throws std::invalid_argument on bad labels.
cv::Mat CheckLabels(const cv::Mat& labels, int rows, int class_count) {
  if (labels.type() != CV_32S) throw std::invalid_argument("labels must be CV_32S");
  if (static_cast<int>(labels.total()) != rows) {
    std::ostringstream s;
    s << "labels: " << labels.total() << " labels for " << rows << " feature vectors";
    throw std::invalid_argument(s.str());
  }
  cv::Mat out = labels.reshape(1, rows).clone();
  for (int i = 0; i < rows; ++i) {
    const int l = out.at<int>(i);
    if (l < 0 || l >= class_count) {
      std::ostringstream s;
      s << "label " << l << " of training sample " << i << " is outside the class ids 0.."
        << class_count - 1;
      throw std::invalid_argument(s.str());
    }
  }
  return out;
}

void SeedOpenCv(uint64_t seed) { cv::theRNG().state = seed == 0 ? 0x9E3779B97F4A7C15ULL : seed; }

void RequireFile(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw ModelError("model file missing: " + path);
  }
}

}  // namespace

std::vector<float> BalancingWeights(const cv::Mat& labels, int class_count,
                                    ClassBalancing balancing) {
  const int n = static_cast<int>(labels.total());
  std::vector<float> weights(n, 1.f);
  if (balancing == NO_BALANCING || n == 0) return weights;
  std::vector<int> counts(class_count, 0);
  for (int i = 0; i < n; ++i) ++counts[labels.at<int>(i)];
  const int present = static_cast<int>(
      std::count_if(counts.begin(), counts.end(), [](int c) { return c > 0; }));
  for (int i = 0; i < n; ++i) {
    weights[i] = static_cast<float>(static_cast<double>(n) /
                                    (static_cast<double>(present) * counts[labels.at<int>(i)]));
  }
  return weights;
}

// ---------------------------------------------------------------------------------------------
Classifier::Classifier(FeatureLayout layout, int class_count, ClassifierOptions options)
    : layout_(std::move(layout)), class_count_(class_count), options_(std::move(options)) {
  if (class_count_ < 2 || class_count_ > 255) {
    throw std::invalid_argument("class count must be 2..255, got " + std::to_string(class_count_));
  }
  if (layout_.length <= 0) throw std::invalid_argument("feature layout has no values");
}

TrainingStats Classifier::Train(const cv::Mat& features, const cv::Mat& labels) {
  ValidateFeatureMatrix(layout_, features);
  const cv::Mat y = CheckLabels(labels, features.rows, class_count_);
  std::vector<int> counts(class_count_, 0);
  for (int i = 0; i < y.rows; ++i) ++counts[y.at<int>(i)];
  if (std::count_if(counts.begin(), counts.end(), [](int c) { return c > 0; }) < 2) {
    throw std::invalid_argument("training needs samples of at least two classes");
  }
  const auto start = std::chrono::steady_clock::now();
  SeedOpenCv(options_.seed());
  const cv::Mat x = features.isContinuous() ? features : features.clone();
  TrainingStats stats = TrainImpl(x, y, BalancingWeights(y, class_count_, options_.balancing()));
  stats.method = method();
  stats.samples = stats.samples == 0 ? x.rows : stats.samples;
  stats.class_counts = counts;
  stats.seconds = SecondsSince(start);
  const std::vector<uint8_t> predicted = PredictLabels(x);
  int correct = 0;
  for (int i = 0; i < y.rows; ++i) correct += predicted[i] == y.at<int>(i);
  stats.training_accuracy = static_cast<double>(correct) / y.rows;
  log::Info(kLog) << method() << ": trained on " << stats.samples << " samples in "
                  << stats.seconds << " s, training accuracy " << stats.training_accuracy;
  return stats;
}

cv::Mat Classifier::PredictProbabilities(const cv::Mat& features) const {
  if (!trained()) throw std::logic_error(std::string(method()) + " classifier is not trained");
  ValidateFeatureMatrix(layout_, features);
  return PredictImpl(features.isContinuous() ? features : features.clone());
}

std::vector<uint8_t> Classifier::PredictLabels(const cv::Mat& features) const {
  const cv::Mat p = PredictProbabilities(features);
  std::vector<uint8_t> labels(p.rows);
  for (int i = 0; i < p.rows; ++i) {
    const float* row = p.ptr<float>(i);
    labels[i] = static_cast<uint8_t>(std::max_element(row, row + p.cols) - row);
  }
  return labels;
}

std::unique_ptr<Classifier> CreateClassifier(ClassifierMethod method, const FeatureLayout& layout,
                                             int class_count, const ClassifierOptions& options) {
  switch (method) {
    case RANDOM_TREES:
      return std::make_unique<RandomTreesClassifier>(layout, class_count, options);
    case SVM_RBF:
      return std::make_unique<SvmClassifier>(layout, class_count, options);
  }
  throw std::invalid_argument("unknown classifier method " + std::to_string(method));
}

// ---------------------------------------------------------------------------------------------
RandomTreesClassifier::RandomTreesClassifier(FeatureLayout layout, int class_count,
                                             ClassifierOptions options)
    : Classifier(std::move(layout), class_count, std::move(options)) {}

bool RandomTreesClassifier::trained() const { return forest_ && forest_->isTrained(); }

int RandomTreesClassifier::tree_count() const {
  return trained() ? static_cast<int>(forest_->getRoots().size()) : 0;
}

TrainingStats RandomTreesClassifier::TrainImpl(const cv::Mat& features, const cv::Mat& labels,
                                               const std::vector<float>& sample_weights) {
  const RandomTreesOptions& o = options_.random_trees();
  cv::Ptr<cv::ml::RTrees> forest = cv::ml::RTrees::create();
  forest->setMaxDepth(o.max_depth());
  forest->setMinSampleCount(o.min_sample_count());
  forest->setRegressionAccuracy(0.f);
  forest->setUseSurrogates(false);
  forest->setMaxCategories(16);
  forest->setCVFolds(0);
  forest->setCalculateVarImportance(false);
  forest->setActiveVarCount(o.active_var_count());
  forest->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER, o.trees(), 0.0));
  cv::Mat var_type(1, features.cols + 1, CV_8U, cv::Scalar(cv::ml::VAR_ORDERED));
  var_type.at<uint8_t>(features.cols) = cv::ml::VAR_CATEGORICAL;
  cv::Mat weights(static_cast<int>(sample_weights.size()), 1, CV_32F,
                  const_cast<float*>(sample_weights.data()));
  cv::Ptr<cv::ml::TrainData> data = cv::ml::TrainData::create(
      features, cv::ml::ROW_SAMPLE, labels, cv::noArray(), cv::noArray(), weights.clone(),
      var_type);
  if (!forest->train(data)) throw std::runtime_error("cv::ml::RTrees training failed");
  forest_ = forest;
  TrainingStats stats;
  stats.values["trees"] = tree_count();
  stats.values["max_depth"] = o.max_depth();
  return stats;
}

cv::Mat RandomTreesClassifier::Votes(const cv::Mat& features) const {
  if (!trained()) throw std::logic_error("rt classifier is not trained");
  ValidateFeatureMatrix(layout_, features);
  cv::Mat raw;
  forest_->getVotes(features, raw, 0);
  // Row 0 holds the class labels of the columns, rows 1.. the votes of each sample.
  cv::Mat votes(features.rows, class_count_, CV_32S, cv::Scalar(0));
  for (int c = 0; c < raw.cols; ++c) {
    const int label = raw.at<int>(0, c);
    if (label < 0 || label >= class_count_) {
      throw std::logic_error("forest votes for class " + std::to_string(label) +
                             " outside the class ids");
    }
    for (int i = 0; i < features.rows; ++i) votes.at<int>(i, label) = raw.at<int>(i + 1, c);
  }
  return votes;
}

cv::Mat RandomTreesClassifier::PredictImpl(const cv::Mat& features) const {
  const cv::Mat votes = Votes(features);
  cv::Mat p(votes.rows, votes.cols, CV_32F);
  for (int i = 0; i < votes.rows; ++i) {
    const int* v = votes.ptr<int>(i);
    const int total = std::accumulate(v, v + votes.cols, 0);
    float* out = p.ptr<float>(i);
    for (int c = 0; c < votes.cols; ++c) {
      out[c] = total > 0 ? static_cast<float>(v[c]) / total : 1.f / votes.cols;
    }
  }
  return p;
}

void RandomTreesClassifier::Save(const std::string& path) const {
  if (!trained()) throw ModelError("cannot save an untrained rt classifier to " + path);
  try {
    forest_->save(path);
  } catch (const cv::Exception& e) {
    throw ModelError("cannot write " + path + ": " + e.what());
  }
}

void RandomTreesClassifier::Load(const std::string& path) {
  RequireFile(path);
  cv::Ptr<cv::ml::RTrees> forest;
  try {
    forest = cv::ml::RTrees::load(path);
  } catch (const cv::Exception& e) {
    throw ModelError("corrupt random trees file " + path + ": " + e.msg);
  }
  if (!forest || !forest->isTrained() || forest->getRoots().empty()) {
    throw ModelError("corrupt random trees file " + path + ": no trained forest in it");
  }
  if (forest->getVarCount() != layout_.length) {
    std::ostringstream s;
    s << "random trees file " << path << " expects " << forest->getVarCount()
      << " features, the model's layout " << layout_.Describe() << " has " << layout_.length;
    throw ModelError(s.str());
  }
  cv::Ptr<cv::ml::RTrees> previous = forest_;
  forest_ = forest;
  try {
    Votes(cv::Mat::zeros(1, layout_.length, CV_32F));
  } catch (const std::exception& e) {
    forest_ = previous;
    throw ModelError("random trees file " + path + " does not fit the class list: " + e.what());
  }
}

// ---------------------------------------------------------------------------------------------
SvmClassifier::SvmClassifier(FeatureLayout layout, int class_count, ClassifierOptions options)
    : Classifier(std::move(layout), class_count, std::move(options)) {}

cv::Mat SvmClassifier::Standardise(const cv::Mat& features) const {
  cv::Mat x(features.rows, features.cols, CV_32F);
  const float* mean = mean_.ptr<float>(0);
  const float* inv = inv_std_.ptr<float>(0);
  for (int i = 0; i < features.rows; ++i) {
    const float* in = features.ptr<float>(i);
    float* out = x.ptr<float>(i);
    for (int c = 0; c < features.cols; ++c) out[c] = (in[c] - mean[c]) * inv[c];
  }
  return x;
}

namespace {

cv::Ptr<cv::ml::SVM> MakeSvm(double c, double gamma, const SvmOptions& o) {
  cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
  svm->setType(cv::ml::SVM::C_SVC);
  svm->setKernel(cv::ml::SVM::RBF);
  svm->setC(c);
  svm->setGamma(gamma);
  svm->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS,
                                        o.max_iterations(), o.epsilon()));
  return svm;
}

// Mean log-likelihood of the labels under softmax(T * d) over the finite columns.
double SoftmaxLogLikelihood(const cv::Mat& d, const cv::Mat& labels_index, double t) {
  double sum = 0.0;
  for (int i = 0; i < d.rows; ++i) {
    const float* row = d.ptr<float>(i);
    double mx = -std::numeric_limits<double>::infinity();
    for (int c = 0; c < d.cols; ++c) mx = std::max(mx, t * row[c]);
    double z = 0.0;
    for (int c = 0; c < d.cols; ++c) z += std::exp(t * row[c] - mx);
    sum += t * row[labels_index.at<int>(i)] - mx - std::log(z);
  }
  return sum / std::max(1, d.rows);
}

}  // namespace

TrainingStats SvmClassifier::TrainImpl(const cv::Mat& all_features, const cv::Mat& all_labels,
                                       const std::vector<float>& /*sample_weights*/) {
  const SvmOptions& o = options_.svm();
  // Seeded subsample: SVM training time grows roughly quadratically with the samples.
  cv::Mat features = all_features, labels = all_labels;
  const int limit = options_.svm_max_samples();
  if (limit > 0 && all_features.rows > limit) {
    std::vector<int> idx(all_features.rows);
    std::iota(idx.begin(), idx.end(), 0);
    std::mt19937_64 rng(options_.seed());
    std::shuffle(idx.begin(), idx.end(), rng);
    idx.resize(limit);
    std::sort(idx.begin(), idx.end());
    features = cv::Mat(limit, all_features.cols, CV_32F);
    labels = cv::Mat(limit, 1, CV_32S);
    for (int i = 0; i < limit; ++i) {
      all_features.row(idx[i]).copyTo(features.row(i));
      labels.at<int>(i) = all_labels.at<int>(idx[i]);
    }
    log::Info("classifier") << "svm: subsampled " << limit << " of " << all_features.rows
                            << " training samples";
  }

  mean_ = cv::Mat(1, features.cols, CV_32F);
  inv_std_ = cv::Mat(1, features.cols, CV_32F);
  for (int c = 0; c < features.cols; ++c) {
    cv::Scalar m, s;
    cv::meanStdDev(features.col(c), m, s);
    mean_.at<float>(c) = static_cast<float>(m[0]);
    inv_std_.at<float>(c) = s[0] > 1e-9 ? static_cast<float>(1.0 / s[0]) : 0.f;
  }
  const cv::Mat x = Standardise(features);

  c_ = o.c();
  gamma_ = o.gamma();
  if (o.auto_train()) {
    cv::Ptr<cv::ml::SVM> svm = MakeSvm(c_, gamma_, o);
    SeedOpenCv(options_.seed());
    svm->trainAuto(cv::ml::TrainData::create(x, cv::ml::ROW_SAMPLE, labels), o.k_fold());
    c_ = svm->getC();
    gamma_ = svm->getGamma();
    log::Info("classifier") << "svm: trainAuto chose C " << c_ << ", gamma " << gamma_;
  }

  std::vector<int> counts(class_count_, 0);
  for (int i = 0; i < labels.rows; ++i) ++counts[labels.at<int>(i)];
  machine_class_.clear();
  machines_.clear();
  machine_sign_.clear();
  for (int k = 0; k < class_count_; ++k) {
    if (counts[k] > 0) machine_class_.push_back(k);
  }
  const int n = labels.rows;
  cv::Mat d(n, static_cast<int>(machine_class_.size()), CV_32F);
  cv::Mat label_index(n, 1, CV_32S);
  for (size_t m = 0; m < machine_class_.size(); ++m) {
    const int k = machine_class_[m];
    cv::Mat y(n, 1, CV_32S);
    for (int i = 0; i < n; ++i) {
      y.at<int>(i) = labels.at<int>(i) == k ? 1 : 0;
      if (labels.at<int>(i) == k) label_index.at<int>(i) = static_cast<int>(m);
    }
    cv::Ptr<cv::ml::SVM> svm = MakeSvm(c_, gamma_, o);
    if (options_.balancing() == INVERSE_FREQUENCY) {
      const double pos = counts[k], neg = n - counts[k];
      cv::Mat w = (cv::Mat_<double>(2, 1) << n / (2.0 * std::max(1.0, neg)), n / (2.0 * pos));
      svm->setClassWeights(w);
    }
    SeedOpenCv(options_.seed() + m);
    if (!svm->train(cv::ml::TrainData::create(x, cv::ml::ROW_SAMPLE, y))) {
      throw std::runtime_error("cv::ml::SVM training failed for class " + std::to_string(k));
    }
    cv::Mat raw;
    svm->predict(x, raw, cv::ml::StatModel::RAW_OUTPUT);
    double pos_mean = 0.0, neg_mean = 0.0;
    int pos_n = 0, neg_n = 0;
    for (int i = 0; i < n; ++i) {
      if (y.at<int>(i) == 1) {
        pos_mean += raw.at<float>(i);
        ++pos_n;
      } else {
        neg_mean += raw.at<float>(i);
        ++neg_n;
      }
    }
    // OpenCV's raw two-class output is positive for the first (smaller) label, but do not
    // rely on it: orient each machine so that positives score higher on its training set.
    const float sign = (pos_n == 0 || neg_n == 0 || pos_mean / pos_n >= neg_mean / neg_n) ? 1.f : -1.f;
    for (int i = 0; i < n; ++i) d.at<float>(i, static_cast<int>(m)) = sign * raw.at<float>(i);
    machines_.push_back(svm);
    machine_sign_.push_back(sign);
  }

  // Softmax temperature by golden-section search on log T in [-5, 5].
  double a = std::log(1e-2), b = std::log(1e2);
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double c1 = b - g * (b - a), c2 = a + g * (b - a);
  double f1 = SoftmaxLogLikelihood(d, label_index, std::exp(c1));
  double f2 = SoftmaxLogLikelihood(d, label_index, std::exp(c2));
  for (int it = 0; it < 60; ++it) {
    if (f1 > f2) {
      b = c2; c2 = c1; f2 = f1; c1 = b - g * (b - a);
      f1 = SoftmaxLogLikelihood(d, label_index, std::exp(c1));
    } else {
      a = c1; c1 = c2; f1 = f2; c2 = a + g * (b - a);
      f2 = SoftmaxLogLikelihood(d, label_index, std::exp(c2));
    }
  }
  temperature_ = std::exp(0.5 * (a + b));

  TrainingStats stats;
  stats.samples = n;
  stats.values["c"] = c_;
  stats.values["gamma"] = gamma_;
  stats.values["temperature"] = temperature_;
  return stats;
}

cv::Mat SvmClassifier::DecisionValues(const cv::Mat& features) const {
  if (!trained()) throw std::logic_error("svm classifier is not trained");
  ValidateFeatureMatrix(layout_, features);
  const cv::Mat x = Standardise(features);
  cv::Mat d(features.rows, class_count_, CV_32F,
            cv::Scalar(-std::numeric_limits<float>::infinity()));
  for (size_t m = 0; m < machines_.size(); ++m) {
    cv::Mat raw;
    machines_[m]->predict(x, raw, cv::ml::StatModel::RAW_OUTPUT);
    for (int i = 0; i < features.rows; ++i) {
      d.at<float>(i, machine_class_[m]) = machine_sign_[m] * raw.at<float>(i);
    }
  }
  return d;
}

cv::Mat SvmClassifier::PredictImpl(const cv::Mat& features) const {
  const cv::Mat d = DecisionValues(features);
  cv::Mat p(d.rows, d.cols, CV_32F);
  for (int i = 0; i < d.rows; ++i) {
    const float* row = d.ptr<float>(i);
    float* out = p.ptr<float>(i);
    double mx = -std::numeric_limits<double>::infinity();
    for (int c = 0; c < d.cols; ++c) mx = std::max(mx, temperature_ * row[c]);
    double z = 0.0;
    for (int c = 0; c < d.cols; ++c) {
      const double e = std::isfinite(row[c]) ? std::exp(temperature_ * row[c] - mx) : 0.0;
      out[c] = static_cast<float>(e);
      z += e;
    }
    for (int c = 0; c < d.cols; ++c) out[c] = static_cast<float>(out[c] / z);
  }
  return p;
}

void SvmClassifier::Save(const std::string& path) const {
  if (!trained()) throw ModelError("cannot save an untrained svm classifier to " + path);
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw ModelError("cannot write " + path);
    fs << "format" << "terrain_one_vs_rest_svm";
    fs << "feature_length" << layout_.length;
    fs << "class_count" << class_count_;
    fs << "mean" << mean_;
    fs << "inv_std" << inv_std_;
    fs << "temperature" << temperature_;
    fs << "c" << c_;
    fs << "gamma" << gamma_;
    fs << "machines" << "[";
    for (size_t m = 0; m < machines_.size(); ++m) {
      fs << "{";
      fs << "class" << machine_class_[m];
      fs << "sign" << machine_sign_[m];
      fs << "svm" << "{";
      machines_[m]->write(fs);
      fs << "}";
      fs << "}";
    }
    fs << "]";
    fs.release();
  } catch (const cv::Exception& e) {
    throw ModelError("cannot write " + path + ": " + e.msg);
  }
}

void SvmClassifier::Load(const std::string& path) {
  RequireFile(path);
  const std::string corrupt = "corrupt svm file " + path + ": ";
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) throw ModelError(corrupt + "cannot be opened");
    if (static_cast<std::string>(fs["format"]) != "terrain_one_vs_rest_svm") {
      throw ModelError(corrupt + "no 'format: terrain_one_vs_rest_svm' entry");
    }
    const int length = static_cast<int>(fs["feature_length"]);
    const int classes = static_cast<int>(fs["class_count"]);
    if (length != layout_.length || classes != class_count_) {
      std::ostringstream s;
      s << "svm file " << path << " has " << length << " features and " << classes
        << " classes, the model's layout " << layout_.Describe() << " and class list have "
        << layout_.length << " and " << class_count_;
      throw ModelError(s.str());
    }
    cv::Mat mean, inv_std;
    fs["mean"] >> mean;
    fs["inv_std"] >> inv_std;
    if (mean.type() != CV_32F || inv_std.type() != CV_32F ||
        static_cast<int>(mean.total()) != length || static_cast<int>(inv_std.total()) != length) {
      throw ModelError(corrupt + "bad standardisation vectors");
    }
    std::vector<int> machine_class;
    std::vector<cv::Ptr<cv::ml::SVM>> machines;
    std::vector<float> signs;
    const cv::FileNode list = fs["machines"];
    if (!list.isSeq() || list.size() < 2) throw ModelError(corrupt + "fewer than two machines");
    for (const cv::FileNode& node : list) {
      const int k = static_cast<int>(node["class"]);
      if (k < 0 || k >= class_count_) throw ModelError(corrupt + "machine class out of range");
      cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
      svm->read(node["svm"]);
      if (!svm->isTrained() || svm->getVarCount() != length) {
        throw ModelError(corrupt + "machine of class " + std::to_string(k) + " is not usable");
      }
      machine_class.push_back(k);
      machines.push_back(svm);
      signs.push_back(static_cast<float>(node["sign"]));
    }
    const double temperature = static_cast<double>(fs["temperature"]);
    if (!(temperature > 0.0) || !std::isfinite(temperature)) {
      throw ModelError(corrupt + "bad softmax temperature");
    }
    mean_ = mean.reshape(1, 1);
    inv_std_ = inv_std.reshape(1, 1);
    temperature_ = temperature;
    c_ = static_cast<double>(fs["c"]);
    gamma_ = static_cast<double>(fs["gamma"]);
    machine_class_ = std::move(machine_class);
    machines_ = std::move(machines);
    machine_sign_ = std::move(signs);
  } catch (const cv::Exception& e) {
    throw ModelError(corrupt + e.msg);
  }
}

}  // namespace classifier
}  // namespace terrain
