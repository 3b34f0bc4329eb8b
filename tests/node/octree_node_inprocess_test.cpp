// octree::OctreeNode on a transport::InProcessBus: no network, no domain, no sleeps. The test
// writes the frames and TRACKING poses of a small simulator dataset (plus a LOST frame, a frame
// whose depth has the wrong size and two TRACKING poses that are unusable), drives the node's
// Process() and Shutdown(), and checks that
//  - the block features and voxel columns it publishes are bit for bit the offline map of the
//    same frames without the rejected ones, every rejection counted by reason;
//  - a node restarted on the snapshot republishes the same map to a subscriber that joins
//    after it (transient-local).
// The multi-process test (tests/integration/octree_node_test.cpp) covers the same over Fast DDS,
// pairing time-outs, labels from a classifier and Kinect-size throughput.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "terrain/octree/semantic_map.h"
#include "terrain/octree_node/conversions.h"
#include "terrain/octree_node/octree_node.h"
#include "terrain/service/service_status.h"
#include "terrain/testing/octree_messages.h"
#include "terrain/transport/in_process_bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

namespace fs = std::filesystem;
using octree::RegionKey;

constexpr int kFrames = 16;            // TRACKING frames of the dataset that are written
constexpr uint64_t kLostIndex = 100;   // a frame whose pose is LOST
constexpr uint64_t kBadIndex = 101;    // a frame whose depth has the wrong size
constexpr uint64_t kFarIndex = 103;    // a TRACKING pose 2 km away
constexpr uint64_t kNanIndex = 104;    // a TRACKING pose with NaN
constexpr int kGroundPlaneEveryN = 4;  // as in the options below

class OctreeNodeInProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/octree_node_inprocess_test";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    options_.mutable_octree()->set_resolution(0.015);
    options_.mutable_input()->set_frames_qos_profile("sensor_stream_reliable");
    options_.mutable_publish()->set_every_n_frames(5);
    options_.mutable_publish()->set_ground_plane_every_n_frames(kGroundPlaneEveryN);
    options_.mutable_snapshot()->set_directory(dir_ + "/snapshot");
    options_.mutable_snapshot()->set_period_s(0);
    frames_ = std::make_unique<transport::Publisher<msg::sensor::RgbdFrame>>(
        bus_, transport::topics::kFrames, "sensor_stream_reliable");
    poses_ = std::make_unique<transport::Publisher<msg::slam::CameraPose>>(
        bus_, transport::topics::kCameraPose);
  }

  void Subscribe(testing::MapState* state,
                 std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>>* features,
                 std::unique_ptr<transport::Subscriber<msg::blocks::VoxelColumns>>* columns) {
    *features = std::make_unique<transport::Subscriber<msg::blocks::BlockFeatureBatch>>(
        bus_, transport::topics::kBlockFeatures,
        [state](const msg::blocks::BlockFeatureBatch& b, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(state->mutex);
          state->features[octree::FromMessage(b.region())] = b;
        });
    *columns = std::make_unique<transport::Subscriber<msg::blocks::VoxelColumns>>(
        bus_, transport::topics::kVoxelColumns,
        [state](const msg::blocks::VoxelColumns& c, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(state->mutex);
          state->columns[octree::FromMessage(c.region())] = c;
        });
  }

  // The simulator walk's first kFrames frames and poses, and their offline map with the
  // service's ground-plane schedule, region by region: what the node's map is compared with.
  struct Reference {
    std::vector<std::pair<msg::sensor::RgbdFrame, msg::slam::CameraPose>> tracked;
    std::unique_ptr<octree::SemanticMap> map;
    std::map<RegionKey, octree::RegionBlocks> blocks;
    std::map<RegionKey, octree::VoxelColumns> columns;
  };
  Reference MakeReference() const {
    static const std::string dataset =
        testing::MakeSimDataset("octree_node_inprocess_sim", 128, 106);
    Reference ref;
    ref.tracked = testing::TrackedMessages(dataset, kFrames);
    ref.map = std::make_unique<octree::SemanticMap>(options_.octree());
    for (const auto& [fm, pm] : ref.tracked)
      testing::IntegrateLikeTheService(*ref.map, fm, pm, kGroundPlaneEveryN);
    for (const RegionKey& r : ref.map->AllRegions()) {
      ref.blocks[r] = ref.map->ExtractRegion(r);
      ref.columns[r] = ref.map->ExtractColumns(r);
    }
    return ref;
  }

  // Delivers what was written, integrates until nothing is left, then the final flush.
  void RunToShutdown(octree::OctreeNode& node) {
    ASSERT_TRUE(bus_.WaitUntilIdle());
    while (node.Process() > 0) ASSERT_TRUE(bus_.WaitUntilIdle());
    node.Shutdown();
    ASSERT_TRUE(bus_.WaitUntilIdle());
  }

  transport::InProcessBus bus_;
  std::string dir_;
  octree::OctreeServiceOptions options_;
  std::unique_ptr<transport::Publisher<msg::sensor::RgbdFrame>> frames_;
  std::unique_ptr<transport::Publisher<msg::slam::CameraPose>> poses_;
};

