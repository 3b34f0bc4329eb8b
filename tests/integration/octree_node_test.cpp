// terrain-octree as a separate process over real DDS (domain 60): this test publishes the
// frames and TRACKING poses of a small simulator dataset (plus a LOST frame, a frame with a
// wrong-size depth image and a pose without a frame) with reliable QoS, and checks that the
// block features and voxel columns the service publishes are bit for bit what the library
// computes offline from the same frames without the rejected ones, that the rejections are
// counted in the heartbeat, and that a restarted service restores its snapshot and republishes
// the same map to an existing and to a late-joining subscriber (transient-local).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <Eigen/Geometry>

#include "terrain/map_types/shard.h"
#include "terrain/dataset/reader.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/ingest/conversions.h"
#include "terrain/octree_node/conversions.h"
#include "terrain/testing/octree_messages.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using octree::RegionKey;

constexpr int kFrames = 16;            // TRACKING frames of the dataset that are published
constexpr uint64_t kLostIndex = 100;   // a frame whose pose is LOST
constexpr uint64_t kBadIndex = 101;    // a frame whose depth has the wrong size
constexpr uint64_t kOrphanIndex = 102; // a pose without a frame
constexpr uint64_t kFarIndex = 103;    // a TRACKING pose 2 km away
constexpr uint64_t kNanIndex = 104;    // a TRACKING pose with NaN
constexpr int kGroundPlaneEveryN = 4;  // as in the service config below

const std::string& SimDataset() {
  static const std::string dir = testing::MakeSimDataset("octree_node_sim", 128, 106);
  return dir;
}

using testing::MapState;
using testing::TrackedMessages;

std::string Compare(MapState& state, const std::map<RegionKey, octree::RegionBlocks>& ref_blocks,
                    const std::map<RegionKey, octree::VoxelColumns>& ref_columns) {
  return testing::CompareMapState(state, ref_blocks, ref_columns);
}

void IntegrateLikeTheService(octree::SemanticMap& map, const msg::sensor::RgbdFrame& fm,
                             const msg::slam::CameraPose& pm) {
  testing::IntegrateLikeTheService(map, fm, pm, kGroundPlaneEveryN);
}

class OctreeNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    participant_ = std::make_unique<transport::Participant>(options);
    Subscribe(&state_, &features_sub_, &columns_sub_);
    heartbeats_ = std::make_unique<transport::Subscriber<msg::system::Heartbeat>>(
        *participant_, transport::topics::kHeartbeat, [this](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
          if (h.service() != "terrain-octree") return;
          std::lock_guard<std::mutex> lock(heartbeat_mutex_);
          heartbeat_ = h;
        });
    frames_ = std::make_unique<transport::Publisher<msg::sensor::RgbdFrame>>(*participant_, transport::topics::kFrames,
                                                                       "sensor_stream_reliable");
    poses_ = std::make_unique<transport::Publisher<msg::slam::CameraPose>>(*participant_, transport::topics::kCameraPose);

    dir_ = ::testing::TempDir() + "/octree_node_test";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    config_ = dir_ + "/octree.pbtxt";
    std::ofstream(config_) << "logging { level: \"info\" progress_period_s: 0 }\n"
                           << "octree { resolution: 0.015 }\n"
                           << "input { frames_qos_profile: \"sensor_stream_reliable\" pair_timeout_s: 4.0 }\n"
                           << "publish { every_n_frames: 5 period_s: 0.3 ground_plane_every_n_frames: "
                           << kGroundPlaneEveryN << " }\n"
                           << "snapshot { directory: \"" << dir_ << "/snapshot\" period_s: 0 }\n";
    options_.set_resolution(0.015);
  }

  void Subscribe(MapState* state, std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>>* features,
                 std::unique_ptr<transport::Subscriber<msg::blocks::VoxelColumns>>* columns) {
    *features = std::make_unique<transport::Subscriber<msg::blocks::BlockFeatureBatch>>(
        *participant_, transport::topics::kBlockFeatures,
        [state](const msg::blocks::BlockFeatureBatch& b, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(state->mutex);
          state->features[octree::FromMessage(b.region())] = b;
        });
    *columns = std::make_unique<transport::Subscriber<msg::blocks::VoxelColumns>>(
        *participant_, transport::topics::kVoxelColumns,
        [state](const msg::blocks::VoxelColumns& c, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(state->mutex);
          state->columns[octree::FromMessage(c.region())] = c;
        });
  }

  std::vector<std::string> Service() const {
    return {testing::BinDir() + "/terrain-octree", "--config", config_, "--domain", std::to_string(testing::TestDomain())};
  }

  // The reference the service's map must equal: every region of the offline map.
  void SetReference(octree::SemanticMap& reference) {
    for (const RegionKey& r : reference.AllRegions()) {
      ref_blocks_[r] = reference.ExtractRegion(r);
      ref_columns_[r] = reference.ExtractColumns(r);
    }
  }

  // Starts to write once the service's readers and its feature writer are matched.
  void WaitUntilMatched(testing::ChildProcess& service) {
    ASSERT_TRUE(frames_->WaitForSubscribers(1, 20s)) << service.ErrorOutput();
    ASSERT_TRUE(poses_->WaitForSubscribers(1, 20s)) << service.ErrorOutput();
    ASSERT_TRUE(features_sub_->WaitForPublishers(1, 20s));
  }

  // Waits until `state` equals the reference; returns the last difference otherwise.
  std::string WaitForMap(MapState& state, std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::string diff;
    while (std::chrono::steady_clock::now() < deadline) {
      diff = Compare(state, ref_blocks_, ref_columns_);
      if (diff.empty()) return diff;
      std::this_thread::sleep_for(50ms);
    }
    return diff;
  }

  std::optional<uint64_t> Counter(const std::string& name) {
    std::lock_guard<std::mutex> lock(heartbeat_mutex_);
    if (!heartbeat_) return std::nullopt;
    for (const auto& c : heartbeat_->counters()) {
      if (c.name() == name) return c.value();
    }
    return std::nullopt;
  }

  bool WaitForCounter(const std::string& name, uint64_t value, std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (Counter(name) == value) return true;
      std::this_thread::sleep_for(50ms);
    }
    return false;
  }

  std::unique_ptr<transport::Participant> participant_;
  MapState state_;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>> features_sub_;
  std::unique_ptr<transport::Subscriber<msg::blocks::VoxelColumns>> columns_sub_;
  std::unique_ptr<transport::Subscriber<msg::system::Heartbeat>> heartbeats_;
  std::mutex heartbeat_mutex_;
  std::optional<msg::system::Heartbeat> heartbeat_;
  std::unique_ptr<transport::Publisher<msg::sensor::RgbdFrame>> frames_;
  std::unique_ptr<transport::Publisher<msg::slam::CameraPose>> poses_;
  std::string dir_;
  std::string config_;
  octree::OctreeOptions options_;
  std::map<RegionKey, octree::RegionBlocks> ref_blocks_;
  std::map<RegionKey, octree::VoxelColumns> ref_columns_;
};

