// terrain-pose-bridge as a separate process: frames published by this test get poses from a
// trajectory file or a live stdin stream, interpolated exactly, and untracked frames never
// get a pose.
#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include <Eigen/Geometry>

#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;

constexpr int64_t kSecond = 1000000000LL;

// Camera moving at constant velocity and turning 0.2 rad/s about its y axis (SLAM at 50 Hz).
Eigen::Isometry3d TruePose(double t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.5 * t, 0.1 * t, 1.0);
  pose.linear() = Eigen::AngleAxisd(0.2 * t, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return pose;
}

std::string TumLine(double t) {
  const Eigen::Isometry3d p = TruePose(t);
  const Eigen::Quaterniond q(p.rotation());
  char line[256];
  std::snprintf(line, sizeof(line), "%.6f %.12f %.12f %.12f %.15f %.15f %.15f %.15f\n", 100.0 + t,
                p.translation().x(), p.translation().y(), p.translation().z(), q.x(), q.y(), q.z(), q.w());
  return line;
}

class PoseBridgeNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    participant_ = std::make_unique<transport::Participant>(options);
    poses_ = std::make_unique<transport::Subscriber<msg::slam::CameraPose>>(
        *participant_, transport::topics::kCameraPose,
        [this](const msg::slam::CameraPose& pose, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(mutex_);
          received_[pose.frame_index()] = pose;
        });
    frames_ = std::make_unique<transport::Publisher<msg::sensor::RgbdFrame>>(
        *participant_, transport::topics::kFrames, "sensor_stream_reliable");
  }

  void PublishFrame(uint64_t index, double t) {
    msg::sensor::RgbdFrame frame;
    frame.header().stamp_ns(100 * kSecond + static_cast<int64_t>(std::llround(t * 1e9)));
    frame.frame_index(index);
    frame.intrinsics().width(4);
    frame.intrinsics().height(2);
    frame.depth(std::vector<uint16_t>(8, 5000));
    frame.rgb(std::vector<uint8_t>(24, 128));
    frames_->Write(frame);
  }

  bool WaitForPoses(size_t count) {
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (received_.size() >= count) return true;
      }
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }

  std::vector<std::string> Bridge(std::vector<std::string> args) {
    std::vector<std::string> argv = {testing::BinDir() + "/terrain-pose-bridge", "--domain",
                                     std::to_string(testing::TestDomain()), "--qos-profile",
                                     "sensor_stream_reliable"};
    argv.insert(argv.end(), args.begin(), args.end());
    return argv;
  }

  void ExpectPose(uint64_t index, double t) {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSERT_TRUE(received_.count(index)) << "frame " << index;
    const msg::slam::CameraPose& pose = received_[index];
    ASSERT_EQ(pose.state(), msg::slam::TRACKING) << "frame " << index;
    const Eigen::Isometry3d truth = TruePose(t);
    const auto& p = pose.camera_to_map();
    const Eigen::Quaterniond q(p.orientation().w(), p.orientation().x(), p.orientation().y(), p.orientation().z());
    EXPECT_LT((Eigen::Vector3d(p.position().x(), p.position().y(), p.position().z()) - truth.translation()).norm(), 1e-9);
    EXPECT_LT(q.angularDistance(Eigen::Quaterniond(truth.rotation())), 1e-9);
    EXPECT_EQ(pose.header().stamp_ns(), 100 * kSecond + static_cast<int64_t>(std::llround(t * 1e9)));
  }

  msg::slam::TrackingState StateOf(uint64_t index) {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_.at(index).state();
  }

  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<transport::Subscriber<msg::slam::CameraPose>> poses_;
  std::unique_ptr<transport::Publisher<msg::sensor::RgbdFrame>> frames_;
  std::mutex mutex_;
  std::map<uint64_t, msg::slam::CameraPose> received_;
};

TEST_F(PoseBridgeNodeTest, TrajectoryFileGivesInterpolatedPoseForEveryFrame) {
  const std::string path = ::testing::TempDir() + "/trajectory.txt";
  {
    std::ofstream out(path);
    out << "# timestamp tx ty tz qx qy qz qw\n";
    // Linear motion + constant rotation about one axis: interpolation (lerp + slerp) is exact.
    for (int i = 0; i <= 100; ++i) {
      if (i >= 56 && i <= 63) continue;  // a hole from 1.10 s to 1.28 s, wider than the 0.05 s gap
      out << TumLine(i * 0.02);
    }
  }
  testing::ChildProcess bridge(Bridge({"--trajectory", path}));
  ASSERT_TRUE(frames_->WaitForSubscribers(1, 20s)) << bridge.ErrorOutput();
  ASSERT_TRUE(poses_->WaitForPublishers(1, 20s));
  const std::vector<double> stamps = {0.0, 0.033, 0.5, 0.77, 1.15, 1.2, 1.9, 2.5};
  for (size_t i = 0; i < stamps.size(); ++i) PublishFrame(i, stamps[i]);
  ASSERT_TRUE(WaitForPoses(stamps.size())) << bridge.ErrorOutput();
  for (uint64_t i : {0, 1, 2, 3, 6}) ExpectPose(i, stamps[i]);
  // 1.15 s and 1.2 s fall in the hole; 2.5 s is past the end: never a stale pose.
  EXPECT_EQ(StateOf(4), msg::slam::UNASSOCIATED);
  EXPECT_EQ(StateOf(5), msg::slam::UNASSOCIATED);
  EXPECT_EQ(StateOf(7), msg::slam::UNASSOCIATED);
}

TEST_F(PoseBridgeNodeTest, LiveStdinStreamWithTrackingLossAndBadLine) {
  testing::ChildProcess bridge(Bridge({"--stdin"}));
  ASSERT_TRUE(frames_->WaitForSubscribers(1, 20s)) << bridge.ErrorOutput();
  ASSERT_TRUE(poses_->WaitForPublishers(1, 20s));
  std::string lines;
  for (int i = 0; i <= 25; ++i) lines += TumLine(i * 0.02);
  lines += "this is not a pose\n";
  lines += "LOST 100.550000\n";
  for (int i = 35; i <= 50; ++i) lines += TumLine(i * 0.02);
  // Frames first: they must wait for the stream to pass their stamps.
  PublishFrame(0, 0.25);
  PublishFrame(1, 0.55);
  PublishFrame(2, 0.95);
  std::this_thread::sleep_for(200ms);
  ASSERT_TRUE(bridge.WriteStdin(lines));
  ASSERT_TRUE(WaitForPoses(3)) << bridge.ErrorOutput();
  ExpectPose(0, 0.25);
  EXPECT_EQ(StateOf(1), msg::slam::LOST);
  ExpectPose(2, 0.95);
}

TEST_F(PoseBridgeNodeTest, BadTrajectoryFileIsClearErrorWithLine) {
  const std::string path = ::testing::TempDir() + "/bad_trajectory.txt";
  std::ofstream(path) << TumLine(0.0) << "100.1 1 2 3 0 0 0\n";
  std::string out, err;
  const int code = testing::RunCommand(Bridge({"--trajectory", path}), &out, &err, 20s);
  EXPECT_EQ(code, 1);
  EXPECT_NE(err.find(path + ":2:"), std::string::npos) << err;
}

}  // namespace
}  // namespace terrain