TEST_F(OctreeNodeInProcessTest, PublishesTheOfflineMapRejectsUnusableInputAndRestores) {
  const Reference ref = MakeReference();
  const auto& tracked = ref.tracked;
  ASSERT_EQ(tracked.size(), static_cast<size_t>(kFrames));
  ASSERT_GT(ref.blocks.size(), 1u);

  testing::MapState state;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>> features;
  std::unique_ptr<transport::Subscriber<msg::blocks::VoxelColumns>> columns;
  Subscribe(&state, &features, &columns);
  service::ServiceStatus status;
  {
    octree::OctreeNode node(bus_, options_, status);
    for (int i = 0; i < kFrames; ++i) {
      const auto& [frame, pose] = tracked[static_cast<size_t>(i)];
      frames_->Write(frame);
      poses_->Write(pose);
      if (i == 5) {  // frame 3's images from a pose 0.6 m to the side, LOST
        msg::sensor::RgbdFrame lost_frame = tracked[3].first;
        lost_frame.frame_index(kLostIndex);
        msg::slam::CameraPose lost_pose = tracked[3].second;
        lost_pose.frame_index(kLostIndex);
        lost_pose.camera_to_map().position().x(lost_pose.camera_to_map().position().x() + 0.6);
        lost_pose.state(msg::slam::LOST);
        frames_->Write(lost_frame);
        poses_->Write(lost_pose);
      }
      if (i == 8) {
        msg::sensor::RgbdFrame bad = frame;
        bad.frame_index(kBadIndex);
        bad.depth().resize(bad.depth().size() - 128);
        msg::slam::CameraPose bad_depth_pose = pose;
        bad_depth_pose.frame_index(kBadIndex);
        frames_->Write(bad);
        poses_->Write(bad_depth_pose);
        for (uint64_t index : {kFarIndex, kNanIndex}) {
          msg::sensor::RgbdFrame newer = frame;
          newer.frame_index(index);
          newer.header().stamp_ns(tracked.back().first.header().stamp_ns() +
                                  (index == kFarIndex ? 1 : 2) * 1000000000LL);
          msg::slam::CameraPose bad_pose = pose;
          bad_pose.frame_index(index);
          if (index == kFarIndex) bad_pose.camera_to_map().position().x(2000.0);
          if (index == kNanIndex) bad_pose.camera_to_map().position().z(std::nan(""));
          frames_->Write(newer);
          poses_->Write(bad_pose);
        }
      }
      // Process as frames arrive, as the service's loop does.
      ASSERT_TRUE(bus_.WaitUntilIdle());
      node.Process();
    }
    RunToShutdown(node);
    EXPECT_EQ(node.frames_integrated(), static_cast<uint64_t>(kFrames));
  }
  EXPECT_EQ(testing::CompareMapState(state, ref.blocks, ref.columns), "");
  EXPECT_EQ(status.Get("frames_integrated"), static_cast<uint64_t>(kFrames));
  EXPECT_EQ(status.Get("frames_LOST"), 1u);
  EXPECT_EQ(status.Get("frames_rejected_bad_depth"), 1u);
  EXPECT_EQ(status.Get("frames_rejected_bad_pose"), 2u);

  // Restart on the snapshot: the restored map is republished; a subscriber that joins after
  // the node (transient-local) gets all of it.
  service::ServiceStatus restarted_status;
  octree::OctreeNode restarted(bus_, options_, restarted_status);
  EXPECT_EQ(restarted.frames_integrated(), static_cast<uint64_t>(kFrames));
  EXPECT_EQ(restarted.frames_this_run(), 0u);
  testing::MapState late;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>> late_features;
  std::unique_ptr<transport::Subscriber<msg::blocks::VoxelColumns>> late_columns;
  Subscribe(&late, &late_features, &late_columns);
  ASSERT_TRUE(bus_.WaitUntilIdle());
  EXPECT_EQ(testing::CompareMapState(late, ref.blocks, ref.columns), "");
}