TEST_F(OctreeNodeTest, PublishesTheOfflineMapRejectsUntrackedAndRestoresAfterRestart) {
  // The samples to publish, and the reference map built from the same messages.
  const auto tracked = TrackedMessages(SimDataset(), kFrames);
  ASSERT_EQ(tracked.size(), static_cast<size_t>(kFrames));
  octree::SemanticMap reference(options_);
  octree::SemanticMap with_lost(options_);  // what a map that integrated the LOST frame would be
  const auto integrate = IntegrateLikeTheService;
  // The LOST frame: frame 3's images seen from a pose 0.6 m to the side.
  msg::sensor::RgbdFrame lost_frame = tracked[3].first;
  lost_frame.frame_index(kLostIndex);
  msg::slam::CameraPose lost_pose = tracked[3].second;
  lost_pose.frame_index(kLostIndex);
  lost_pose.camera_to_map().position().x(lost_pose.camera_to_map().position().x() + 0.6);
  lost_pose.state(msg::slam::LOST);
  for (int i = 0; i < kFrames; ++i) {
    integrate(reference, tracked[static_cast<size_t>(i)].first, tracked[static_cast<size_t>(i)].second);
    integrate(with_lost, tracked[static_cast<size_t>(i)].first, tracked[static_cast<size_t>(i)].second);
    if (i == 5) integrate(with_lost, lost_frame, lost_pose);
  }
  for (const RegionKey& r : reference.AllRegions()) {
    ref_blocks_[r] = reference.ExtractRegion(r);
    ref_columns_[r] = reference.ExtractColumns(r);
  }
  ASSERT_GT(ref_blocks_.size(), 1u);
  size_t ref_block_count = 0;
  for (const auto& kv : ref_blocks_) ref_block_count += kv.second.blocks.size();
  // The LOST frame would have changed the map (so equality below proves it was not integrated).
  {
    MapState lost_state;
    for (const RegionKey& r : with_lost.AllRegions()) {
      lost_state.features[r];
      octree::ToMessage(with_lost.ExtractRegion(r), 0, 0, &lost_state.features[r]);
      octree::ToMessage(with_lost.ExtractColumns(r), 0, 0, &lost_state.columns[r]);
    }
    ASSERT_FALSE(Compare(lost_state, ref_blocks_, ref_columns_).empty());
  }

  auto service = std::make_unique<testing::ChildProcess>(Service());
  ASSERT_TRUE(frames_->WaitForSubscribers(1, 20s)) << service->ErrorOutput();
  ASSERT_TRUE(poses_->WaitForSubscribers(1, 20s)) << service->ErrorOutput();
  ASSERT_TRUE(features_sub_->WaitForPublishers(1, 20s));

  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kFrames; ++i) {
    frames_->Write(tracked[static_cast<size_t>(i)].first);
    poses_->Write(tracked[static_cast<size_t>(i)].second);
    if (i == 5) {
      frames_->Write(lost_frame);
      poses_->Write(lost_pose);
    }
    if (i == 8) {
      msg::sensor::RgbdFrame bad = tracked[8].first;
      bad.frame_index(kBadIndex);
      bad.depth().resize(bad.depth().size() - 128);
      msg::slam::CameraPose pose = tracked[8].second;
      pose.frame_index(kBadIndex);
      frames_->Write(bad);
      poses_->Write(pose);
      msg::slam::CameraPose orphan = tracked[8].second;
      orphan.frame_index(kOrphanIndex);
      poses_->Write(orphan);
      // TRACKING poses that are unusable: 2 km from the origin (beyond max_pose_distance) and NaN.
      for (uint64_t index : {kFarIndex, kNanIndex}) {
        msg::sensor::RgbdFrame frame = tracked[8].first;
        frame.frame_index(index);
        // Newer than every frame, so that the pose is what refuses it (not frames_not_newer).
        frame.header().stamp_ns(tracked.back().first.header().stamp_ns() + (index == kFarIndex ? 1 : 2) * 1000000000LL);
        msg::slam::CameraPose bad_pose = tracked[8].second;
        bad_pose.frame_index(index);
        if (index == kFarIndex) bad_pose.camera_to_map().position().x(2000.0);
        if (index == kNanIndex) bad_pose.camera_to_map().position().z(std::nan(""));
        frames_->Write(frame);
        poses_->Write(bad_pose);
      }
    }
  }
  const std::string diff = WaitForMap(state_, 60s);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(diff, "") << service->ErrorOutput();
  std::cout << "[ figures ] " << kFrames << " frames (128x106) through terrain-octree to the complete map in " << seconds
            << " s (" << kFrames / seconds << " frames/s incl. the " << "0.3 s publish throttle); "
            << ref_blocks_.size() << " regions, " << ref_block_count << " blocks equal bit for bit\n";

  // Rejections are counted per reason in the heartbeat.
  EXPECT_TRUE(WaitForCounter("frames_integrated", kFrames, 10s));
  EXPECT_TRUE(WaitForCounter("frames_LOST", 1, 10s));
  EXPECT_TRUE(WaitForCounter("frames_rejected_bad_depth", 1, 10s));
  EXPECT_TRUE(WaitForCounter("poses_unpaired", 1, 10s));
  EXPECT_TRUE(WaitForCounter("frames_rejected_bad_pose", 2, 10s));

  // Labels back from a "classifier": region A answered at its current map_version (stored, its
  // voxel columns republished with the labels), region B answered at an older version (stale,
  // ignored), a block that is not in the map and a block outside the batch's region (ignored).
  RegionKey region_a{}, region_b{};
  uint64_t version_a = 0, version_b = 0;
  {
    std::lock_guard<std::mutex> lock(state_.mutex);
    auto it = state_.features.begin();
    for (; it != state_.features.end() && it->second.blocks().size() < 5; ++it) {}
    ASSERT_NE(it, state_.features.end());
    region_a = it->first;
    version_a = it->second.map_version();
    for (++it; it != state_.features.end() && it->second.blocks().empty(); ++it) {}
    ASSERT_NE(it, state_.features.end());
    region_b = it->first;
    version_b = it->second.map_version();
  }
  // A block key of region A without features (a region is 8 blocks a side).
  std::optional<octree::BlockKey> missing;
  for (int i = 0; i < 8 * 8 * 8 && !missing; ++i) {
    const octree::BlockKey k{region_a.x * 8 + i % 8, region_a.y * 8 + (i / 8) % 8, region_a.z * 8 + i / 64};
    bool present = false;
    for (const auto& b : ref_blocks_[region_a].blocks) present |= b.key == k;
    if (!present) missing = k;
  }
  ASSERT_TRUE(missing.has_value());
  auto make_batch = [](const RegionKey& r, uint64_t version, const std::vector<octree::BlockKey>& keys, uint8_t label) {
    msg::blocks::BlockLabelBatch batch;
    octree::ToMessage(r, &batch.region());
    batch.shard(map_types::ShardOf(r));
    batch.map_version(version);
    batch.method(msg::blocks::RANDOM_TREES);
    batch.catalogue("outdoor");
    batch.model_id("test");
    for (const auto& k : keys) {
      msg::blocks::BlockLabel l;
      octree::ToMessage(k, &l.key());
      l.label(label);
      l.probabilities(std::vector<float>(8, 0.125f));
      batch.labels().push_back(l);
    }
    return batch;
  };
  std::vector<octree::BlockKey> keys_a, keys_b;
  for (const auto& b : ref_blocks_[region_a].blocks) keys_a.push_back(b.key);
  for (const auto& b : ref_blocks_[region_b].blocks) keys_b.push_back(b.key);
  std::vector<octree::BlockKey> labelled_a = keys_a;
  keys_a.push_back(*missing);
  keys_a.push_back(keys_b.front());  // not in region A
  transport::Publisher<msg::blocks::BlockLabelBatch> labels(*participant_, transport::topics::kBlockLabels);
  ASSERT_TRUE(labels.WaitForSubscribers(1, 20s));
  labels.Write(make_batch(region_a, version_a, keys_a, 3));
  labels.Write(make_batch(region_b, version_b - 1, keys_b, 5));
  for (const auto& k : labelled_a) ASSERT_GT(reference.SetBlockLabel(k, 3), 0u);
  ref_columns_[region_a] = reference.ExtractColumns(region_a);
  size_t labelled_voxels = 0;
  for (uint8_t l : ref_columns_[region_a].labels) labelled_voxels += l == 3;
  ASSERT_EQ(labelled_voxels, ref_columns_[region_a].labels.size());
  EXPECT_EQ(WaitForMap(state_, 30s), "") << service->ErrorOutput();
  EXPECT_TRUE(WaitForCounter("labels_applied", labelled_a.size(), 10s));
  EXPECT_TRUE(WaitForCounter("labels_stale", keys_b.size(), 10s));
  EXPECT_TRUE(WaitForCounter("labels_unknown_block", 1, 10s));
  EXPECT_TRUE(WaitForCounter("labels_wrong_region", 1, 10s));
  {
    std::lock_guard<std::mutex> lock(state_.mutex);
    EXPECT_EQ(state_.columns[region_b].labels(), std::vector<uint8_t>(state_.columns[region_b].labels().size(), 255));
  }

  // Restart: SIGTERM flushes and snapshots; the new process restores and republishes it all
  // (labels included; the label batches it gets again from this test's writer are stale now).
  service->Signal(SIGTERM);
  ASSERT_EQ(service->Wait(30s), 0) << service->ErrorOutput();
  const std::string log = service->ErrorOutput() + service->Output();
  const auto stopped = log.find("stopped:");
  if (stopped != std::string::npos) std::cout << "[ figures ] service: " << log.substr(stopped, log.find('\n', stopped) - stopped) << "\n";
  ASSERT_TRUE(fs::exists(dir_ + "/snapshot/map_state.pb"));
  ASSERT_TRUE(fs::exists(dir_ + "/snapshot/octree.ot"));
  uint64_t newest_before_restart = 0;
  {
    std::lock_guard<std::mutex> lock(state_.mutex);
    for (const auto& kv : state_.features) newest_before_restart = std::max(newest_before_restart, kv.second.map_version());
    state_.features.clear();
    state_.columns.clear();
  }
  service = std::make_unique<testing::ChildProcess>(Service());
  EXPECT_EQ(WaitForMap(state_, 60s), "") << service->ErrorOutput();
  {
    // Every republished batch carries one map version, above every version published before
    // the restart: readers holding the old samples take the new ones.
    std::lock_guard<std::mutex> lock(state_.mutex);
    ASSERT_FALSE(state_.features.empty());
    const uint64_t restored = state_.features.begin()->second.map_version();
    EXPECT_GT(restored, newest_before_restart);
    for (const auto& kv : state_.features) EXPECT_EQ(kv.second.map_version(), restored);
  }
  // A subscriber that joins now gets the whole map from the writer's history.
  MapState late;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>> late_features;
  std::unique_ptr<transport::Subscriber<msg::blocks::VoxelColumns>> late_columns;
  Subscribe(&late, &late_features, &late_columns);
  EXPECT_EQ(WaitForMap(late, 30s), "") << service->ErrorOutput();
  late_features.reset();
  late_columns.reset();
  service->Signal(SIGTERM);
  EXPECT_EQ(service->Wait(30s), 0) << service->ErrorOutput();
}

