#include "terrain/octree_node/octree_node.h"

#include <algorithm>
#include <filesystem>
#include <vector>

#include "terrain/core/logging.h"
#include "terrain/octree_node/conversions.h"

namespace terrain {
namespace octree {
namespace {

constexpr const char* kLog = "octree-node";

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string RejectionCounter(FrameStatus status) {
  return std::string("frames_rejected_") + FrameStatusName(status);
}

}  // namespace

OctreeNode::OctreeNode(transport::Bus& bus, const OctreeServiceOptions& options,
                       service::ServiceStatus& status)
    : options_(options), status_(status),
      map_(std::make_unique<SemanticMap>(options.octree())),
      last_publish_(std::chrono::steady_clock::now()), last_snapshot_(last_publish_),
      features_pub_(bus, transport::topics::kBlockFeatures),
      columns_pub_(bus, transport::topics::kVoxelColumns) {
  const std::string& dir = options_.snapshot().directory();
  // SnapshotStatePath: map_state.pb, or the map_state.pb.tmp of a save stopped between its
  // two renames (see semantic_map.h).
  if (!dir.empty() && std::filesystem::exists(SnapshotStatePath(dir))) {
    try {
      map_->RestoreSnapshot(dir);
      snapshot_version_ = map_->version();
      frames_integrated_ = map_->stats().frames_integrated;
      frames_at_snapshot_ = frames_integrated_;
      status_.Add("map_frames", frames_integrated_);
      log::Info(kLog) << "restored snapshot " << dir << ": map version " << map_->version() << ", "
                      << map_->LeafCount() << " leaves, " << map_->AllRegions().size() << " regions";
      status_.Add("snapshots_restored");
    } catch (const std::exception& e) {
      // Keep the bad files for inspection; they are never overwritten by a new snapshot.
      std::error_code ec;
      for (const char* name : {"map_state.pb", "octree.ot"}) {
        const std::filesystem::path p = std::filesystem::path(dir) / name;
        if (std::filesystem::exists(p)) std::filesystem::rename(p, p.string() + ".corrupt", ec);
      }
      status_.Add("snapshot_restore_errors");
      status_.ReportError(std::string("snapshot not restored: ") + e.what());
      log::Error(kLog) << "snapshot " << dir << " not restored (moved aside as *.corrupt), starting empty: "
                       << e.what();
    }
  }
  // Versions continue above anything this service may have published before a restart (whose
  // samples the classifier and grid still hold and would prefer to older-versioned ones): the
  // wall clock in ms, shifted by 20 bits (a million updates per ms before two runs overlap).
  const uint64_t epoch_ms = static_cast<uint64_t>(NowNs() / 1000000);
  map_->AdvanceVersion(epoch_ms << 20);
  // The restored map (all blocks dirty, all column regions changed) goes out at once.
  if (map_->DirtyBlockCount() > 0) {
    columns_pending_ = true;
    Publish();
  }
  // The frame's images move into the pending queue: deserialising is their only copy before
  // DecodeFrame converts them for the library.
  frames_sub_ = std::make_unique<transport::Subscriber<msg::sensor::RgbdFrame>>(
      bus, transport::topics::kFrames, transport::kMoveFromSample,
      [this](msg::sensor::RgbdFrame&& f, const transport::SampleMeta& meta) {
        OnFrame(std::move(f), meta.source_timestamp_ns);
      },
      options_.input().frames_qos_profile());
  poses_sub_ = std::make_unique<transport::Subscriber<msg::slam::CameraPose>>(
      bus, transport::topics::kCameraPose,
      [this](const msg::slam::CameraPose& p, const transport::SampleMeta&) { OnPose(p); });
  labels_sub_ = std::make_unique<transport::Subscriber<msg::blocks::BlockLabelBatch>>(
      bus, transport::topics::kBlockLabels,
      transport::kMoveFromSample,
      [this](msg::blocks::BlockLabelBatch&& b, const transport::SampleMeta&) { OnLabels(std::move(b)); });
}

OctreeNode::~OctreeNode() {
  // Readers first: no callback may run into a half-destroyed node.
  labels_sub_.reset();
  poses_sub_.reset();
  frames_sub_.reset();
}

void OctreeNode::Count(const std::string& counter, const std::string& detail) {
  status_.Add(counter);
  const uint64_t n = ++reason_counts_[counter];
  const uint64_t every = static_cast<uint64_t>(options_.octree().log_every_n_rejections());
  if (n <= every || n % every == 0) log::Warn(kLog) << counter << " (#" << n << "): " << detail;
}

void OctreeNode::OnFrame(msg::sensor::RgbdFrame&& frame, int64_t published_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_.Add("frames_received");
  if (!newest_frame_index_ || frame.frame_index() > *newest_frame_index_) newest_frame_index_ = frame.frame_index();
  auto [it, inserted] = frames_.try_emplace(frame.frame_index());
  if (!inserted) status_.Add("frames_duplicate");  // the newer sample replaces the older
  it->second.message = std::move(frame);
  it->second.arrived = std::chrono::steady_clock::now();
  it->second.published_ns = published_ns;
  while (frames_.size() > static_cast<size_t>(options_.input().max_pending_frames())) {
    frames_.erase(frames_.begin());
    status_.Add("frames_dropped_buffer_full");
  }
  status_.SetQueueDepth(static_cast<uint32_t>(frames_.size()));
}

void OctreeNode::OnPose(const msg::slam::CameraPose& pose) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_.Add("poses_received");
  if (!newest_pose_index_ || pose.frame_index() > *newest_pose_index_) newest_pose_index_ = pose.frame_index();
  auto& slot = poses_[pose.frame_index()];
  slot.message = pose;
  slot.arrived = std::chrono::steady_clock::now();
  while (poses_.size() > static_cast<size_t>(options_.input().max_pending_poses())) {
    poses_.erase(poses_.begin());
    status_.Add("poses_dropped_buffer_full");
  }
}

void OctreeNode::OnLabels(msg::blocks::BlockLabelBatch&& batch) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_.Add("label_batches_received");
  labels_.push_back(std::move(batch));
  constexpr size_t kMaxLabelBatches = 4096;  // a full map of regions; older ones dropped
  while (labels_.size() > kMaxLabelBatches) {
    labels_.pop_front();
    status_.Add("label_batches_dropped");
  }
}

