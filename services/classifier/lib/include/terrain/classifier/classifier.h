#pragma once
// Per-block classifiers p(s | f) through OpenCV's cv::ml (paper section 4):
//  - RandomTreesClassifier: cv::ml::RTrees; p(l | f) = |{T_i : T_i(f) = l}| / |T|, the fraction
//    of trees voting for class l (eq. 7), from cv::ml::RTrees::getVotes.
//  - SvmClassifier: the paper's RBF-SVM baseline. OpenCV's multi-class C-SVC is one-vs-one and
//    gives no probabilities, so we train one binary RBF machine per class (one-vs-rest) on
//    standardised features and turn the K decision values d_l into probabilities with a
//    softmax p(l | f) = exp(T d_l) / sum_m exp(T d_m); the temperature T > 0 is fitted on the
//    training set by maximising its log-likelihood (golden-section search over log T).
// Both are seeded from ClassifierOptions::seed (cv::theRNG().state), so training is
// reproducible. Class balancing: see ClassBalancing in classifier_options.proto.
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/ml.hpp>

#include "services/classifier/lib/classifier_options.pb.h"
#include "terrain/classifier/features.h"

namespace terrain {
namespace classifier {

// Missing, unreadable, corrupt or mismatched model files.
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Short method names used in files, JSON and the command line.
constexpr const char* kMethodRt = "rt";
constexpr const char* kMethodSvm = "svm";
constexpr const char* kMethodRtCrf = "rt_crf";

struct TrainingStats {
  std::string method;               // "rt" | "svm"
  int samples = 0;                  // training samples used
  std::vector<int> class_counts;    // per class id
  double training_accuracy = 0.0;   // on the training samples, 0..1
  double seconds = 0.0;             // wall time of training [s]
  std::map<std::string, double> values;  // method specifics (SVM: c, gamma, temperature)
};

class Classifier {
 public:
  Classifier(FeatureLayout layout, int class_count, ClassifierOptions options);
  virtual ~Classifier() = default;
  Classifier(const Classifier&) = delete;
  Classifier& operator=(const Classifier&) = delete;

  virtual const char* method() const = 0;  // kMethodRt | kMethodSvm
  const FeatureLayout& layout() const { return layout_; }
  int class_count() const { return class_count_; }
  const ClassifierOptions& options() const { return options_; }
  virtual bool trained() const = 0;

  // features: N x layout().length CV_32F; labels: N x 1 (or 1 x N) CV_32S in [0, class_count).
  // Balancing as options().balancing(). Throws std::invalid_argument on bad input.
  TrainingStats Train(const cv::Mat& features, const cv::Mat& labels);

  // N x class_count() CV_32F; every row is a distribution over the class ids (sums to 1).
  // Throws std::invalid_argument for a bad feature matrix (wrong length, NaN, ...) and
  // std::logic_error when not trained.
  cv::Mat PredictProbabilities(const cv::Mat& features) const;
  // Most probable class id per row (ties: the lowest id).
  std::vector<uint8_t> PredictLabels(const cv::Mat& features) const;

  // One file in OpenCV's FileStorage format (".yml.gz" compresses). Load throws ModelError
  // naming the file when it is missing, corrupt or does not fit layout / class count.
  virtual void Save(const std::string& path) const = 0;
  virtual void Load(const std::string& path) = 0;

 protected:
  virtual TrainingStats TrainImpl(const cv::Mat& features, const cv::Mat& labels,
                                  const std::vector<float>& sample_weights) = 0;
  virtual cv::Mat PredictImpl(const cv::Mat& features) const = 0;

  FeatureLayout layout_;
  int class_count_;
  ClassifierOptions options_;
};

class RandomTreesClassifier : public Classifier {
 public:
  RandomTreesClassifier(FeatureLayout layout, int class_count, ClassifierOptions options);
  const char* method() const override { return kMethodRt; }
  bool trained() const override;
  // N x class_count() CV_32S: trees voting for each class id (rows sum to the tree count).
  cv::Mat Votes(const cv::Mat& features) const;
  // The trained forest (for inspection, e.g. walking its trees in tests).
  cv::Ptr<cv::ml::RTrees> forest() const { return forest_; }
  int tree_count() const;
  void Save(const std::string& path) const override;
  void Load(const std::string& path) override;

 protected:
  TrainingStats TrainImpl(const cv::Mat& features, const cv::Mat& labels,
                          const std::vector<float>& sample_weights) override;
  cv::Mat PredictImpl(const cv::Mat& features) const override;

 private:
  cv::Ptr<cv::ml::RTrees> forest_;
};

class SvmClassifier : public Classifier {
 public:
  SvmClassifier(FeatureLayout layout, int class_count, ClassifierOptions options);
  const char* method() const override { return kMethodSvm; }
  bool trained() const override { return !machines_.empty(); }
  // N x class_count() CV_32F one-vs-rest decision values (larger = more like the class;
  // -inf for classes absent from training).
  cv::Mat DecisionValues(const cv::Mat& features) const;
  double temperature() const { return temperature_; }
  void Save(const std::string& path) const override;
  void Load(const std::string& path) override;

 protected:
  TrainingStats TrainImpl(const cv::Mat& features, const cv::Mat& labels,
                          const std::vector<float>& sample_weights) override;
  cv::Mat PredictImpl(const cv::Mat& features) const override;

 private:
  cv::Mat Standardise(const cv::Mat& features) const;

  std::vector<int> machine_class_;             // class id of each one-vs-rest machine
  std::vector<cv::Ptr<cv::ml::SVM>> machines_;
  std::vector<float> machine_sign_;            // +1 / -1: orientation of OpenCV's raw output
  cv::Mat mean_;                               // 1 x length CV_32F, training means
  cv::Mat inv_std_;                            // 1 x length CV_32F, 1 / training std (0 if std 0)
  double temperature_ = 1.0;                   // softmax temperature T
  double c_ = 0.0;                             // C used
  double gamma_ = 0.0;                         // gamma used [1/std^2]
};

// The classifier of `method` (RANDOM_TREES or SVM_RBF), untrained.
std::unique_ptr<Classifier> CreateClassifier(ClassifierMethod method, const FeatureLayout& layout,
                                             int class_count, const ClassifierOptions& options);

// Per-sample weights of the balancing mode (all 1 for NO_BALANCING), labels CV_32S.
std::vector<float> BalancingWeights(const cv::Mat& labels, int class_count,
                                    ClassBalancing balancing);

}  // namespace classifier
}  // namespace terrain