// A snapshot that does not read is reported and moved aside (never overwritten); the service
// starts with an empty map and keeps running.
TEST_F(OctreeNodeTest, CorruptSnapshotIsKeptAsideAndServiceStartsEmpty) {
  fs::create_directories(dir_ + "/snapshot");
  std::ofstream(dir_ + "/snapshot/map_state.pb") << "this is not a map state";
  std::ofstream(dir_ + "/snapshot/octree.ot") << "# Octomap OcTree file\nid SemanticOcTree\nsize 7\n";
  testing::ChildProcess service(Service());
  EXPECT_TRUE(WaitForCounter("snapshot_restore_errors", 1, 20s)) << service.ErrorOutput();
  EXPECT_TRUE(fs::exists(dir_ + "/snapshot/map_state.pb.corrupt"));
  EXPECT_TRUE(fs::exists(dir_ + "/snapshot/octree.ot.corrupt"));
  EXPECT_TRUE(service.Running());
  service.Signal(SIGTERM);
  EXPECT_EQ(service.Wait(30s), 0) << service.ErrorOutput();
  EXPECT_NE(service.ErrorOutput().find("not restored"), std::string::npos) << service.ErrorOutput();
}

// Pairing waits for a late stream and drops only what the other stream has gone past: a pose
// whose frame comes 5 s later (pair_timeout_s 4 s; 1 MB frames on a loaded machine arrive
// seconds after their poses) is integrated, while a frame whose pose never comes is dropped once
// a later pose has arrived.
TEST_F(OctreeNodeTest, PairingWaitsForALateStreamAndDropsOnlyWhatTheOtherStreamPassed) {
  const auto tracked = TrackedMessages(SimDataset(), 3);
  ASSERT_EQ(tracked.size(), 3u);
  testing::ChildProcess service(Service());
  ASSERT_TRUE(frames_->WaitForSubscribers(1, 20s)) << service.ErrorOutput();
  ASSERT_TRUE(poses_->WaitForSubscribers(1, 20s)) << service.ErrorOutput();

  poses_->Write(tracked[0].second);
  std::this_thread::sleep_for(5s);  // longer than pair_timeout_s, no later frame meanwhile
  frames_->Write(tracked[0].first);
  EXPECT_TRUE(WaitForCounter("frames_integrated", 1, 20s)) << service.ErrorOutput();

  frames_->Write(tracked[1].first);  // its pose is lost
  frames_->Write(tracked[2].first);
  poses_->Write(tracked[2].second);
  EXPECT_TRUE(WaitForCounter("frames_integrated", 2, 20s)) << service.ErrorOutput();
  EXPECT_TRUE(WaitForCounter("frames_unpaired", 1, 20s)) << service.ErrorOutput();
  EXPECT_EQ(Counter("poses_unpaired").value_or(0), 0u);
}

