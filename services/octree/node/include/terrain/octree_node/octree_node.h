#pragma once
// The terrain-octree node: pairs terrain/frames with terrain/camera_pose by frame_index,
// integrates tracked frames into the SemanticMap, publishes changed regions on
// terrain/block_features and terrain/voxel_columns (publish.policy: BATCHED, every N frames or
// period; or LATENCY, as soon as a frame is integrated, coalescing what queued while it was
// busy), stores terrain/block_labels in
// the voxels, keeps the ground plane current and snapshots the map. All map work happens in
// Process() / Shutdown() on the caller's thread; DDS callbacks only buffer samples.
//
// Policies (see services/octree/README.md):
//   - pairing: bounded buffers both ways (input.max_pending_frames / max_pending_poses, oldest
//     dropped and counted); a frame or pose is dropped as unpaired (and counted) when it has
//     waited input.pair_timeout_s and the other stream has since delivered a larger frame_index
//     (its partner is lost, not late: a slow stream, e.g. large frames on a loaded machine, is
//     waited for within the buffers, and at most 10 x pair_timeout_s); a pair is handled once,
//     in frame_index order among the pairs complete.
//   - only TRACKING poses integrate; other states are counted per state (frames_LOST, ...);
//     NaN / non-unit / far poses and frames of the wrong size are counted per reason.
//   - ground plane: re-estimated when the integrated-frame count (restored with a snapshot) is
//     a multiple of publish.ground_plane_every_n_frames (and after every frame while there is
//     none) - a function of the frame sequence only, so the same frames give the same map bit
//     for bit whatever the timing, also across a restart from a snapshot.
//   - restarts: frames not newer than the newest integrated one are refused
//     (input.refuse_frames_not_newer, frames_not_newer), so the durable frame history or a
//     restarted ingest never integrates a frame twice; snapshots every snapshot.every_n_frames
//     frames bound what a restart must integrate again; map versions continue above the wall
//     clock in ms << 20 so that the restarted octree's samples supersede its dead
//     predecessor's at the classifier and the grid.
//   - labels: a BlockLabelBatch answers the features of a given map_version. A block's label
//     is stored when batch.map_version >= the map_version of the features last published for
//     that block; older answers are ignored (labels_stale) because newer features of the block
//     are already out and their answer will follow. Labels for blocks that are not in the map
//     (labels_unknown_block) or not in the batch's region (labels_wrong_region) are ignored.
#include <chrono>
#include <cstdint>
#include <deque>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>

#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_sensor.h>
#include <terrain_idl/terrain_slam.h>

#include "services/octree/octree_service_options.pb.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace octree {

class OctreeNode {
 public:
  // Restores the snapshot of options.snapshot().directory when there is one (a corrupt
  // snapshot is reported and the map starts empty), then publishes the whole restored map.
  OctreeNode(transport::Bus& bus, const OctreeServiceOptions& options,
             service::ServiceStatus& status);
  ~OctreeNode();
  OctreeNode(const OctreeNode&) = delete;
  OctreeNode& operator=(const OctreeNode&) = delete;

  // Pairs, integrates, applies labels, publishes when due, snapshots when due. Call
  // periodically from one thread. Returns the frames integrated by this call.
  size_t Process();
  // Final flush (everything pending is published) and snapshot.
  void Shutdown();

  const SemanticMap& map() const { return *map_; }
  uint64_t frames_integrated() const { return frames_integrated_; }  // restored ones included
  uint64_t frames_this_run() const { return frames_this_run_; }
  uint64_t batches_published() const { return batches_published_; }
  double integrate_seconds() const { return integrate_seconds_; }        // IntegrateFrame [s]
  double ground_plane_seconds() const { return ground_plane_seconds_; }  // Algorithm 1 [s]
  double publish_seconds() const { return publish_seconds_; }  // Publish(): extract, convert, write [s]
  uint64_t publications() const { return publications_; }      // Publish() calls

 private:
  struct PendingFrame {
    msg::sensor::RgbdFrame message;
    std::chrono::steady_clock::time_point arrived;
    int64_t published_ns = 0;  // the writer's clock at write() [ns] (DDS source timestamp)
  };
  struct PendingPose {
    msg::slam::CameraPose message;
    std::chrono::steady_clock::time_point arrived;
  };

