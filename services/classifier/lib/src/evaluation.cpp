#include "terrain/classifier/evaluation.h"

#include <algorithm>
#include <cstdio>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace terrain {
namespace classifier {

Evaluation::Evaluation(std::vector<std::string> names) : class_names(std::move(names)) {
  const size_t k = class_names.size();
  confusion.assign(k, std::vector<int64_t>(k, 0));
  per_class.assign(k, ClassMetrics{});
}

void Evaluation::Add(const std::vector<uint8_t>& truth, const std::vector<uint8_t>& predicted) {
  if (truth.size() != predicted.size()) {
    throw std::invalid_argument("evaluation: " + std::to_string(truth.size()) +
                                " true labels but " + std::to_string(predicted.size()) +
                                " predicted labels");
  }
  const size_t k = class_names.size();
  for (size_t i = 0; i < truth.size(); ++i) {
    if (truth[i] == 255) continue;
    if (truth[i] >= k || (predicted[i] >= k && predicted[i] != 255)) {
      throw std::invalid_argument("evaluation: label " +
                                  std::to_string(truth[i] >= k ? truth[i] : predicted[i]) +
                                  " of block " + std::to_string(i) + " is not one of the " +
                                  std::to_string(k) + " classes");
    }
    ++evaluated;
    if (predicted[i] == 255) {
      ++unclassified;
      continue;
    }
    ++confusion[truth[i]][predicted[i]];
    if (truth[i] == predicted[i]) ++correct;
  }
  Finish();
}

void Evaluation::Finish() {
  const size_t k = class_names.size();
  per_class.assign(k, ClassMetrics{});
  for (size_t t = 0; t < k; ++t) {
    for (size_t p = 0; p < k; ++p) {
      per_class[t].support += confusion[t][p];
      per_class[p].predicted += confusion[t][p];
    }
  }
  for (size_t c = 0; c < k; ++c) {
    ClassMetrics& m = per_class[c];
    const double tp = static_cast<double>(confusion[c][c]);
    m.precision = m.predicted > 0 ? tp / m.predicted : 0.0;
    m.recall = m.support > 0 ? tp / m.support : 0.0;
    m.f1 = m.precision + m.recall > 0 ? 2 * m.precision * m.recall / (m.precision + m.recall) : 0.0;
  }
  accuracy = evaluated > 0 ? static_cast<double>(correct) / evaluated : 0.0;
}

namespace {

nlohmann::ordered_json Json(const Evaluation& e) {
  nlohmann::ordered_json j;
  j["accuracy"] = e.accuracy;
  j["evaluated"] = e.evaluated;
  j["correct"] = e.correct;
  j["unclassified"] = e.unclassified;
  nlohmann::ordered_json per_class = nlohmann::ordered_json::object();
  for (size_t c = 0; c < e.class_names.size(); ++c) {
    const ClassMetrics& m = e.per_class[c];
    per_class[e.class_names[c]] = {{"precision", m.precision}, {"recall", m.recall},
                                   {"f1", m.f1}, {"support", m.support},
                                   {"predicted", m.predicted}};
  }
  j["per_class"] = per_class;
  j["confusion"] = {{"classes", e.class_names}, {"matrix", e.confusion}};
  return j;
}

}  // namespace

std::string ToJson(const Evaluation& evaluation, int indent) { return Json(evaluation).dump(indent); }

std::string ReportJson(const std::vector<std::pair<std::string, Evaluation>>& report, int indent) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [method, evaluation] : report) j[method] = Json(evaluation);
  return j.dump(indent);
}