// input.min_frame_interval_s: frames closer than the interval (by stamp) to the last
// integrated one are skipped and counted, and the map equals the offline map of the kept
// frames alone, bit for bit (the rule is on stamps, so a replay keeps the same frames).
TEST_F(OctreeNodeTest, RateCapSkipsFramesByStampAndBuildsTheMapOfTheKeptFrames) {
  const auto tracked = TrackedMessages(SimDataset(), 10);
  ASSERT_EQ(tracked.size(), 10u);
  const int64_t spacing = tracked[1].first.header().stamp_ns() - tracked[0].first.header().stamp_ns();
  ASSERT_GT(spacing, 0);
  for (size_t i = 1; i < tracked.size(); ++i) {
    ASSERT_NEAR(static_cast<double>(tracked[i].first.header().stamp_ns() - tracked[i - 1].first.header().stamp_ns()),
                static_cast<double>(spacing), 1e3)
        << "the dataset's frames are not evenly spaced";
  }
  // 2.5 frame spacings: frames 0, 3, 6, 9 are kept, the other six skipped.
  const double interval_s = 2.5 * static_cast<double>(spacing) * 1e-9;
  std::ofstream(config_) << "logging { level: \"info\" progress_period_s: 0 }\n"
                         << "octree { resolution: 0.015 }\n"
                         << "input { frames_qos_profile: \"sensor_stream_reliable\" pair_timeout_s: 4.0 "
                         << "min_frame_interval_s: " << interval_s << " }\n"
                         << "publish { every_n_frames: 5 period_s: 0.3 ground_plane_every_n_frames: "
                         << kGroundPlaneEveryN << " }\n";
  octree::SemanticMap reference(options_);
  for (size_t i = 0; i < tracked.size(); i += 3) IntegrateLikeTheService(reference, tracked[i].first, tracked[i].second);
  SetReference(reference);
  testing::ChildProcess service(Service());
  ASSERT_NO_FATAL_FAILURE(WaitUntilMatched(service));
  for (const auto& [fm, pm] : tracked) {
    frames_->Write(fm);
    poses_->Write(pm);
  }
  EXPECT_EQ(WaitForMap(state_, 60s), "") << service.ErrorOutput();
  EXPECT_TRUE(WaitForCounter("frames_integrated", 4, 10s)) << service.ErrorOutput();
  EXPECT_TRUE(WaitForCounter("frames_skipped_interval", 6, 10s)) << service.ErrorOutput();
}

