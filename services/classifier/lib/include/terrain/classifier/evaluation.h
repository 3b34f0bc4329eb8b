#pragma once
// Evaluation of labelings against ground truth: overall accuracy, per-class precision / recall,
// confusion matrix (rows = true class, columns = predicted class), as text, JSON and a rendered
// PNG in the style of the paper's Fig. 9.
//
// JSON of one evaluation:
//   {"accuracy": 0.93, "evaluated": 1200, "correct": 1116, "unclassified": 0,
//    "per_class": {"grass": {"precision": .., "recall": .., "f1": .., "support": ..,
//                            "predicted": ..}, ...},
//    "confusion": {"classes": ["grass", ...], "matrix": [[..], ..]}}
// A report is an object of evaluations by method: {"svm": {...}, "rt": {...}, "rt_crf": {...}}.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace terrain {
namespace classifier {

struct ClassMetrics {
  double precision = 0.0;  // correct / predicted as the class (0 when never predicted)
  double recall = 0.0;     // correct / truly of the class (0 when absent)
  double f1 = 0.0;
  int64_t support = 0;     // blocks truly of the class
  int64_t predicted = 0;   // blocks predicted as the class
};

struct Evaluation {
  std::vector<std::string> class_names;
  std::vector<std::vector<int64_t>> confusion;  // [true][predicted]
  int64_t evaluated = 0;     // blocks with a known true label
  int64_t correct = 0;
  int64_t unclassified = 0;  // known truth but predicted 255 (counted as wrong)
  double accuracy = 0.0;     // correct / evaluated, 0..1
  std::vector<ClassMetrics> per_class;

  explicit Evaluation(std::vector<std::string> names = {});
  // Adds pairs; true labels 255 are skipped; throws std::invalid_argument on a size mismatch
  // or a label outside the class list (other than 255).
  void Add(const std::vector<uint8_t>& truth, const std::vector<uint8_t>& predicted);
  // Recomputes accuracy and per_class from the confusion matrix (Add calls it).
  void Finish();
};

// Calibration of a classifier's probabilities: the probability it gives its own label (the
// confidence) against how often that label is right, in equal-width confidence bins
// (reliability table), and the expected calibration error
//   ECE = sum_b (n_b / n) |mean confidence_b - accuracy_b|.
struct Calibration {
  struct Bin {
    double lower = 0.0, upper = 0.0;  // confidence range [lower, upper)
    int64_t count = 0;
    double confidence_sum = 0.0;
    int64_t correct = 0;
  };
  std::vector<Bin> bins;
  int64_t evaluated = 0;

  explicit Calibration(int bin_count = 15);
  // probabilities: N x L rows; predicted / truth: N labels (truth 255 skipped). Throws
  // std::invalid_argument on a size mismatch or a predicted label outside 0..L-1.
  void Add(const cv::Mat& probabilities, const std::vector<uint8_t>& predicted,
           const std::vector<uint8_t>& truth);
  double ExpectedError() const;  // ECE, 0..1 (0 without blocks)
};

// An evaluation of one method with the calibration of its probabilities.
struct MethodEvaluation {
  std::string method;       // "svm" | "rt" | "rt_crf"
  Evaluation evaluation;    // labels against ground truth
  Calibration calibration;  // of the published probabilities
};

std::string ToJson(const Evaluation& evaluation, int indent = 2);
// {"svm": {..., "calibration": {"ece": .., "bins": [...]}}, "rt": ..., "rt_crf": ...}
std::string ReportJson(const std::vector<MethodEvaluation>& report, int indent = 2);
// The reliability table and ECE as plain text.
std::string ToText(const Calibration& calibration, const std::string& title);
// {"svm": ..., "rt": ..., "rt_crf": ...} in the given order.
std::string ReportJson(const std::vector<std::pair<std::string, Evaluation>>& report,
                       int indent = 2);
// Accuracy, per-class table and confusion matrix as plain text.
std::string ToText(const Evaluation& evaluation, const std::string& title);

// One confusion matrix as a BGR image: rows true class, columns predicted, cells shaded by the
// row-normalised fraction with the percentage printed, class names on both axes, title and
// overall accuracy on top.
cv::Mat RenderConfusionMatrix(const Evaluation& evaluation, const std::string& title);
// Several matrices side by side (Fig. 9: SVM, RT, RT+CRF); throws std::runtime_error naming
// the path if it cannot be written.
void WriteConfusionPng(const std::string& path,
                       const std::vector<std::pair<std::string, Evaluation>>& report);

}  // namespace classifier
}  // namespace terrain