std::string ReportJson(const std::vector<MethodEvaluation>& report, int indent) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const MethodEvaluation& m : report) {
    nlohmann::ordered_json e = Json(m.evaluation);
    nlohmann::ordered_json bins = nlohmann::ordered_json::array();
    for (const Calibration::Bin& b : m.calibration.bins) {
      bins.push_back({{"lower", b.lower},
                      {"upper", b.upper},
                      {"count", b.count},
                      {"confidence", b.count > 0 ? b.confidence_sum / static_cast<double>(b.count) : 0.0},
                      {"accuracy", b.count > 0 ? static_cast<double>(b.correct) / static_cast<double>(b.count) : 0.0}});
    }
    e["calibration"] = {{"ece", m.calibration.ExpectedError()},
                        {"evaluated", m.calibration.evaluated},
                        {"bins", bins}};
    j[m.method] = e;
  }
  return j.dump(indent);
}

Calibration::Calibration(int bin_count) {
  if (bin_count < 1) throw std::invalid_argument("calibration needs at least one bin");
  bins.resize(bin_count);
  for (int b = 0; b < bin_count; ++b) {
    bins[b].lower = static_cast<double>(b) / bin_count;
    bins[b].upper = static_cast<double>(b + 1) / bin_count;
  }
}

void Calibration::Add(const cv::Mat& probabilities, const std::vector<uint8_t>& predicted,
                      const std::vector<uint8_t>& truth) {
  if (probabilities.type() != CV_32F || probabilities.rows != static_cast<int>(predicted.size()) ||
      predicted.size() != truth.size()) {
    throw std::invalid_argument("calibration: " + std::to_string(probabilities.rows) + " probability rows, " +
                                std::to_string(predicted.size()) + " labels and " +
                                std::to_string(truth.size()) + " true labels");
  }
  const int n_bins = static_cast<int>(bins.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    if (truth[i] == 255) continue;
    if (predicted[i] >= probabilities.cols) {
      throw std::invalid_argument("calibration: predicted label " + std::to_string(predicted[i]) +
                                  " of block " + std::to_string(i) + " has no probability");
    }
    const double confidence = probabilities.at<float>(static_cast<int>(i), predicted[i]);
    const int b = std::clamp(static_cast<int>(confidence * n_bins), 0, n_bins - 1);
    ++bins[b].count;
    bins[b].confidence_sum += confidence;
    bins[b].correct += predicted[i] == truth[i] ? 1 : 0;
    ++evaluated;
  }
}

double Calibration::ExpectedError() const {
  if (evaluated == 0) return 0.0;
  double e = 0.0;
  for (const Bin& b : bins) {
    e += std::abs(b.confidence_sum - static_cast<double>(b.correct));
  }
  return e / static_cast<double>(evaluated);
}

std::string ToText(const Calibration& c, const std::string& title) {
  std::ostringstream s;
  s << title << ": expected calibration error " << std::fixed << std::setprecision(3)
    << c.ExpectedError() << " over " << c.evaluated << " blocks\n";
  s << "  confidence     blocks  mean conf.  accuracy\n";
  for (const Calibration::Bin& b : c.bins) {
    if (b.count == 0) continue;
    s << "  " << std::setprecision(2) << b.lower << "-" << b.upper << std::setw(11) << b.count
      << std::setw(12) << std::setprecision(3) << b.confidence_sum / static_cast<double>(b.count)
      << std::setw(10) << static_cast<double>(b.correct) / static_cast<double>(b.count) << "\n";
  }
  return s.str();
}

std::string ToText(const Evaluation& e, const std::string& title) {
  std::ostringstream s;
  s << title << ": accuracy " << std::fixed << std::setprecision(1) << 100.0 * e.accuracy
    << " % (" << e.correct << " of " << e.evaluated << " blocks";
  if (e.unclassified > 0) s << ", " << e.unclassified << " unclassified";
  s << ")\n";
  size_t w = 10;
  for (const std::string& n : e.class_names) w = std::max(w, n.size() + 2);
  s << std::left << std::setw(static_cast<int>(w)) << "class" << std::right << std::setw(11)
    << "precision" << std::setw(9) << "recall" << std::setw(9) << "support" << "\n";
  for (size_t c = 0; c < e.class_names.size(); ++c) {
    const ClassMetrics& m = e.per_class[c];
    s << std::left << std::setw(static_cast<int>(w)) << e.class_names[c] << std::right
      << std::setw(10) << std::setprecision(1) << 100.0 * m.precision << "%" << std::setw(8)
      << 100.0 * m.recall << "%" << std::setw(9) << m.support << "\n";
  }
  s << "confusion (rows true, columns predicted):\n" << std::left
    << std::setw(static_cast<int>(w)) << "";
  for (const std::string& n : e.class_names) s << std::right << std::setw(9) << n.substr(0, 8);
  s << "\n";
  for (size_t t = 0; t < e.class_names.size(); ++t) {
    s << std::left << std::setw(static_cast<int>(w)) << e.class_names[t] << std::right;
    for (size_t p = 0; p < e.class_names.size(); ++p) s << std::setw(9) << e.confusion[t][p];
    s << "\n";
  }
  return s.str();
}