// Throughput at the Kinect v2 frame size (512 x 424 = 217k pixels, ~1.1 MB per frame on the
// wire): frames published back to back; the complete map must still equal the offline one.
TEST_F(OctreeNodeTest, KinectSizeFramesThroughTheService) {
  const auto tracked = TrackedMessages(testing::MakeSimDataset("octree_node_sim_kinect", 512, 424), 20);
  ASSERT_EQ(tracked.size(), 20u);
  octree::SemanticMap reference(options_);
  for (const auto& [fm, pm] : tracked) IntegrateLikeTheService(reference, fm, pm);
  SetReference(reference);
  testing::ChildProcess service(Service());
  ASSERT_NO_FATAL_FAILURE(WaitUntilMatched(service));
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& [fm, pm] : tracked) {
    frames_->Write(fm);
    poses_->Write(pm);
  }
  const double written = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(WaitForMap(state_, 60s), "") << service.ErrorOutput();
  const double complete = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(WaitForCounter("frames_integrated", 20, 10s)) << service.ErrorOutput();
  service.Signal(SIGTERM);
  ASSERT_EQ(service.Wait(30s), 0) << service.ErrorOutput();
  const std::string log = service.ErrorOutput() + service.Output();
  const auto stopped = log.find("stopped:");
  std::cout << "[ figures ] 20 Kinect-size frames (512x424): written in " << written << " s, complete map equal to the "
            << "offline one after " << complete << " s (" << 20 / complete
            << " frames/s end to end, publish throttle included); " << ref_blocks_.size() << " regions\n";
  if (stopped != std::string::npos) {
    std::cout << "[ figures ] service: " << log.substr(stopped, log.find('\n', stopped) - stopped) << "\n";
  }
}

}  // namespace
}  // namespace terrain