size_t OctreeNode::Process() {
  // Every writer of the block labels lost (a cut link): a new reader, see
  // transport::Subscriber::RenewIfWritersLost.
  if (labels_sub_ && labels_sub_->RenewIfWritersLost()) {
    status_.Set("labels_reader_renewals", labels_sub_->renewals());
    log::Warn(kLog) << "every writer of the block labels was lost: a new reader takes the current labels "
                       "once they are back";
  }
  struct Pair {
    msg::sensor::RgbdFrame frame;
    msg::slam::CameraPose pose;
    int64_t published_ns;
  };
  std::vector<Pair> pairs;
  std::deque<msg::blocks::BlockLabelBatch> labels;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    const auto timeout = std::chrono::duration<double>(options_.input().pair_timeout_s());
    // A partner that has not come after kHardTimeoutFactor timeouts is lost even if the other
    // stream stopped (a pose bridge that died, the end of a dataset).
    constexpr double kHardTimeoutFactor = 10.0;
    const auto hard_timeout = timeout * kHardTimeoutFactor;
    // Whether a sample of `index` that arrived at `arrived` has lost its partner on the other
    // stream, whose largest frame_index so far is `newest_other`.
    const auto partner_lost = [&](std::chrono::steady_clock::time_point arrived, uint64_t index,
                                  const std::optional<uint64_t>& newest_other) {
      const auto waited = now - arrived;
      return (waited >= timeout && newest_other && *newest_other > index) || waited >= hard_timeout;
    };
    for (auto it = frames_.begin(); it != frames_.end();) {
      auto pose = poses_.find(it->first);
      if (pose != poses_.end()) {
        pairs.push_back(Pair{std::move(it->second.message), std::move(pose->second.message), it->second.published_ns});
        poses_.erase(pose);
        it = frames_.erase(it);
      } else if (partner_lost(it->second.arrived, it->first, newest_pose_index_)) {
        Count("frames_unpaired", "frame " + std::to_string(it->first) + " got no pose within " +
                                     std::to_string(options_.input().pair_timeout_s()) +
                                     " s of later poses (or in 10 times that)");
        it = frames_.erase(it);
      } else {
        ++it;
      }
    }
    for (auto it = poses_.begin(); it != poses_.end();) {
      if (partner_lost(it->second.arrived, it->first, newest_frame_index_)) {
        Count("poses_unpaired", "pose of frame " + std::to_string(it->first) + " got no frame within " +
                                    std::to_string(options_.input().pair_timeout_s()) +
                                    " s of later frames (or in 10 times that)");
        it = poses_.erase(it);
      } else {
        ++it;
      }
    }
    labels.swap(labels_);
    status_.SetQueueDepth(static_cast<uint32_t>(frames_.size()));
  }

  size_t integrated = 0;
  for (const Pair& pair : pairs) integrated += HandlePair(pair.frame, pair.pose, pair.published_ns) ? 1 : 0;
  ApplyBackgroundPlane(false);
  for (const auto& batch : labels) ApplyLabels(batch);

  const auto now = std::chrono::steady_clock::now();
  const bool pending = map_->DirtyBlockCount() > 0 || columns_pending_;
  if (pending && PublishDue(now)) Publish();

  const double snapshot_period = options_.snapshot().period_s();
  const uint64_t snapshot_frames = static_cast<uint64_t>(options_.snapshot().every_n_frames());
  if (!options_.snapshot().directory().empty() && map_->version() != snapshot_version_) {
    if (snapshot_frames > 0 && frames_integrated_ - frames_at_snapshot_ >= snapshot_frames) {
      TakeSnapshot("frame-count");
    } else if (snapshot_period > 0 && now - last_snapshot_ >= std::chrono::duration<double>(snapshot_period)) {
      TakeSnapshot("periodic");
    }
  }
  return integrated;
}

