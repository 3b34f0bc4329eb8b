#include "terrain/classifier/region_labeller.h"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace terrain {
namespace classifier {
namespace {

using map_types::FloorDiv;

const Classifier* UnaryClassifier(const TerrainModel& model, const std::string& method) {
  if (method != kMethodSvm && method != kMethodRt && method != kMethodRtCrf) {
    throw std::invalid_argument("region labeller: unknown method '" + method +
                                "' (svm, rt or rt_crf)");
  }
  return &model.ClassifierFor(method == kMethodRtCrf ? kMethodRt : method);
}

}  // namespace

RegionLabeller::RegionLabeller(const TerrainModel& model, RegionLabellerOptions options)
    : model_(model), options_(std::move(options)), classifier_(UnaryClassifier(model, options_.method)) {
  if (options_.region_size_blocks < 1) {
    throw std::invalid_argument("region labeller: region_size_blocks must be >= 1, got " +
                                std::to_string(options_.region_size_blocks));
  }
  if (options_.halo_blocks < 0) {
    throw std::invalid_argument("region labeller: halo_blocks must be >= 0, got " +
                                std::to_string(options_.halo_blocks));
  }
}

RegionLabeller::~RegionLabeller() = default;

RegionLabeller::OfferStatus RegionLabeller::Offer(RegionBatch batch) {
  auto it = regions_.find(batch.region);
  if (it != regions_.end() && it->second.map_version == batch.map_version &&
      it->second.shard == batch.shard && it->second.samples.size() == batch.samples.size()) {
    return OfferStatus::kDuplicate;  // the same state again (a recreated reader's replay)
  }
  if (it == regions_.end()) it = regions_.emplace(batch.region, Region{}).first;
  Region& region = it->second;
  // Blocks that leave the field (a region that lost blocks) need a rebuild: CrfField only
  // inserts and replaces.
  {
    std::set<BlockKey, BlockKeyLess> fresh;
    for (const auto& s : batch.samples) fresh.insert(s.key);
    for (size_t i = 0; i < region.samples.size(); ++i) {
      if (region.in_field[i] && !fresh.count(region.samples[i].key)) full_rebuild_ = true;
    }
  }
  region.shard = batch.shard;
  region.map_version = batch.map_version;
  region.stamp_ns = batch.stamp_ns;
  region.samples = std::move(batch.samples);
  const size_t n = region.samples.size();
  region.probabilities = cv::Mat(static_cast<int>(n), model_.class_count(), CV_32F, cv::Scalar(0));
  region.no_class.assign(n, 0.f);
  region.computed.assign(n, 0);
  region.in_field.assign(n, 0);  // re-entered by Process (Upsert replaces)
  region.new_state = true;
  changed_ = true;
  return OfferStatus::kAccepted;
}

size_t RegionLabeller::CountRegions(const IsOwnFn& is_own) const {
  size_t n = 0;
  for (const auto& [key, region] : regions_) n += is_own(region.shard) ? 1 : 0;
  return n;
}

std::set<map_types::RegionKey> RegionLabeller::OwnRegions(const IsOwnFn& is_own) const {
  std::set<map_types::RegionKey> own;
  for (const auto& [key, region] : regions_) {
    if (is_own(region.shard)) own.insert(key);
  }
  return own;
}

std::vector<uint8_t> RegionLabeller::Wanted(const Region& region, const map_types::RegionKey& key,
                                            bool own_region,
                                            const std::set<map_types::RegionKey>& own) const {
  if (own_region) return std::vector<uint8_t>(region.samples.size(), 1);
  std::vector<uint8_t> wanted(region.samples.size(), 0);
  const int h = options_.halo_blocks;
  if (options_.method != kMethodRtCrf || h == 0 || own.empty()) return wanted;
  const int r = options_.region_size_blocks;
  const int32_t reach = (h + r - 1) / r;  // regions within reach of a block of this region
  bool any = false;
  for (int32_t dx = -reach; dx <= reach && !any; ++dx)
    for (int32_t dy = -reach; dy <= reach && !any; ++dy)
      for (int32_t dz = -reach; dz <= reach && !any; ++dz)
        any = own.count({key.x + dx, key.y + dy, key.z + dz}) != 0;
  if (!any) return wanted;  // no own region near: no block of this region is wanted
  // A block is wanted when the box of +-h blocks around it overlaps an own region.
  for (size_t i = 0; i < region.samples.size(); ++i) {
    const BlockKey& b = region.samples[i].key;
    const int32_t x0 = FloorDiv(b.x - h, r), x1 = FloorDiv(b.x + h, r);
    const int32_t y0 = FloorDiv(b.y - h, r), y1 = FloorDiv(b.y + h, r);
    const int32_t z0 = FloorDiv(b.z - h, r), z1 = FloorDiv(b.z + h, r);
    bool near = false;
    for (int32_t x = x0; x <= x1 && !near; ++x) {
      for (int32_t y = y0; y <= y1 && !near; ++y) {
        for (int32_t z = z0; z <= z1 && !near; ++z) near = own.count({x, y, z}) != 0;
      }
    }
    wanted[i] = near ? 1 : 0;
  }
  return wanted;
}

size_t RegionLabeller::Classify(const std::vector<std::pair<Region*, size_t>>& rows) {
  if (rows.empty()) return 0;
  const FeatureLayout& layout = model_.metadata.layout;
  cv::Mat features(static_cast<int>(rows.size()), layout.length, CV_32F);
  for (size_t r = 0; r < rows.size(); ++r) {
    ExtractFeatures(layout, rows[r].first->samples[rows[r].second],
                    features.ptr<float>(static_cast<int>(r)));
  }
  const cv::Mat p = classifier_->PredictProbabilities(features);
  // The CRF's no-class input (model without a detector: none).
  cv::Mat no_class;
  if (options_.method == kMethodRtCrf && model_.no_class) {
    no_class = model_.no_class->PredictProbabilities(features);
  }
  for (size_t r = 0; r < rows.size(); ++r) {
    Region& region = *rows[r].first;
    p.row(static_cast<int>(r)).copyTo(region.probabilities.row(static_cast<int>(rows[r].second)));
    if (!no_class.empty()) {
      region.no_class[rows[r].second] = no_class.at<float>(static_cast<int>(r), 1);
    }
    region.computed[rows[r].second] = 1;
  }
  return rows.size();
}

RegionLabeller::Step RegionLabeller::Process(std::chrono::steady_clock::time_point now,
                                             const IsOwnFn& is_own, const BacklogFn& backlog) {
  Step step;
  const bool changed = changed_;
  changed_ = false;
  const bool settle_due = settle_pending_ && !changed &&
                          now - last_change_ >= std::chrono::duration<double>(options_.settle_s);
  if (!changed && !full_rebuild_ && !settle_due && deferred_keys_.empty()) return step;
  step.ran = true;

  // Which blocks take part, and classify those that are new.
  std::vector<std::pair<Region*, size_t>> to_classify;
  std::vector<std::pair<Region*, size_t>> to_field;
  const std::set<map_types::RegionKey> own = OwnRegions(is_own);
  for (auto& [key, region] : regions_) {
    const std::vector<uint8_t> wanted = Wanted(region, key, is_own(region.shard), own);
    for (size_t i = 0; i < wanted.size(); ++i) {
      if (!wanted[i] && region.in_field[i]) full_rebuild_ = true;
      if (!wanted[i]) continue;
      if (!region.computed[i]) to_classify.emplace_back(&region, i);
      if (!region.in_field[i] || full_rebuild_) to_field.emplace_back(&region, i);
    }
  }
  step.blocks_classified = Classify(to_classify);

  if (options_.method == kMethodRtCrf) {
    const int classes = model_.class_count();
    if (full_rebuild_ || !field_) {
      field_ = std::make_unique<CrfField>(classes, model_.crf, options_.crf);
      to_field.clear();
      for (auto& [key, region] : regions_) {
        const std::vector<uint8_t> wanted = Wanted(region, key, is_own(region.shard), own);
        std::fill(region.in_field.begin(), region.in_field.end(), 0);
        for (size_t i = 0; i < wanted.size(); ++i) {
          if (wanted[i]) to_field.emplace_back(&region, i);
        }
      }
    }
    std::vector<BlockSample> samples;
    std::vector<BlockKey> changed_keys;
    BlockUnaries unaries;
    unaries.probabilities = cv::Mat(static_cast<int>(to_field.size()), classes, CV_32F);
    if (model_.no_class) unaries.no_class.resize(to_field.size());
    samples.reserve(to_field.size());
    for (size_t r = 0; r < to_field.size(); ++r) {
      Region& region = *to_field[r].first;
      samples.push_back(region.samples[to_field[r].second]);
      region.probabilities.row(static_cast<int>(to_field[r].second))
          .copyTo(unaries.probabilities.row(static_cast<int>(r)));
      if (model_.no_class) unaries.no_class[r] = region.no_class[to_field[r].second];
      region.in_field[to_field[r].second] = 1;
      changed_keys.push_back(samples.back().key);
    }
    if (!samples.empty()) field_->Upsert(samples, unaries);
    if (full_rebuild_ || settle_due) {
      step.crf = field_->InferAll();
      step.full_inference = true;
      settle_pending_ = false;
      deferred_keys_.clear();
    } else {
      if (deferred_keys_.empty()) deferred_since_ = now;
      deferred_keys_.insert(deferred_keys_.end(), changed_keys.begin(), changed_keys.end());
      settle_pending_ = true;
      last_change_ = now;
      // More input already waiting: its update would follow at once and re-infer much of this
      // one's neighbourhood; wait for it (bounded), then infer the union once.
      if (backlog && options_.crf_coalesce_max_s > 0.0 &&
          now - deferred_since_ < std::chrono::duration<double>(options_.crf_coalesce_max_s) &&
          backlog()) {
        step.crf_deferred = true;
        step.crf_blocks = field_->size();
        ++totals_.deferred;
        full_rebuild_ = false;
        return step;  // nothing to publish: the new blocks are not inferred yet
      }
      step.crf = field_->Update(deferred_keys_);
      deferred_keys_.clear();
      // An update of every block is InferAll (CrfField::Update): the settled state already.
      if (step.crf.nodes_inferred == field_->size()) {
        step.full_inference = true;
        settle_pending_ = false;
      }
    }
    step.crf_blocks = field_->size();
    (step.full_inference ? totals_.full_runs : totals_.incremental_runs) += 1;
    totals_.messages += step.crf.messages;
    if (step.full_inference) totals_.messages_full += step.crf.messages;
    totals_.nodes_inferred += step.crf.nodes_inferred;
  }
  // Only regions whose labels can have changed are read out and compared: those with a new
  // state or an unconfirmed publication, and (rt_crf) those with a block the CRF re-inferred.
  std::set<map_types::RegionKey> relabelled;
  if (field_) {
    const int r = options_.region_size_blocks;
    for (const BlockKey& k : field_->TakeRelabelled()) {
      relabelled.insert(map_types::RegionOfBlock(k, r));
    }
  }
  const bool check_all = full_rebuild_ || step.full_inference;
  full_rebuild_ = false;
  step.to_publish = Changed(step.full_inference, check_all, relabelled, is_own);
  return step;
}

std::vector<RegionLabels> RegionLabeller::Changed(bool full_inference, bool check_all,
                                                  const std::set<map_types::RegionKey>& relabelled,
                                                  const IsOwnFn& is_own) {
  std::vector<RegionLabels> out;
  const int classes = model_.class_count();
  for (auto& [key, region] : regions_) {
    if (!is_own(region.shard)) continue;
    if (!check_all && !region.new_state && !region.publication_pending && !relabelled.count(key)) {
      continue;  // nothing of it was inferred or received since it was last checked
    }
    region.new_state = false;
    const size_t n = region.samples.size();
    totals_.blocks_read_out += n;
    RegionLabels l;
    l.region = key;
    l.shard = region.shard;
    l.map_version = region.map_version;
    l.stamp_ns = region.stamp_ns;
    l.labels.resize(n);
    l.probabilities = cv::Mat(static_cast<int>(n), classes, CV_32F);
    if (options_.method == kMethodRtCrf) {
      for (size_t i = 0; i < n; ++i) {
        l.labels[i] = field_->Label(region.samples[i].key);
        const std::vector<float> p = field_->Probabilities(region.samples[i].key);
        std::copy(p.begin(), p.end(), l.probabilities.ptr<float>(static_cast<int>(i)));
      }
    } else {
      region.probabilities.copyTo(l.probabilities);
      for (size_t i = 0; i < n; ++i) {
        const float* row = l.probabilities.ptr<float>(static_cast<int>(i));
        l.labels[i] = static_cast<uint8_t>(std::max_element(row, row + classes) - row);
      }
    }
    bool changed = !region.published || region.published_version != region.map_version ||
                   l.labels != region.published_labels;
    if (!changed && full_inference && options_.republish_probability_changes && n > 0) {
      changed = cv::norm(l.probabilities, region.published_probabilities, cv::NORM_INF) > 1e-5;
    }
    if (!changed) continue;
    region.publication_pending = true;  // until MarkPublished
    l.keys.resize(n);
    for (size_t i = 0; i < n; ++i) l.keys[i] = region.samples[i].key;
    out.push_back(std::move(l));
  }
  return out;
}

void RegionLabeller::MarkPublished(const RegionLabels& labels) {
  auto it = regions_.find(labels.region);
  if (it == regions_.end()) return;
  Region& region = it->second;
  region.published = true;
  region.publication_pending = false;
  region.published_version = labels.map_version;
  region.published_labels = labels.labels;
  labels.probabilities.copyTo(region.published_probabilities);
}

}  // namespace classifier
}  // namespace terrain