// publish.ground_plane_in_background: the periodic estimates on a worker thread end in the
// same map, bit for bit, as inline estimates, and as the library with the estimate inline;
// the same estimates succeed and change the plane.
TEST_F(OctreeNodeInProcessTest, GroundPlaneInTheBackgroundBuildsTheMapOfTheInlineEstimate) {
  const Reference ref = MakeReference();
  const auto& tracked = ref.tracked;
  ASSERT_EQ(tracked.size(), static_cast<size_t>(kFrames));
  ASSERT_TRUE(ref.map->ground_plane().has_value());
  std::map<bool, std::pair<uint64_t, uint64_t>> counters;  // background -> (updates, failures)
  for (const bool background : {false, true}) {
    SCOPED_TRACE(background ? "in the background" : "inline");
    octree::OctreeServiceOptions options = options_;
    options.mutable_snapshot()->clear_directory();
    options.mutable_publish()->set_ground_plane_in_background(background);
    transport::InProcessBus bus;
    transport::Publisher<msg::sensor::RgbdFrame> frames(bus, transport::topics::kFrames,
                                                        "sensor_stream_reliable");
    transport::Publisher<msg::slam::CameraPose> poses(bus, transport::topics::kCameraPose);
    testing::MapState state;
    transport::Subscriber<msg::blocks::BlockFeatureBatch> features(
        bus, transport::topics::kBlockFeatures,
        [&](const msg::blocks::BlockFeatureBatch& b, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(state.mutex);
          state.features[octree::FromMessage(b.region())] = b;
        });
    transport::Subscriber<msg::blocks::VoxelColumns> columns(
        bus, transport::topics::kVoxelColumns,
        [&](const msg::blocks::VoxelColumns& c, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(state.mutex);
          state.columns[octree::FromMessage(c.region())] = c;
        });
    service::ServiceStatus status;
    octree::OctreeNode node(bus, options, status);
    for (const auto& [frame, pose] : tracked) {
      frames.Write(frame);
      poses.Write(pose);
      ASSERT_TRUE(bus.WaitUntilIdle());
      EXPECT_EQ(node.Process(), 1u);
    }
    ASSERT_TRUE(bus.WaitUntilIdle());
    node.Shutdown();
    ASSERT_TRUE(bus.WaitUntilIdle());
    EXPECT_EQ(testing::CompareMapState(state, ref.blocks, ref.columns), "");
    ASSERT_TRUE(node.map().ground_plane().has_value());
    EXPECT_EQ(node.map().ground_plane()->normal, ref.map->ground_plane()->normal);
    EXPECT_EQ(node.map().ground_plane()->offset, ref.map->ground_plane()->offset);
    EXPECT_EQ(node.map().ContentDigest(), ref.map->ContentDigest());
    counters[background] = {status.Get("ground_plane_updates"),
                            status.Get("ground_plane_failures")};
    // Frames 4, 8, 12 and 16 re-estimate; the first plane is estimated inline.
    EXPECT_EQ(status.Get("ground_plane_background_estimates"), background ? 4u : 0u);
  }
  EXPECT_EQ(counters[true], counters[false]);
  EXPECT_GE(counters[true].first, 1u);
}

