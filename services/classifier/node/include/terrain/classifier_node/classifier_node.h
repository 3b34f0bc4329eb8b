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
//  - CRF: every change is inferred incrementally, the whole field once the input has been
//    quiet for settle_s (classifier::RegionLabeller, terrain/classifier/region_labeller.h, holds
//    the regions, the classification and the CRF; this node decodes, feeds it and publishes).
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
#include "terrain/classifier/region_labeller.h"
#include "terrain/classifier_node/conversions.h"
#include "terrain/classifier_node/sharding.h"
#include "terrain/service/replica_watch.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/bus.h"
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
  ClassifierNode(transport::Bus& bus,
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
  void OnFeatures(msg::blocks::BlockFeatureBatch&& batch);
  // A new feature reader when every writer of the features was lost (a cut link, a lease that
  // expired): see the .cpp.
  void RenewReaderAfterLoss();
  void UpdateOwnership(std::chrono::steady_clock::time_point now);
  void CreateReaders();
  bool ReadsEveryShard() const;
  // Whether a batch's region is owned or has an owned region column within the halo reach
  // (map_types::ShardOf of its neighbours; the region's own blocks may then take part).
  bool NearOwnShards(const msg::blocks::BlockFeatureBatch& batch) const;
  void SetCounters();
  bool IsOwnShard(uint32_t shard) const;  // caller holds owned_mutex_ or is the Process thread
  void Publish(const classifier::RegionLabels& labels);

  transport::Bus& bus_;
  classifier::ClassifierServiceOptions options_;
  classifier::TerrainModel model_;
  service::ServiceStatus& status_;
  std::string method_;
  BatchCheck check_;
  uint64_t instance_id_;

  // Incoming batches (guarded by queue_mutex_): the latest per region.
  std::mutex queue_mutex_;
  std::map<msg::blocks::RegionKey, msg::blocks::BlockFeatureBatch, RegionKeyLess> queue_;

  mutable std::mutex owned_mutex_;
  std::vector<ShardRange> owned_;
  // The regions, their classification and the CRF (the DDS-free state machine).
  std::unique_ptr<classifier::RegionLabeller> labeller_;
  uint64_t sequence_ = 0;
  std::atomic<uint64_t> published_{0};
  std::atomic<uint64_t> rejected_{0};
  uint64_t takeovers_ = 0;

  transport::Publisher<msg::blocks::BlockLabelBatch> labels_;
  std::unique_ptr<service::ReplicaWatch> watch_;  // peers' liveness from their heartbeats
  // The feature reader: content-filtered on the owned shards, or unfiltered when the CRF halo
  // needs the other shards too (ReadsEveryShard).
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>> own_reader_;
  // Renewals of the feature reader (own_reader_ is also replaced on ownership changes).
  uint64_t reader_renewals_ = 0;
};

}  // namespace classifier_node
}  // namespace terrain
