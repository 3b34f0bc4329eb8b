#include "terrain/map_types/shard.h"
#include "terrain/classifier_node/conversions.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "terrain/classifier/classifier.h"
#include "terrain/classifier_node/sharding.h"
#include "terrain/msg_conversions/map_types_conversions.h"

namespace terrain {
namespace classifier_node {

namespace {

[[noreturn]] void Fail(const classifier::BlockKey& key, const std::string& what) {
  throw BatchError("block " + classifier::ToString(key) + ": " + what);
}

void CheckFinite(const classifier::BlockKey& key, float v, const char* name, int index = -1) {
  if (std::isfinite(v)) return;
  std::ostringstream s;
  s << name;
  if (index >= 0) s << "[" << index << "]";
  s << " is not finite (" << v << ")";
  Fail(key, s.str());
}

template <size_t N>
void CheckHistogram(const classifier::BlockKey& key, const std::array<float, N>& h,
                    const char* name, uint32_t voxel_count) {
  double sum = 0.0;
  for (size_t b = 0; b < N; ++b) {
    CheckFinite(key, h[b], name, static_cast<int>(b));
    if (h[b] < 0.f) {
      std::ostringstream s;
      s << name << "[" << b << "] is negative (" << h[b] << ")";
      Fail(key, s.str());
    }
    sum += h[b];
  }
  if (sum == 0.0 && voxel_count == 0) return;
  if (std::abs(sum - 1.0) > 1e-3) {
    std::ostringstream s;
    s << name << " sums to " << sum << ", not 1 (a normalised " << N << "-bin histogram)";
    Fail(key, s.str());
  }
}

}  // namespace

msg::blocks::RegionKey RegionMessageOfBlock(const classifier::BlockKey& block, int region_size_blocks) {
  msg::blocks::RegionKey r;
  map_types::ToMessage(map_types::RegionOfBlock(block, region_size_blocks), &r);
  return r;
}

std::string ToString(const msg::blocks::RegionKey& region) {
  std::ostringstream s;
  s << "(" << region.x() << ", " << region.y() << ", " << region.z() << ")";
  return s.str();
}

classifier::BlockSample FromMessage(const msg::blocks::BlockFeatures& f) {
  classifier::BlockSample s;
  s.key = FromMessage(f.key());
  s.point_count = f.point_count();
  CheckFinite(s.key, f.median_height(), "median_height");
  s.median_height = f.median_height();
  CheckFinite(s.key, f.mean_hue(), "mean_hue");
  CheckFinite(s.key, f.mean_saturation(), "mean_saturation");
  s.mean_hue = f.mean_hue();
  s.mean_saturation = f.mean_saturation();
  for (int c = 0; c < 3; ++c) {
    const float v = f.mean_rgb()[static_cast<size_t>(c)];
    CheckFinite(s.key, v, "mean_rgb", c);
    if (v < 0.f || v > 255.f) {
      std::ostringstream m;
      m << "mean_rgb[" << c << "] = " << v << " is outside 0..255";
      Fail(s.key, m.str());
    }
    s.mean_rgb[static_cast<size_t>(c)] = v;
  }
  static_assert(msg::blocks::HISTOGRAM_BINS == classifier::kHistogramBins, "histogram bins");
  std::copy(f.hue_histogram().begin(), f.hue_histogram().end(), s.hue_histogram.begin());
  std::copy(f.saturation_histogram().begin(), f.saturation_histogram().end(),
            s.saturation_histogram.begin());
  CheckHistogram(s.key, s.hue_histogram, "hue_histogram", f.voxel_count());
  CheckHistogram(s.key, s.saturation_histogram, "saturation_histogram", f.voxel_count());
  static_assert(msg::blocks::EXTENDED_FEATURES == classifier::kExtendedFeatureCount, "extended features");
  if (!f.extended().empty() && f.extended().size() != classifier::kExtendedFeatureCount) {
    std::ostringstream m;
    m << "extended has " << f.extended().size() << " values, expected " << classifier::kExtendedFeatureCount
      << " (or none)";
    Fail(s.key, m.str());
  }
  for (size_t i = 0; i < f.extended().size(); ++i) CheckFinite(s.key, f.extended()[i], "extended", static_cast<int>(i));
  s.extended = f.extended();
  return s;
}

std::vector<classifier::BlockSample> FromMessage(const msg::blocks::BlockFeatureBatch& batch,
                                                 const BatchCheck& check) {
  const std::string where = "feature batch of region " + ToString(batch.region()) + ": ";
  if (batch.header().frame_id() != "map") {
    throw BatchError(where + "frame_id is '" + batch.header().frame_id() + "', expected 'map'");
  }
  if (!(std::abs(batch.block_size() - check.block_size) <= 1e-6 * check.block_size)) {
    std::ostringstream s;
    s << where << "block_size " << batch.block_size() << " m differs from the configured "
      << check.block_size << " m (another map configuration)";
    throw BatchError(s.str());
  }
  if (batch.shard() >= check.shard_count) {
    throw BatchError(where + "shard " + std::to_string(batch.shard()) + " is not below " +
                     std::to_string(check.shard_count));
  }
  std::vector<classifier::BlockSample> samples;
  samples.reserve(batch.blocks().size());
  try {
    for (const msg::blocks::BlockFeatures& f : batch.blocks()) {
      samples.push_back(FromMessage(f));
      const msg::blocks::RegionKey r = RegionMessageOfBlock(samples.back().key, check.region_size_blocks);
      if (r.x() != batch.region().x() || r.y() != batch.region().y() ||
          r.z() != batch.region().z()) {
        throw BatchError("block " + classifier::ToString(samples.back().key) +
                         ": unknown block key, it lies in region " + ToString(r) + " (" +
                         std::to_string(check.region_size_blocks) + " blocks per region)");
      }
    }
  } catch (const BatchError& e) {
    throw BatchError(where + e.what());
  }
  std::sort(samples.begin(), samples.end(),
            [](const classifier::BlockSample& a, const classifier::BlockSample& b) {
              return classifier::BlockKeyLess()(a.key, b.key);
            });
  for (size_t i = 1; i < samples.size(); ++i) {
    if (samples[i].key == samples[i - 1].key) {
      throw BatchError(where + "two blocks with the key " + classifier::ToString(samples[i].key));
    }
  }
  return samples;
}

void ToMessage(const classifier::BlockSample& s, msg::blocks::BlockFeatures* m) {
  ToMessage(s.key, &m->key());
  m->point_count(s.point_count);
  m->voxel_count(s.point_count);  // BlockSample keeps no voxel count; the point count stands in
  for (size_t c = 0; c < 3; ++c) m->mean_rgb()[c] = s.mean_rgb[c];
  m->median_height(s.median_height);
  m->mean_hue(s.mean_hue);
  m->mean_saturation(s.mean_saturation);
  std::copy(s.hue_histogram.begin(), s.hue_histogram.end(), m->hue_histogram().begin());
  std::copy(s.saturation_histogram.begin(), s.saturation_histogram.end(),
            m->saturation_histogram().begin());
  m->extended(s.extended);
}

std::map<msg::blocks::RegionKey, msg::blocks::BlockFeatureBatch, RegionKeyLess> ToBatches(
    const std::vector<classifier::BlockSample>& samples, int region_size_blocks,
    uint64_t map_version, double block_size, int64_t stamp_ns) {
  std::vector<const classifier::BlockSample*> sorted;
  sorted.reserve(samples.size());
  for (const auto& s : samples) sorted.push_back(&s);
  std::sort(sorted.begin(), sorted.end(),
            [](const classifier::BlockSample* a, const classifier::BlockSample* b) {
              return classifier::BlockKeyLess()(a->key, b->key);
            });
  std::map<msg::blocks::RegionKey, msg::blocks::BlockFeatureBatch, RegionKeyLess> out;
  for (const classifier::BlockSample* s : sorted) {
    const msg::blocks::RegionKey r = RegionMessageOfBlock(s->key, region_size_blocks);
    auto it = out.find(r);
    if (it == out.end()) {
      msg::blocks::BlockFeatureBatch b;
      b.header().frame_id("map");
      b.header().stamp_ns(stamp_ns);
      b.region(r);
      b.shard(map_types::ShardOf({r.x(), r.y(), r.z()}));
      b.map_version(map_version);
      b.block_size(block_size);
      b.ground_plane().normal().z(1.0);
      it = out.emplace(r, std::move(b)).first;
    }
    msg::blocks::BlockFeatures f;
    ToMessage(*s, &f);
    it->second.blocks().push_back(f);
  }
  return out;
}

msg::blocks::ClassifierMethod MethodFromName(const std::string& method) {
  if (method == classifier::kMethodSvm) return msg::blocks::SVM;
  if (method == classifier::kMethodRt) return msg::blocks::RANDOM_TREES;
  if (method == classifier::kMethodRtCrf) return msg::blocks::RANDOM_TREES_CRF;
  throw std::invalid_argument("unknown classifier method '" + method +
                              "' (expected svm, rt or rt_crf)");
}

const char* MethodName(msg::blocks::ClassifierMethod method) {
  switch (method) {
    case msg::blocks::SVM: return classifier::kMethodSvm;
    case msg::blocks::RANDOM_TREES: return classifier::kMethodRt;
    case msg::blocks::RANDOM_TREES_CRF: return classifier::kMethodRtCrf;
  }
  return "?";
}

void ToLabelBatch(const msg::blocks::RegionKey& region, uint32_t shard, uint64_t map_version,
                  const std::vector<classifier::BlockKey>& keys, const std::vector<uint8_t>& labels,
                  const cv::Mat& probabilities, const std::string& method,
                  const std::string& catalogue, const std::string& model_id, int64_t stamp_ns,
                  uint64_t sequence, msg::blocks::BlockLabelBatch* m) {
  if (labels.size() != keys.size() || probabilities.rows != static_cast<int>(keys.size()) ||
      (probabilities.rows > 0 && probabilities.type() != CV_32F)) {
    throw std::invalid_argument("label batch: " + std::to_string(keys.size()) + " keys, " +
                                std::to_string(labels.size()) + " labels, " +
                                std::to_string(probabilities.rows) + " probability rows");
  }
  map_types::FillHeader(stamp_ns, sequence, "map", &m->header());
  m->region(region);
  m->shard(shard);
  m->map_version(map_version);
  m->method(MethodFromName(method));
  m->catalogue(catalogue);
  m->model_id(model_id);
  m->labels().clear();
  m->labels().reserve(keys.size());
  for (size_t i = 0; i < keys.size(); ++i) {
    msg::blocks::BlockLabel l;
    ToMessage(keys[i], &l.key());
    l.label(labels[i]);
    const float* row = probabilities.ptr<float>(static_cast<int>(i));
    l.probabilities(std::vector<float>(row, row + probabilities.cols));
    m->labels().push_back(std::move(l));
  }
}

}  // namespace classifier_node
}  // namespace terrain
