#include "terrain/classifier/features.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace terrain {
namespace classifier {

FeatureLayout FeatureLayout::Outdoor() { return FeatureLayout{"outdoor", 1 + 2 * kHistogramBins, 1, true, {}}; }
FeatureLayout FeatureLayout::Indoor() { return FeatureLayout{"indoor", 2, 1, true, {}}; }

namespace {

struct ExtendedGroup {
  const char* name;
  std::vector<int> indices;  // into BlockSample::extended (octree ExtendedFeature order)
};

const std::vector<ExtendedGroup>& ExtendedGroups() {
  static const std::vector<ExtendedGroup> groups = {
      {"shape", {0, 1, 2, 3}},   {"extent", {4, 5, 6, 7, 8}}, {"spread", {10, 13, 14, 16, 17}},
      {"value", {9}},            {"chroma", {11, 12, 15}},    {"ground", {18}},
      {"context", {19, 20, 21, 22, 23, 24, 25, 26, 27, 28}}};
  return groups;
}

FeatureLayout ExtendedLayout(const std::string& name, const std::string& groups) {
  FeatureLayout l;
  l.name = name;
  l.version = 2;  // 2: the context group (and 29 extended values); 1 had 19
  std::vector<std::string> tokens;
  if (groups.empty()) {
    for (const auto& g : ExtendedGroups()) tokens.push_back(g.name);
  } else {
    size_t start = 0;
    while (start <= groups.size()) {
      const size_t end = std::min(groups.find('+', start), groups.size());
      tokens.push_back(groups.substr(start, end - start));
      start = end + 1;
    }
  }
  std::vector<bool> used(ExtendedGroups().size(), false);
  for (const std::string& t : tokens) {
    if (t == "nohist") {
      l.histograms = false;
      continue;
    }
    bool found = false;
    for (size_t g = 0; g < ExtendedGroups().size(); ++g) {
      if (t != ExtendedGroups()[g].name) continue;
      if (used[g]) throw std::invalid_argument("feature layout '" + name + "' lists group '" + t + "' twice");
      used[g] = true;
      found = true;
    }
    if (!found) {
      throw std::invalid_argument("feature layout '" + name + "': unknown group '" + t +
                                  "' (groups: shape, extent, spread, value, chroma, ground, context, nohist)");
    }
  }
  // Groups in their fixed order, whatever the order of the name.
  for (size_t g = 0; g < ExtendedGroups().size(); ++g) {
    if (!used[g]) continue;
    l.extended_indices.insert(l.extended_indices.end(), ExtendedGroups()[g].indices.begin(),
                              ExtendedGroups()[g].indices.end());
  }
  l.length = (l.histograms ? 1 + 2 * kHistogramBins : 1) + static_cast<int>(l.extended_indices.size());
  return l;
}

}  // namespace

FeatureLayout FeatureLayout::Extended() { return ExtendedLayout("extended", ""); }

FeatureLayout FeatureLayout::ByName(const std::string& name) {
  if (name == "outdoor") return Outdoor();
  if (name == "indoor") return Indoor();
  if (name == "extended") return Extended();
  if (name.rfind("extended/", 0) == 0 && name.size() > 9) return ExtendedLayout(name, name.substr(9));
  throw std::invalid_argument("unknown feature layout '" + name +
                              "' (expected 'outdoor', 'indoor', 'extended' or 'extended/GROUPS')");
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
  if (layout.NeedsExtended()) {
    if (sample.extended.size() != static_cast<size_t>(kExtendedFeatureCount)) {
      std::ostringstream s;
      s << "block " << ToString(sample.key) << ": feature layout " << layout.Describe() << " needs the "
        << kExtendedFeatureCount << " extended block features, the block has " << sample.extended.size()
        << " (a map or feature batch computed without them, or before the context group: rebuild the map, or "
           "use a model of layout 'outdoor')";
      throw std::invalid_argument(s.str());
    }
    const int fixed = layout.histograms ? 1 + 2 * kHistogramBins : 1;
    if (layout.length != fixed + static_cast<int>(layout.extended_indices.size())) {
      throw std::invalid_argument("unsupported feature layout " + layout.Describe());
    }
    CheckFinite(sample.median_height, sample, "median_height", -1);
    out[0] = sample.median_height;
    if (layout.histograms) {
      for (int b = 0; b < kHistogramBins; ++b) {
        CheckFinite(sample.hue_histogram[b], sample, "hue_histogram", b);
        CheckFinite(sample.saturation_histogram[b], sample, "saturation_histogram", b);
        out[1 + b] = sample.hue_histogram[b];
        out[1 + kHistogramBins + b] = sample.saturation_histogram[b];
      }
    }
    for (size_t k = 0; k < layout.extended_indices.size(); ++k) {
      const int i = layout.extended_indices[k];
      CheckFinite(sample.extended[static_cast<size_t>(i)], sample, "extended", i);
      out[static_cast<size_t>(fixed) + k] = sample.extended[static_cast<size_t>(i)];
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
