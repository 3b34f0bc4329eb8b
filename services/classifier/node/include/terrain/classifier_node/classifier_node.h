#pragma once
// The terrain-classifier node: block features in (terrain/block_features), block labels out
// (terrain/block_labels), one replica of N (see sharding.h and services/classifier/README.md).
//
//  - Own regions: the shards this replica owns (their batches' shard field); their blocks are
//    classified (RT / SVM) and their labels published, one BlockLabelBatch per region,
//    answering the feature batch's map_version. svm / rt (and one replica) read them through a
//    content filter on the shards.
//  - Halo (rt_crf with N > 1): the reader is unfiltered (the halo needs the other shards, and
//    Fast DDS's reader-side filter evaluation is expensive, see ReadsEveryShard); of the other
//    shards' regions only the blocks within replica.halo_blocks (per axis) of an own region
//    are classified and enter the CRF, read-only: labels at shard borders see the same
//    neighbours as with one replica. Shards are spatial (map_types::ShardOf), so that is the border
//    of the replica's area, not most of the map.
//  - CRF: every change is inferred incrementally (CrfField::Update over crf.update_hops);
//    once the input has been quiet for settle_s the whole field is inferred from scratch
//    (CrfField::InferAll, as the offline ClassifyMap) and changed regions are republished, so
//    the settled labels do not depend on arrival order.
//  - Take-over: peers' heartbeats (terrain/heartbeat, counters replica_index / replica_count)
//    are watched; a peer silent for replica.peer_timeout_s (or STOPPING) is dead and its
//    shards go to the next live replica (OwnedRanges), which recreates its reader with the
//    wider filter - transient-local QoS delivers the current map of the new shards (an
//    unfiltered reader already holds them).
// Bad batches (BatchError) are refused whole, logged, counted ("batches_rejected") and
// reported in the heartbeat; the region keeps its previous state.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_system.h>

#include "services/classifier/classifier_service_options.pb.h"
#include "terrain/classifier/crf.h"
#include "terrain/classifier/model.h"
#include "terrain/classifier_node/conversions.h"
#include "terrain/classifier_node/sharding.h"
#include "terrain/service/replica_watch.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace classifier_node {

constexpr const char* kServiceName = "terrain-classifier";

// Checks the service options beyond their ranges (method name, replica index < count);
// throws std::invalid_argument with the reason.
void ValidateServiceOptions(const classifier::ClassifierServiceOptions& options);

class ClassifierNode {
 public:
  // `model` must fit options.classifier() (layout, catalogue): load it with
  // classifier::LoadModel(dir, layout, catalogue). Sets the replica counters of `status`.
  ClassifierNode(transport::Participant& participant,
                 const classifier::ClassifierServiceOptions& options,
                 classifier::TerrainModel model, service::ServiceStatus& status);
  ~ClassifierNode();
  ClassifierNode(const ClassifierNode&) = delete;
  ClassifierNode& operator=(const ClassifierNode&) = delete;

  // Watches the peers, takes the queued batches, classifies, infers and publishes; call
  // periodically from one thread. Returns the label batches published.
  size_t Process();

  std::vector<ShardRange> owned() const;
  uint64_t published() const { return published_.load(); }
  uint64_t rejected() const { return rejected_.load(); }
  size_t regions_owned() const;

 private:
  struct Region {
    msg::blocks::BlockFeatureBatch meta;                // the accepted batch without its blocks
    std::vector<classifier::BlockSample> samples;  // sorted by key
    cv::Mat probabilities;                         // samples x classes, classifier output
    std::vector<float> no_class;                   // per sample: P(no known class), rt_crf with a detector
    std::vector<uint8_t> computed;                 // per sample: probabilities row valid
    std::vector<uint8_t> in_field;                 // per sample: in the CRF field
    bool published = false;
    uint64_t published_version = 0;
    std::vector<uint8_t> published_labels;
    cv::Mat published_probabilities;
  };

  void OnFeatures(const msg::blocks::BlockFeatureBatch& batch);
  void UpdateOwnership(std::chrono::steady_clock::time_point now);
  void CreateReaders();
  bool ReadsEveryShard() const;
  // Whether a batch's region is owned or has an owned region column within the halo reach
  // (map_types::ShardOf of its neighbours; the region's own blocks may then take part).
  bool NearOwnShards(const msg::blocks::BlockFeatureBatch& batch) const;
  void SetCounters();
  bool IsOwn(const Region& region) const;
  // Region coordinates (x, y, z) as plain integers.
  using RegionIndex = std::array<int32_t, 3>;
  // The held regions this replica owns.
  std::set<RegionIndex> OwnRegions() const;
  // Which samples of a region take part (own: all; halo: near one of the `own` regions).
  std::vector<uint8_t> Wanted(const Region& region, const std::set<RegionIndex>& own) const;
  void Classify(const std::vector<std::pair<Region*, size_t>>& rows);
  size_t PublishChanged(bool full_inference);
  void Publish(Region& region, const std::vector<uint8_t>& labels, const cv::Mat& probabilities);

  transport::Participant& participant_;
  classifier::ClassifierServiceOptions options_;
  classifier::TerrainModel model_;
  service::ServiceStatus& status_;
  std::string method_;
  const classifier::Classifier* classifier_;
  BatchCheck check_;
  uint64_t instance_id_;

  // Incoming batches (guarded by queue_mutex_): the latest per region.
  std::mutex queue_mutex_;
  std::map<msg::blocks::RegionKey, msg::blocks::BlockFeatureBatch, RegionKeyLess> queue_;

  mutable std::mutex owned_mutex_;
  std::vector<ShardRange> owned_;
  std::map<msg::blocks::RegionKey, Region, RegionKeyLess> regions_;
  std::unique_ptr<classifier::CrfField> field_;
  bool full_rebuild_ = true;
  bool settle_pending_ = false;
  std::chrono::steady_clock::time_point last_change_;
  uint64_t sequence_ = 0;
  std::atomic<uint64_t> published_{0};
  std::atomic<uint64_t> rejected_{0};
  uint64_t takeovers_ = 0;

  transport::Publisher<msg::blocks::BlockLabelBatch> labels_;
  std::unique_ptr<service::ReplicaWatch> watch_;  // peers' liveness from their heartbeats
  // The feature reader: content-filtered on the owned shards, or unfiltered when the CRF halo
  // needs the other shards too (ReadsEveryShard).
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>> own_reader_;
};

}  // namespace classifier_node
}  // namespace terrain