bool OctreeNode::PublishDue(std::chrono::steady_clock::time_point now) const {
  const OctreePublishOptions& p = options_.publish();
  const auto since = now - last_publish_;
  if (p.policy() == OctreePublishOptions::BATCHED) {
    return frames_since_publish_ >= static_cast<uint64_t>(p.every_n_frames()) ||
           since >= std::chrono::duration<double>(p.period_s());
  }
  // LATENCY: what the frames integrated by this Process() changed goes out now (the frames
  // that queued while the octree was busy are coalesced into it), unless the safety valve holds it.
  return since >= std::chrono::duration<double>(p.min_period_s());
}

void OctreeNode::NoteChangedColumns(int64_t published_ns) {
  for (const RegionKey& r : map_->TakeChangedColumnRegions()) {
    column_regions_pending_.insert(r);
    if (published_ns > 0) {
      int64_t& stamp = column_source_ns_[r];
      stamp = std::max(stamp, published_ns);
    }
  }
}

bool OctreeNode::HandlePair(const msg::sensor::RgbdFrame& message, const msg::slam::CameraPose& pose, int64_t published_ns) {
  std::string why;
  Eigen::Isometry3d camera_to_map;
  const FrameStatus pose_status = FromMessage(pose, &camera_to_map, &why);
  if (pose_status == FrameStatus::kUntracked) {
    Count(std::string("frames_") + TrackingStateName(pose.state()), why);
    return false;
  }
  if (pose_status != FrameStatus::kIntegrated) {
    Count(RejectionCounter(pose_status), why);
    return false;
  }
  // The rate cap (input.min_frame_interval_s), on the frames' stamps: before decoding, so a
  // skipped frame costs nothing but its pairing.
  const int64_t stamp_ns = message.header().stamp_ns();
  const double min_interval = options_.input().min_frame_interval_s();
  if (min_interval > 0 && map_->stats().frames_integrated > 0 &&
      static_cast<double>(stamp_ns - map_->stats().last_frame_stamp_ns) * 1e-9 < min_interval &&
      stamp_ns > map_->stats().last_frame_stamp_ns) {
    status_.Add("frames_skipped_interval");
    return false;
  }
  RgbdFrame frame;
  const FrameStatus frame_status = DecodeFrame(message, &frame, &why);
  if (frame_status != FrameStatus::kIntegrated) {
    Count(RejectionCounter(frame_status), why);
    return false;
  }
  frame.camera_to_map = camera_to_map;
  frame.tracked = true;
  const auto t0 = std::chrono::steady_clock::now();
  if (options_.input().refuse_frames_not_newer() && map_->stats().frames_integrated > 0 &&
      frame.stamp_ns <= map_->stats().last_frame_stamp_ns) {
    Count("frames_not_newer", "frame " + std::to_string(message.frame_index()) + " (stamp " +
                                  std::to_string(frame.stamp_ns) + " ns) is not newer than the map's newest (" +
                                  std::to_string(map_->stats().last_frame_stamp_ns) + " ns)");
    return false;
  }
  const FrameStatus result = map_->IntegrateFrame(frame);  // logs its own rejections
  integrate_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (result != FrameStatus::kIntegrated) {
    status_.Add(RejectionCounter(result));
    return false;
  }
  ++frames_integrated_;
  ++frames_this_run_;
  ++frames_since_publish_;
  columns_pending_ = true;
  status_.Add("frames_integrated");
  status_.Add("map_frames");  // restored ones included (set at start)
  // Free space by projection: voxels seen through and made free, frames that cleared nothing.
  status_.Set("voxels_freed", map_->stats().voxels_freed);
  status_.Set("frames_clearing_skipped", map_->stats().frames_clearing_skipped);
  status_.CountWork();
  // On the integrated-frame count (restored with a snapshot), so that a restarted octree
  // re-estimates at the same frames as one that never stopped.
  if (!map_->ground_plane() ||
      frames_integrated_ % static_cast<uint64_t>(options_.publish().ground_plane_every_n_frames()) == 0) {
    UpdateGroundPlane();
  }
  NoteChangedColumns(published_ns);
  return true;
}

