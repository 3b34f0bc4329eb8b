#include "terrain/map_types/shard.h"
#include "terrain/classifier_node/classifier_node.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "terrain/core/logging.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/replica_watch.h"

namespace terrain {
namespace classifier_node {

namespace {

constexpr const char* kLog = "classifier";

int32_t FloorDiv(int32_t a, int32_t b) {
  const int32_t q = a / b;
  return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

void ValidateServiceOptions(const classifier::ClassifierServiceOptions& options) {
  MethodFromName(options.method());
  BaseRange(options.replica().index(), options.replica().count(), msg::blocks::SHARD_COUNT);
}

ClassifierNode::ClassifierNode(transport::Participant& participant,
                               const classifier::ClassifierServiceOptions& options,
                               classifier::TerrainModel model, service::ServiceStatus& status)
    : participant_(participant),
      options_(options),
      model_(std::move(model)),
      status_(status),
      method_(options.method()),
      classifier_(&model_.ClassifierFor(method_ == classifier::kMethodRtCrf ? classifier::kMethodRt
                                                                             : method_)),
      instance_id_(service::InstanceId(kServiceName)),
      labels_(participant, transport::topics::kBlockLabels) {
  ValidateServiceOptions(options_);
  check_.region_size_blocks = options_.region_size_blocks();
  check_.block_size = options_.block_size();
  check_.shard_count = msg::blocks::SHARD_COUNT;
  owned_ = {BaseRange(options_.replica().index(), options_.replica().count(), msg::blocks::SHARD_COUNT)};
  SetCounters();
  watch_ = std::make_unique<service::ReplicaWatch>(
      participant_, kServiceName, instance_id_, options_.replica().index(), options_.replica().count(),
      std::chrono::duration<double>(options_.replica().peer_timeout_s()));
  CreateReaders();
  log::Info(kLog) << "replica " << options_.replica().index() << " of "
                  << options_.replica().count() << ": method " << method_ << ", model '"
                  << model_.metadata.model_id << "' (" << model_.metadata.catalogue
                  << "), shards " << ToString(owned_);
}

ClassifierNode::~ClassifierNode() {
  own_reader_.reset();
  watch_.reset();
}

std::vector<ShardRange> ClassifierNode::owned() const {
  std::lock_guard<std::mutex> lock(owned_mutex_);
  return owned_;
}

size_t ClassifierNode::regions_owned() const {
  std::lock_guard<std::mutex> lock(owned_mutex_);
  size_t n = 0;
  for (const auto& [key, region] : regions_) n += Contains(owned_, region.meta.shard()) ? 1 : 0;
  return n;
}

void ClassifierNode::SetCounters() {
  const ShardRange base =
      BaseRange(options_.replica().index(), options_.replica().count(), msg::blocks::SHARD_COUNT);
  service::AnnounceReplica(status_, options_.replica().index(), options_.replica().count());
  status_.Set("shard_first", base.first);
  status_.Set("shard_last", base.last);
  status_.Set("shards_owned", ShardCount(owned_));
  status_.Set("takeovers", takeovers_);
}

bool ClassifierNode::NearOwnShards(const msg::blocks::BlockFeatureBatch& batch) const {
  const int r = options_.region_size_blocks();
  const int32_t reach = (options_.replica().halo_blocks() + r - 1) / r;
  const msg::blocks::RegionKey& k = batch.region();
  std::lock_guard<std::mutex> lock(owned_mutex_);
  if (Contains(owned_, batch.shard())) return true;
  // Shards do not depend on z: the region columns within reach decide.
  for (int32_t dx = -reach; dx <= reach; ++dx) {
    for (int32_t dy = -reach; dy <= reach; ++dy) {
      if (Contains(owned_, map_types::ShardOf({k.x() + dx, k.y() + dy, k.z()}))) {
        return true;
      }
    }
  }
  return false;
}

void ClassifierNode::OnFeatures(const msg::blocks::BlockFeatureBatch& batch) {
  if (ReadsEveryShard() && !NearOwnShards(batch)) {
    // Another replica's region with none of ours within the halo reach: not needed (and the
    // copy below is expensive). Re-read through the transient-local replay on take-over.
    status_.Add("batches_outside_halo");
    return;
  }
  std::lock_guard<std::mutex> lock(queue_mutex_);
  queue_[batch.region()] = batch;  // a newer state of a region replaces the queued one
  status_.SetQueueDepth(static_cast<uint32_t>(queue_.size()));
}

bool ClassifierNode::ReadsEveryShard() const {
  // rt_crf with a halo and more than one replica needs the regions of the other shards too
  // (those near its own); one unfiltered reader then takes the whole topic and the shard field
  // of each batch says own or halo (IsOwn). Two content-filtered readers (own shards, the
  // complement) would deliver the same samples, but Fast DDS 2.9 evaluates a content filter on
  // the reader by converting every sample to DynamicData - tens of ms for a region's batch,
  // more than classifying it - which made two replicas several times slower than one.
  return method_ == classifier::kMethodRtCrf && options_.replica().halo_blocks() > 0 &&
         options_.replica().count() > 1;
}

void ClassifierNode::CreateReaders() {
  auto callback = [this](const msg::blocks::BlockFeatureBatch& b, const transport::SampleMeta&) {
    OnFeatures(b);
  };
  if (ReadsEveryShard()) {
    // Recreated on ownership changes too: batches far from the old shards were dropped
    // (NearOwnShards), the transient-local replay delivers them (held ones are duplicates).
    auto reader = std::make_unique<transport::Subscriber<msg::blocks::BlockFeatureBatch>>(
        participant_, transport::topics::kBlockFeatures, callback);
    own_reader_ = std::move(reader);
    log::Info(kLog) << "reading every shard (no filter): own shards " << ToString(owned_)
                    << ", the others as CRF halo";
    return;
  }
  const transport::ContentFilter own = ShardFilter(owned_, msg::blocks::SHARD_COUNT);
  // New reader first (transient-local: it gets the current map of its shards), then the old
  // one goes; duplicates are recognised by map_version.
  auto own_reader = std::make_unique<transport::Subscriber<msg::blocks::BlockFeatureBatch>>(
      participant_, transport::topics::kBlockFeatures, callback, "", &own);
  own_reader_ = std::move(own_reader);
  log::Info(kLog) << "reading shards " << ToString(owned_)
                  << (own.expression.empty() ? " (no filter)" : " with filter \"" + own.expression + "\"");
}

void ClassifierNode::UpdateOwnership(std::chrono::steady_clock::time_point now) {
  const int count = options_.replica().count();
  const int me = options_.replica().index();
  if (count == 1) return;
  const std::vector<bool> alive = watch_->Alive(now);
  const std::vector<ShardRange> owned = OwnedRanges(me, count, alive, msg::blocks::SHARD_COUNT);
  std::vector<ShardRange> previous;
  {
    std::lock_guard<std::mutex> lock(owned_mutex_);
    if (owned == owned_) return;
    previous = owned_;
    owned_ = owned;
  }
  const bool wider = ShardCount(owned) > ShardCount(previous);
  if (wider) ++takeovers_;
  log::Warn(kLog) << (wider ? "taking over" : "handing back") << " shards: now "
                  << ToString(owned) << " (was " << ToString(previous) << "; dead replicas: "
                  << service::ReplicaWatch::DeadList(alive) << ")";
  SetCounters();
  CreateReaders();
  full_rebuild_ = true;
}

bool ClassifierNode::IsOwn(const Region& region) const {
  return Contains(owned_, region.meta.shard());
}

std::set<ClassifierNode::RegionIndex> ClassifierNode::OwnRegions() const {
  std::set<RegionIndex> own;
  for (const auto& [key, region] : regions_) {
    if (IsOwn(region)) own.insert({key.x(), key.y(), key.z()});
  }
  return own;
}

std::vector<uint8_t> ClassifierNode::Wanted(const Region& region,
                                            const std::set<RegionIndex>& own) const {
  if (IsOwn(region)) return std::vector<uint8_t>(region.samples.size(), 1);
  std::vector<uint8_t> wanted(region.samples.size(), 0);
  const int h = options_.replica().halo_blocks();
  if (method_ != classifier::kMethodRtCrf || h == 0 || own.empty()) return wanted;
  const int r = options_.region_size_blocks();
  // Plain integer keys only: constructing the IDL's msg::blocks::RegionKey per lookup runs
  // fastddsgen's type registration every time (tens of microseconds) and made this loop take
  // seconds per cycle.
  const auto& meta = region.meta.region();
  const int32_t reach = (h + r - 1) / r;  // regions within reach of a block of this region
  bool any = false;
  for (int32_t dx = -reach; dx <= reach && !any; ++dx)
    for (int32_t dy = -reach; dy <= reach && !any; ++dy)
      for (int32_t dz = -reach; dz <= reach && !any; ++dz)
        any = own.count({meta.x() + dx, meta.y() + dy, meta.z() + dz}) != 0;
  if (!any) return wanted;  // no own region near: no block of this region is wanted
  // A block is wanted when the box of +-h blocks around it overlaps an own region.
  for (size_t i = 0; i < region.samples.size(); ++i) {
    const classifier::BlockKey& b = region.samples[i].key;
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

void ClassifierNode::Classify(const std::vector<std::pair<Region*, size_t>>& rows) {
  if (rows.empty()) return;
  const classifier::FeatureLayout& layout = model_.metadata.layout;
  cv::Mat features(static_cast<int>(rows.size()), layout.length, CV_32F);
  for (size_t r = 0; r < rows.size(); ++r) {
    classifier::ExtractFeatures(layout, rows[r].first->samples[rows[r].second],
                                features.ptr<float>(static_cast<int>(r)));
  }
  const cv::Mat p = classifier_->PredictProbabilities(features);
  // The CRF's no-class input (model without a detector: none).
  cv::Mat no_class;
  if (method_ == classifier::kMethodRtCrf && model_.no_class) no_class = model_.no_class->PredictProbabilities(features);
  for (size_t r = 0; r < rows.size(); ++r) {
    Region& region = *rows[r].first;
    p.row(static_cast<int>(r)).copyTo(region.probabilities.row(static_cast<int>(rows[r].second)));
    if (!no_class.empty()) region.no_class[rows[r].second] = no_class.at<float>(static_cast<int>(r), 1);
    region.computed[rows[r].second] = 1;
  }
  status_.CountWork(rows.size());
  status_.Add("blocks_classified", rows.size());
}

void ClassifierNode::Publish(Region& region, const std::vector<uint8_t>& labels,
                             const cv::Mat& probabilities) {
  std::vector<classifier::BlockKey> keys(region.samples.size());
  for (size_t i = 0; i < keys.size(); ++i) keys[i] = region.samples[i].key;
  msg::blocks::BlockLabelBatch message;
  ToLabelBatch(region.meta, keys, labels, probabilities, method_, model_.metadata.catalogue,
               model_.metadata.model_id, NowNs(), sequence_++, &message);
  try {
    labels_.Write(message);
  } catch (const std::exception& e) {
    status_.ReportError(std::string("cannot publish labels: ") + e.what());
    log::Error(kLog) << "cannot publish labels of region " << ToString(region.meta.region())
                     << ": " << e.what();
    return;
  }
  region.published = true;
  region.published_version = region.meta.map_version();
  region.published_labels = labels;
  probabilities.copyTo(region.published_probabilities);
  ++published_;
  status_.Add("label_batches_published");
}

size_t ClassifierNode::PublishChanged(bool full_inference) {
  size_t count = 0;
  const int classes = model_.class_count();
  for (auto& [key, region] : regions_) {
    if (!IsOwn(region)) continue;
    const size_t n = region.samples.size();
    std::vector<uint8_t> labels(n);
    cv::Mat probabilities(static_cast<int>(n), classes, CV_32F);
    if (method_ == classifier::kMethodRtCrf) {
      for (size_t i = 0; i < n; ++i) {
        labels[i] = field_->Label(region.samples[i].key);
        const std::vector<float> p = field_->Probabilities(region.samples[i].key);
        std::copy(p.begin(), p.end(), probabilities.ptr<float>(static_cast<int>(i)));
      }
    } else {
      region.probabilities.copyTo(probabilities);
      for (size_t i = 0; i < n; ++i) {
        const float* row = probabilities.ptr<float>(static_cast<int>(i));
        labels[i] = static_cast<uint8_t>(std::max_element(row, row + classes) - row);
      }
    }
    bool changed = !region.published || region.published_version != region.meta.map_version() ||
                   labels != region.published_labels;
    if (!changed && full_inference && n > 0) {
      changed = cv::norm(probabilities, region.published_probabilities, cv::NORM_INF) > 1e-5;
    }
    if (!changed) continue;
    Publish(region, labels, probabilities);
    ++count;
  }
  return count;
}

size_t ClassifierNode::Process() {
  const auto now = std::chrono::steady_clock::now();
  UpdateOwnership(now);

  std::map<msg::blocks::RegionKey, msg::blocks::BlockFeatureBatch, RegionKeyLess> batches;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    batches.swap(queue_);
    status_.SetQueueDepth(0);
  }
  bool changed = false;
  std::vector<classifier::BlockKey> changed_keys;
  for (auto& [key, batch] : batches) {
    std::vector<classifier::BlockSample> samples;
    try {
      samples = FromMessage(batch, check_);
    } catch (const BatchError& e) {
      ++rejected_;
      status_.Add("batches_rejected");
      status_.ReportError(e.what());
      log::Error(kLog) << "refused " << e.what();
      continue;
    }
    auto it = regions_.find(key);
    if (it != regions_.end() && it->second.meta.map_version() == batch.map_version() &&
        it->second.meta.shard() == batch.shard() && it->second.samples.size() == samples.size()) {
      status_.Add("batches_duplicate");
      continue;  // the same state again (a recreated reader's transient-local replay)
    }
    if (it == regions_.end()) it = regions_.emplace(key, Region{}).first;
    Region& region = it->second;
    // Blocks that leave the field (a region that lost blocks) need a rebuild: CrfField only
    // inserts and replaces.
    {
      std::set<classifier::BlockKey, classifier::BlockKeyLess> fresh;
      for (const auto& s : samples) fresh.insert(s.key);
      for (size_t i = 0; i < region.samples.size(); ++i) {
        if (region.in_field[i] && !fresh.count(region.samples[i].key)) full_rebuild_ = true;
      }
    }
    batch.blocks().clear();
    region.meta = std::move(batch);
    region.samples = std::move(samples);
    const size_t n = region.samples.size();
    region.probabilities = cv::Mat(static_cast<int>(n), model_.class_count(), CV_32F, cv::Scalar(0));
    region.no_class.assign(n, 0.f);
    region.computed.assign(n, 0);
    region.in_field.assign(n, 0);  // re-entered below (Upsert replaces)
    changed = true;
  }
  const bool settle_due = settle_pending_ && !changed &&
                          now - last_change_ >= std::chrono::duration<double>(options_.settle_s());
  if (!changed && !full_rebuild_ && !settle_due) return 0;

  // Which blocks take part, and classify those that are new.
  std::vector<std::pair<Region*, size_t>> to_classify;
  std::vector<std::pair<Region*, size_t>> to_field;
  const std::set<RegionIndex> own = OwnRegions();
  for (auto& [key, region] : regions_) {
    const std::vector<uint8_t> wanted = Wanted(region, own);
    for (size_t i = 0; i < wanted.size(); ++i) {
      if (!wanted[i] && region.in_field[i]) full_rebuild_ = true;
      if (!wanted[i]) continue;
      if (!region.computed[i]) to_classify.emplace_back(&region, i);
      if (!region.in_field[i] || full_rebuild_) to_field.emplace_back(&region, i);
    }
  }
  try {
    Classify(to_classify);
  } catch (const std::exception& e) {
    // Batches were validated; this is a model / library failure. Keep running, drop them.
    status_.ReportError(std::string("classification failed: ") + e.what());
    log::Error(kLog) << "classification failed: " << e.what();
    return 0;
  }

  bool full_inference = false;
  if (method_ == classifier::kMethodRtCrf) {
    const int classes = model_.class_count();
    if (full_rebuild_ || !field_) {
      field_ = std::make_unique<classifier::CrfField>(classes, model_.crf, options_.classifier().crf());
      to_field.clear();
      for (auto& [key, region] : regions_) {
        const std::vector<uint8_t> wanted = Wanted(region, own);
        std::fill(region.in_field.begin(), region.in_field.end(), 0);
        for (size_t i = 0; i < wanted.size(); ++i) {
          if (wanted[i]) to_field.emplace_back(&region, i);
        }
      }
    }
    std::vector<classifier::BlockSample> samples;
    classifier::BlockUnaries unaries;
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
    classifier::InferenceStats stats;
    if (full_rebuild_ || settle_due) {
      stats = field_->InferAll();
      full_inference = true;
      settle_pending_ = false;
    } else {
      stats = field_->Update(changed_keys);
      settle_pending_ = true;
      last_change_ = now;
    }
    log::Debug(kLog) << (full_inference ? "full" : "incremental") << " CRF over "
                     << stats.nodes_inferred << " of " << field_->size() << " blocks, "
                     << stats.sweeps << " sweeps, " << stats.seconds * 1e3 << " ms";
    status_.Set("crf_blocks", field_->size());
  }
  full_rebuild_ = false;
  const size_t published = PublishChanged(full_inference);
  status_.Set("regions_held", regions_.size());
  return published;
}

}  // namespace classifier_node
}  // namespace terrain
