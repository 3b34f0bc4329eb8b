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

ClassifierNode::ClassifierNode(transport::Bus& bus,
                               const classifier::ClassifierServiceOptions& options,
                               classifier::TerrainModel model, service::ServiceStatus& status)
    : bus_(bus),
      options_(options),
      model_(std::move(model)),
      status_(status),
      method_(options.method()),
      instance_id_(service::InstanceId(kServiceName)),
      labels_(bus, transport::topics::kBlockLabels) {
  ValidateServiceOptions(options_);
  classifier::RegionLabellerOptions labelling;
  labelling.method = method_;
  labelling.region_size_blocks = options_.region_size_blocks();
  labelling.halo_blocks = options_.replica().halo_blocks();
  labelling.settle_s = options_.settle_s();
  labelling.republish_probability_changes = options_.settle_republish_probabilities();
  labelling.crf_coalesce_max_s = options_.crf_coalesce_max_s();
  labelling.crf = options_.classifier().crf();
  labeller_ = std::make_unique<classifier::RegionLabeller>(model_, labelling);
  check_.region_size_blocks = options_.region_size_blocks();
  check_.block_size = options_.block_size();
  check_.shard_count = msg::blocks::SHARD_COUNT;
  owned_ = {BaseRange(options_.replica().index(), options_.replica().count(), msg::blocks::SHARD_COUNT)};
  SetCounters();
  watch_ = std::make_unique<service::ReplicaWatch>(
      bus_, kServiceName, instance_id_, options_.replica().index(), options_.replica().count(),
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
  return labeller_->CountRegions([this](uint32_t shard) { return IsOwnShard(shard); });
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

void ClassifierNode::OnFeatures(msg::blocks::BlockFeatureBatch&& batch) {
  if (ReadsEveryShard() && !NearOwnShards(batch)) {
    // Another replica's region with none of ours within the halo reach: not needed (and
    // queueing it is not free). Re-read through the transient-local replay on take-over.
    status_.Add("batches_outside_halo");
    return;
  }
  std::lock_guard<std::mutex> lock(queue_mutex_);
  const msg::blocks::RegionKey region = batch.region();
  queue_[region] = std::move(batch);  // a newer state of a region replaces the queued one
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
  // The batch's blocks move into the queue (no copy of a region's features).
  auto callback = [this](msg::blocks::BlockFeatureBatch&& b, const transport::SampleMeta&) {
    OnFeatures(std::move(b));
  };
  if (ReadsEveryShard()) {
    // Recreated on ownership changes too: batches far from the old shards were dropped
    // (NearOwnShards), the transient-local replay delivers them (held ones are duplicates).
    auto reader = std::make_unique<transport::Subscriber<msg::blocks::BlockFeatureBatch>>(
        bus_, transport::topics::kBlockFeatures, transport::kMoveFromSample, callback);
    own_reader_ = std::move(reader);
    log::Info(kLog) << "reading every shard (no filter): own shards " << ToString(owned_)
                    << ", the others as CRF halo";
    return;
  }
  const transport::ContentFilter own = ShardFilter(owned_, msg::blocks::SHARD_COUNT);
  // New reader first (transient-local: it gets the current map of its shards), then the old
  // one goes; duplicates are recognised by map_version.
  auto own_reader = std::make_unique<transport::Subscriber<msg::blocks::BlockFeatureBatch>>(
      bus_, transport::topics::kBlockFeatures, transport::kMoveFromSample, callback, "", &own);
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
  labeller_->RequestRebuild();
}

bool ClassifierNode::IsOwnShard(uint32_t shard) const { return Contains(owned_, shard); }

void ClassifierNode::Publish(const classifier::RegionLabels& labels) {
  msg::blocks::RegionKey region;
  ToMessage(labels.region, &region);
  msg::blocks::BlockLabelBatch message;
  ToLabelBatch(region, labels.shard, labels.map_version, labels.keys, labels.labels,
               labels.probabilities, method_, model_.metadata.catalogue, model_.metadata.model_id,
               labels.stamp_ns > 0 ? labels.stamp_ns : NowNs(), sequence_++, &message);
  try {
    labels_.Write(message);
  } catch (const std::exception& e) {
    status_.ReportError(std::string("cannot publish labels: ") + e.what());
    log::Error(kLog) << "cannot publish labels of region " << map_types::ToString(labels.region)
                     << ": " << e.what();
    return;
  }
  labeller_->MarkPublished(labels);
  ++published_;
  status_.Add("label_batches_published");
}

// Every writer of the block features lost (a link cut for longer than the lease): a new reader
// (transport::Subscriber::RenewIfWritersLost says why); once the octree is back, the
// transient-local replay gives it the current state of every region, and batches already held
// are recognised as duplicates by map_version.
void ClassifierNode::RenewReaderAfterLoss() {
  if (!own_reader_->RenewIfWritersLost()) return;
  ++reader_renewals_;
  status_.Set("feature_reader_renewals", reader_renewals_);
  log::Warn(kLog) << "every writer of the block features was lost: a new reader takes the current map "
                     "again once they are back (renewal "
                  << reader_renewals_ << ")";
}

size_t ClassifierNode::Process() {
  const auto now = std::chrono::steady_clock::now();
  UpdateOwnership(now);
  RenewReaderAfterLoss();

  std::map<msg::blocks::RegionKey, msg::blocks::BlockFeatureBatch, RegionKeyLess> batches;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    batches.swap(queue_);
    status_.SetQueueDepth(0);
  }
  for (auto& [key, batch] : batches) {
    classifier::RegionBatch region;
    try {
      region.samples = FromMessage(batch, check_);
    } catch (const BatchError& e) {
      ++rejected_;
      status_.Add("batches_rejected");
      status_.ReportError(e.what());
      log::Error(kLog) << "refused " << e.what();
      continue;
    }
    region.region = FromMessage(key);
    region.shard = batch.shard();
    region.map_version = batch.map_version();
    region.stamp_ns = batch.header().stamp_ns();
    if (labeller_->Offer(std::move(region)) == classifier::RegionLabeller::OfferStatus::kDuplicate) {
      status_.Add("batches_duplicate");
    }
  }
  classifier::RegionLabeller::Step step;
  try {
    step = labeller_->Process(
        now, [this](uint32_t shard) { return IsOwnShard(shard); },
        [this] {
          std::lock_guard<std::mutex> lock(queue_mutex_);
          return !queue_.empty();
        });
  } catch (const std::exception& e) {
    // Batches were validated; this is a model / library failure. Keep running, drop them.
    status_.ReportError(std::string("classification failed: ") + e.what());
    log::Error(kLog) << "classification failed: " << e.what();
    return 0;
  }
  if (!step.ran) return 0;
  if (step.blocks_classified > 0) {
    status_.CountWork(step.blocks_classified);
    status_.Add("blocks_classified", step.blocks_classified);
  }
  if (method_ == classifier::kMethodRtCrf) {
    log::Debug(kLog) << (step.full_inference ? "full" : "incremental") << " CRF over "
                     << step.crf.nodes_inferred << " of " << step.crf_blocks << " blocks, "
                     << step.crf.sweeps << " sweeps, " << step.crf.seconds * 1e3 << " ms";
    status_.Set("crf_blocks", step.crf_blocks);
    const classifier::RegionLabeller::Totals& work = labeller_->totals();
    status_.Set("crf_runs_incremental", work.incremental_runs);
    status_.Set("crf_runs_full", work.full_runs);
    status_.Set("crf_updates_deferred", work.deferred);
    status_.Set("crf_messages", work.messages);
    status_.Set("crf_messages_full", work.messages_full);
    status_.Set("crf_nodes_inferred", work.nodes_inferred);
  }
  status_.Set("blocks_read_out", labeller_->totals().blocks_read_out);
  const uint64_t before = published_.load();
  for (const classifier::RegionLabels& labels : step.to_publish) Publish(labels);
  status_.Set("regions_held", labeller_->region_count());
  return static_cast<size_t>(published_.load() - before);
}

}  // namespace classifier_node
}  // namespace terrain