void OctreeNode::UpdateGroundPlane() {
  ApplyBackgroundPlane(true);  // an earlier estimate first: planes are applied in order (it times itself)
  const auto t0 = std::chrono::steady_clock::now();
  const auto before = map_->ground_plane();
  if (!before || !options_.publish().ground_plane_in_background()) {
    CountPlaneResult(map_->EstimateGroundPlane(), before);
  } else {
    // The points now, on this thread (the next frame changes the map); Algorithm 1 beside it.
    std::vector<Eigen::Vector3d> points = map_->OccupiedVoxelCentres();
    status_.Add("ground_plane_background_estimates");
    background_plane_ = std::async(std::launch::async, [points = std::move(points), o = options_.octree().ground_plane()] {
      return octree::EstimateGroundPlane(points, o);
    });
  }
  ground_plane_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool OctreeNode::ApplyBackgroundPlane(bool wait) {
  if (!background_plane_.valid()) return false;
  if (!wait && background_plane_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return false;
  const auto t0 = std::chrono::steady_clock::now();
  const auto before = map_->ground_plane();
  const GroundPlaneResult g = background_plane_.get();
  map_->ApplyGroundPlaneEstimate(g);
  CountPlaneResult(g, before);
  ground_plane_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

void OctreeNode::CountPlaneResult(const GroundPlaneResult& g, const std::optional<Plane>& before) {
  if (!g.ok) {
    status_.Add("ground_plane_failures");
  } else if (!before || map_->ground_plane()->offset != before->offset ||
             map_->ground_plane()->normal != before->normal) {
    status_.Add("ground_plane_updates");  // every block is dirty now: all regions go out
  }
}

void OctreeNode::ApplyLabels(const msg::blocks::BlockLabelBatch& batch) {
  const RegionKey region = FromMessage(batch.region());
  size_t applied = 0;
  for (const msg::blocks::BlockLabel& label : batch.labels()) {
    const BlockKey key = FromMessage(label.key());
    if (map_->RegionOf(key) != region) {
      Count("labels_wrong_region", "block (" + std::to_string(key.x) + ", " + std::to_string(key.y) + ", " +
                                       std::to_string(key.z) + ") is not in the batch's region");
      continue;
    }
    auto published = published_version_.find(key);
    if (published == published_version_.end()) {
      Count("labels_unknown_block", "block (" + std::to_string(key.x) + ", " + std::to_string(key.y) + ", " +
                                        std::to_string(key.z) + ") has no published features");
      continue;
    }
    if (batch.map_version() < published->second) {
      status_.Add("labels_stale");  // newer features are out; their answer will follow
      continue;
    }
    if (map_->SetBlockLabel(key, label.label()) == 0) {
      Count("labels_unknown_block", "block (" + std::to_string(key.x) + ", " + std::to_string(key.y) + ", " +
                                        std::to_string(key.z) + ") has no occupied voxels");
      continue;
    }
    ++applied;
  }
  if (applied > 0) {
    status_.Add("labels_applied", applied);
    columns_pending_ = true;
    NoteChangedColumns(0);  // the regions keep the stamp of their newest frame
  }
}

void OctreeNode::Publish() {
  const auto t0 = std::chrono::steady_clock::now();
  ++publications_;
  const int64_t stamp = NowNs();
  NoteChangedColumns(0);  // the regions changed since the last frame (e.g. a restored snapshot)
  for (const RegionBlocks& region : map_->ExtractChangedRegions()) {
    msg::blocks::BlockFeatureBatch message;
    // Stamped like the region's voxel columns: the publication time of the newest frame that
    // changed the region (the latency trace; now for a region no frame changed this run).
    const auto source = column_source_ns_.find(region.region);
    ToMessage(region, source != column_source_ns_.end() ? source->second : stamp, sequence_++, &message);
    try {
      features_pub_.Write(message);
      ++batches_published_;
      status_.Add("feature_batches_published");
      for (const BlockFeatures& b : region.blocks) published_version_[b.key] = region.map_version;
    } catch (const std::exception& e) {
      status_.ReportError(e.what());
      log::Error(kLog) << "block features of region (" << region.region.x << ", " << region.region.y << ", "
                       << region.region.z << ") not published: " << e.what();
    }
  }
  NoteChangedColumns(0);  // what extracting the features changed (a first ground plane)
  const std::vector<RegionKey> column_regions(column_regions_pending_.begin(), column_regions_pending_.end());
  std::vector<VoxelColumns> columns = map_->ExtractColumns(column_regions);
  for (size_t i = 0; i < column_regions.size(); ++i) {
    const RegionKey& r = column_regions[i];
    msg::blocks::VoxelColumns message;
    const auto source = column_source_ns_.find(r);
    ToMessage(columns[i], source != column_source_ns_.end() ? source->second : stamp, sequence_++, &message);
    try {
      columns_pub_.Write(message);
      ++columns_published_;
      status_.Add("voxel_columns_published");
    } catch (const std::exception& e) {
      status_.ReportError(e.what());
      log::Error(kLog) << "voxel columns of region (" << r.x << ", " << r.y << ", " << r.z
                       << ") not published: " << e.what();
    }
  }
  column_regions_pending_.clear();
  columns_pending_ = false;
  frames_since_publish_ = 0;
  last_publish_ = std::chrono::steady_clock::now();
  publish_seconds_ += std::chrono::duration<double>(last_publish_ - t0).count();
  status_.Set("publications", publications_);
  status_.Set("publish_ms_total", static_cast<uint64_t>(publish_seconds_ * 1e3));
}

void OctreeNode::TakeSnapshot(const char* why) {
  const std::string& dir = options_.snapshot().directory();
  last_snapshot_ = std::chrono::steady_clock::now();
  // A restarted octree must not miss a plane that one which never stopped applies.
  ApplyBackgroundPlane(true);
  try {
    std::filesystem::create_directories(dir);
    const auto t0 = std::chrono::steady_clock::now();
    map_->SaveSnapshot(dir);
    snapshot_version_ = map_->version();
    frames_at_snapshot_ = frames_integrated_;
    status_.Add("snapshots_written");
    log::Info(kLog) << why << " snapshot " << dir << " (map version " << map_->version() << ") in "
                    << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s";
  } catch (const std::exception& e) {
    status_.Add("snapshot_errors");
    status_.ReportError(std::string("snapshot failed: ") + e.what());
    log::Error(kLog) << "snapshot " << dir << " failed: " << e.what();
  }
}

void OctreeNode::Shutdown() {
  // Frames already paired are integrated; whatever is pending goes out; then the snapshot.
  frames_since_publish_ = 0;
  Process();
  ApplyBackgroundPlane(true);
  if (map_->DirtyBlockCount() > 0 || columns_pending_) Publish();
  if (!options_.snapshot().directory().empty() && map_->version() != snapshot_version_) TakeSnapshot("shutdown");
  features_pub_.WaitForAcknowledgments(std::chrono::seconds(2));
  columns_pub_.WaitForAcknowledgments(std::chrono::seconds(2));
}

}  // namespace octree
}  // namespace terrain