cv::Mat RenderConfusionMatrix(const Evaluation& e, const std::string& title) {
  const int k = static_cast<int>(e.class_names.size());
  const int cell = 56;             // [px]
  const int label_w = 100;         // [px] row labels
  const int top = 70;              // [px] title + column labels
  const int margin = 12;           // [px]
  const int w = label_w + k * cell + margin, h = top + k * cell + 40;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%s  (%.1f %%)", title.c_str(), 100.0 * e.accuracy);
  cv::putText(img, buf, {margin, 22}, font, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  for (int c = 0; c < k; ++c) {
    const std::string name = e.class_names[c].substr(0, 8);
    cv::putText(img, name, {label_w + c * cell + 2, top - 8}, font, 0.32, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    cv::putText(img, name, {margin / 2, top + c * cell + cell / 2 + 4}, font, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  for (int t = 0; t < k; ++t) {
    int64_t row_total = 0;
    for (int p = 0; p < k; ++p) row_total += e.confusion[t][p];
    for (int p = 0; p < k; ++p) {
      const double f = row_total > 0 ? static_cast<double>(e.confusion[t][p]) / row_total : 0.0;
      // White (0) to dark blue (1), BGR.
      const cv::Scalar colour(255 - 80 * f, 255 - 200 * f, 255 - 230 * f);
      const cv::Rect r(label_w + p * cell, top + t * cell, cell, cell);
      cv::rectangle(img, r, colour, cv::FILLED);
      cv::rectangle(img, r, cv::Scalar(160, 160, 160), 1);
      std::snprintf(buf, sizeof(buf), "%.0f%%", 100.0 * f);
      const cv::Scalar ink = f > 0.55 ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0);
      cv::putText(img, buf, {r.x + 8, r.y + cell / 2 + 5}, font, 0.42, ink, 1, cv::LINE_AA);
    }
  }
  cv::putText(img, "rows: true class, columns: predicted", {margin, h - 14}, font, 0.4,
              cv::Scalar(80, 80, 80), 1, cv::LINE_AA);
  return img;
}

void WriteConfusionPng(const std::string& path,
                       const std::vector<std::pair<std::string, Evaluation>>& report) {
  if (report.empty()) throw std::invalid_argument("confusion PNG: no evaluation to render");
  std::vector<cv::Mat> panels;
  int height = 0;
  for (const auto& [name, evaluation] : report) {
    panels.push_back(RenderConfusionMatrix(evaluation, name));
    height = std::max(height, panels.back().rows);
  }
  for (cv::Mat& p : panels) {
    if (p.rows < height) {
      cv::copyMakeBorder(p, p, 0, height - p.rows, 0, 0, cv::BORDER_CONSTANT,
                         cv::Scalar(255, 255, 255));
    }
  }
  cv::Mat out;
  cv::hconcat(panels, out);
  bool ok = false;
  try {
    ok = cv::imwrite(path, out);
  } catch (const cv::Exception& e) {
    throw std::runtime_error("cannot write confusion matrix image " + path + ": " + e.msg);
  }
  if (!ok) throw std::runtime_error("cannot write confusion matrix image " + path);
}

}  // namespace classifier
}  // namespace terrain