// publish.policy: LATENCY (the default) publishes the regions a frame changed in the Process()
// that integrates it, stamped with the frame's publication time; min_period_s holds changes back
// (they coalesce) until it has passed; BATCHED waits for every_n_frames.
TEST_F(OctreeNodeInProcessTest, LatencyPolicyPublishesEachFrameAtOnceBatchedAndMinPeriodWait) {
  static const std::string dataset = testing::MakeSimDataset("octree_node_inprocess_sim", 128, 106);
  const auto tracked = testing::TrackedMessages(dataset, 6);
  ASSERT_EQ(tracked.size(), 6u);
  struct Seen {
    std::mutex mutex;
    size_t features = 0, columns = 0;
    int64_t newest_frame_ns = 0, newest_features_stamp = 0, newest_columns_stamp = 0;
  };
  const auto run = [&](const octree::OctreeServiceOptions& options,
                       const std::vector<size_t>& expected_publications) {
    transport::InProcessBus bus;
    transport::Publisher<msg::sensor::RgbdFrame> frames(bus, transport::topics::kFrames,
                                                        "sensor_stream_reliable");
    transport::Publisher<msg::slam::CameraPose> poses(bus, transport::topics::kCameraPose);
    Seen seen;
    transport::Subscriber<msg::sensor::RgbdFrame> frame_stamps(
        bus, transport::topics::kFrames,
        [&](const msg::sensor::RgbdFrame&, const transport::SampleMeta& meta) {
          std::lock_guard<std::mutex> lock(seen.mutex);
          seen.newest_frame_ns = std::max(seen.newest_frame_ns, meta.source_timestamp_ns);
        },
        "sensor_stream_reliable");
    transport::Subscriber<msg::blocks::BlockFeatureBatch> features(
        bus, transport::topics::kBlockFeatures,
        [&](const msg::blocks::BlockFeatureBatch& b, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(seen.mutex);
          ++seen.features;
          seen.newest_features_stamp = std::max(seen.newest_features_stamp, b.header().stamp_ns());
        });
    transport::Subscriber<msg::blocks::VoxelColumns> columns(
        bus, transport::topics::kVoxelColumns,
        [&](const msg::blocks::VoxelColumns& c, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(seen.mutex);
          ++seen.columns;
          seen.newest_columns_stamp = std::max(seen.newest_columns_stamp, c.header().stamp_ns());
        });
    service::ServiceStatus status;
    octree::OctreeNode node(bus, options, status);
    size_t features_before = 0;
    for (size_t i = 0; i < tracked.size(); ++i) {
      frames.Write(tracked[i].first);
      poses.Write(tracked[i].second);
      ASSERT_TRUE(bus.WaitUntilIdle());
      EXPECT_EQ(node.Process(), 1u) << "frame " << i;
      ASSERT_TRUE(bus.WaitUntilIdle());
      EXPECT_EQ(node.publications(), expected_publications[i]) << "after frame " << i;
      std::lock_guard<std::mutex> lock(seen.mutex);
      if (node.publications() > (i == 0 ? 0 : expected_publications[i - 1])) {
        // Published in the Process() that integrated the frame, stamped with its publication.
        EXPECT_GT(seen.features, features_before) << "frame " << i;
        EXPECT_EQ(seen.newest_features_stamp, seen.newest_frame_ns) << "frame " << i;
        EXPECT_EQ(seen.newest_columns_stamp, seen.newest_frame_ns) << "frame " << i;
      } else {
        EXPECT_EQ(seen.features, features_before) << "frame " << i << ": held back";
      }
      features_before = seen.features;
    }
    node.Shutdown();  // the final flush publishes what was held back
    ASSERT_TRUE(bus.WaitUntilIdle());
    EXPECT_GE(node.publications(), expected_publications.back());
    std::lock_guard<std::mutex> lock(seen.mutex);
    EXPECT_EQ(seen.newest_features_stamp, seen.newest_frame_ns);
    EXPECT_EQ(seen.newest_columns_stamp, seen.newest_frame_ns);
    EXPECT_GT(seen.columns, 0u);
  };
  octree::OctreeServiceOptions options = options_;
  options.mutable_snapshot()->clear_directory();
  options.mutable_publish()->set_policy(octree::OctreePublishOptions::LATENCY);
  run(options, {1, 2, 3, 4, 5, 6});  // every frame
  options.mutable_publish()->set_min_period_s(3600);
  run(options, {0, 0, 0, 0, 0, 0});  // all held back until Shutdown
  options.mutable_publish()->set_policy(octree::OctreePublishOptions::BATCHED);
  options.mutable_publish()->set_every_n_frames(3);
  options.mutable_publish()->set_period_s(3600);
  run(options, {0, 0, 1, 1, 1, 2});  // every third frame
}

}  // namespace
}  // namespace terrain
