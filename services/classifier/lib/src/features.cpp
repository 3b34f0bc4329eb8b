#include "terrain/classifier/features.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace terrain {
namespace classifier {


FeatureLayout FeatureLayout::Outdoor() { return FeatureLayout{"outdoor", 1 + 2 * kHistogramBins, 1}; }
FeatureLayout FeatureLayout::Indoor() { return FeatureLayout{"indoor", 2, 1}; }

FeatureLayout FeatureLayout::ByName(const std::string& name) {
  if (name == "outdoor") return Outdoor();
  if (name == "indoor") return Indoor();
  throw std::invalid_argument("unknown feature layout '" + name +
                              "' (expected 'outdoor' or 'indoor')");
}

std::string FeatureLayout::Describe() const {
  std::ostringstream s;
  s << "'" << name << "' v" << version << " (" << length << " values)";
  return s.str();
}

namespace {

void CheckFinite(float value, const BlockSample& sample, const char* what, int index) {
  if (!std::isfinite(value)) {
    std::ostringstream s;
    s << "block " << ToString(sample.key) << ": feature " << what;
    if (index >= 0) s << "[" << index << "]";
    s << " is not finite (" << value << ")";
    throw std::invalid_argument(s.str());
  }
}

}  // namespace

void ExtractFeatures(const FeatureLayout& layout, const BlockSample& sample, float* out) {
  if (layout.name == "outdoor" && layout.length == 1 + 2 * kHistogramBins) {
    CheckFinite(sample.median_height, sample, "median_height", -1);
    out[0] = sample.median_height;
    for (int b = 0; b < kHistogramBins; ++b) {
      CheckFinite(sample.hue_histogram[b], sample, "hue_histogram", b);
      CheckFinite(sample.saturation_histogram[b], sample, "saturation_histogram", b);
      out[1 + b] = sample.hue_histogram[b];
      out[1 + kHistogramBins + b] = sample.saturation_histogram[b];
    }
    return;
  }
  if (layout.name == "indoor" && layout.length == 2) {
    CheckFinite(sample.mean_hue, sample, "mean_hue", -1);
    CheckFinite(sample.mean_saturation, sample, "mean_saturation", -1);
    out[0] = sample.mean_hue;
    out[1] = sample.mean_saturation;
    return;
  }
  throw std::invalid_argument("unsupported feature layout " + layout.Describe());
}

cv::Mat FeatureMatrix(const FeatureLayout& layout, const std::vector<BlockSample>& samples) {
  cv::Mat m(static_cast<int>(samples.size()), layout.length, CV_32F);
  for (size_t i = 0; i < samples.size(); ++i) {
    ExtractFeatures(layout, samples[i], m.ptr<float>(static_cast<int>(i)));
  }
  return m;
}

void ValidateFeatureMatrix(const FeatureLayout& layout, const cv::Mat& features) {
  if (features.empty()) throw std::invalid_argument("feature matrix is empty");
  if (features.type() != CV_32F) {
    throw std::invalid_argument("feature matrix must be CV_32F with one channel (type " +
                                std::to_string(features.type()) + ")");
  }
  if (features.cols != layout.length) {
    std::ostringstream s;
    s << "feature vectors have " << features.cols << " values, layout " << layout.Describe()
      << " needs " << layout.length;
    throw std::invalid_argument(s.str());
  }
  for (int r = 0; r < features.rows; ++r) {
    const float* row = features.ptr<float>(r);
    for (int c = 0; c < features.cols; ++c) {
      if (!std::isfinite(row[c])) {
        std::ostringstream s;
        s << "feature vector " << r << " value " << c << " is not finite (" << row[c] << ")";
        throw std::invalid_argument(s.str());
      }
    }
  }
}

}  // namespace classifier
}  // namespace terrain