  void OnFrame(msg::sensor::RgbdFrame&& frame, int64_t published_ns);
  void OnPose(const msg::slam::CameraPose& pose);
  void OnLabels(msg::blocks::BlockLabelBatch&& batch);
  // Returns true when the frame was integrated.
  bool HandlePair(const msg::sensor::RgbdFrame& frame, const msg::slam::CameraPose& pose, int64_t published_ns);
  // Moves the map's changed column regions into columns_pending_; `published_ns` > 0 (the
  // publication time of the frame that changed them [ns]) raises their source stamps.
  void NoteChangedColumns(int64_t published_ns);
  void ApplyLabels(const msg::blocks::BlockLabelBatch& batch);
  // Whether pending changes go out now (publish.policy: LATENCY at once unless
  // publish.min_period_s holds them; BATCHED every_n_frames / period_s).
  bool PublishDue(std::chrono::steady_clock::time_point now) const;
  void Publish();
  void TakeSnapshot(const char* why);
  // The ground plane after an integrated frame: inline while there is none or with
  // publish.ground_plane_in_background off, else started on a worker thread.
  void UpdateGroundPlane();
  // Applies the background estimate if one was started: `wait` blocks until it is done, else
  // only a finished one is applied. Returns whether one was applied.
  bool ApplyBackgroundPlane(bool wait);
  // Heartbeat counters of an estimate (ground_plane_failures / ground_plane_updates).
  void CountPlaneResult(const GroundPlaneResult& g, const std::optional<Plane>& before);
  void Count(const std::string& counter, const std::string& detail);

  OctreeServiceOptions options_;
  service::ServiceStatus& status_;
  std::unique_ptr<SemanticMap> map_;

  std::mutex mutex_;  // guards the buffers below (filled by DDS callbacks)
  std::map<uint64_t, PendingFrame> frames_;
  std::map<uint64_t, PendingPose> poses_;
  // Largest frame_index received on each stream: a frame or pose is unpaired only once the
  // other stream has gone past it (each stream arrives in order from its writer).
  std::optional<uint64_t> newest_frame_index_;
  std::optional<uint64_t> newest_pose_index_;
  std::deque<msg::blocks::BlockLabelBatch> labels_;

  // Map-side state (Process thread only).
  std::unordered_map<BlockKey, uint64_t, KeyHash> published_version_;  // per block
  // Column regions to publish, and per region the publication time of the newest frame that
  // changed it [ns]: the header stamp of its VoxelColumns, so that a grid tile's stamp tells
  // how old the newest frame in it is (end-to-end latency, README "Measured").
  std::set<RegionKey> column_regions_pending_;
  std::map<RegionKey, int64_t> column_source_ns_;
  std::map<std::string, uint64_t> reason_counts_;  // for rate-limited logging
  uint64_t frames_integrated_ = 0;
  uint64_t frames_this_run_ = 0;
  uint64_t frames_since_publish_ = 0;
  uint64_t frames_at_snapshot_ = 0;  // frames_integrated_ at the last snapshot
  bool columns_pending_ = false;
  uint64_t batches_published_ = 0;
  uint64_t columns_published_ = 0;
  uint64_t sequence_ = 0;
  std::future<GroundPlaneResult> background_plane_;  // valid while an estimate runs
  double integrate_seconds_ = 0.0;     // [s]
  double ground_plane_seconds_ = 0.0;  // [s]
  double publish_seconds_ = 0.0;       // [s]
  uint64_t publications_ = 0;
  uint64_t snapshot_version_ = 0;  // map version of the last snapshot
  std::chrono::steady_clock::time_point last_publish_;
  std::chrono::steady_clock::time_point last_snapshot_;

  transport::Publisher<msg::blocks::BlockFeatureBatch> features_pub_;
  transport::Publisher<msg::blocks::VoxelColumns> columns_pub_;
  std::unique_ptr<transport::Subscriber<msg::sensor::RgbdFrame>> frames_sub_;
  std::unique_ptr<transport::Subscriber<msg::slam::CameraPose>> poses_sub_;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockLabelBatch>> labels_sub_;
};

}  // namespace octree
}  // namespace terrain
