// terrain-ingest and terrain-pose-bridge as separate processes on a simulator dataset: every
// frame gets a pose, equal to the dataset's ground truth; bad frames are skipped and counted.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <Eigen/Geometry>

#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

std::string Bin(const std::string& name) { return testing::BinDir() + "/" + name; }

// Renders a small campus dataset once for the whole test binary.
const std::string& Dataset() {
  static const std::string dir = [] {
    const std::string d = ::testing::TempDir() + "/ingest_pose_campus";
    fs::remove_all(d);
    std::string out, err;
    const int code = testing::RunCommand({Bin("terrain"), "sim", "--scene", "campus", "--seed", "11",
                                          "--frames", "8", "--out", d}, &out, &err, 300s);
    EXPECT_EQ(code, 0) << err;
    return d;
  }();
  return dir;
}

struct GroundTruth {
  int64_t stamp_ns;
  Eigen::Vector3d t;
  Eigen::Quaterniond q;
};

std::vector<GroundTruth> ReadGroundTruth(const std::string& path) {
  std::vector<GroundTruth> poses;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string stamp;
    double tx, ty, tz, qx, qy, qz, qw;
    s >> stamp >> tx >> ty >> tz >> qx >> qy >> qz >> qw;
    const auto dot = stamp.find('.');
    std::string frac = stamp.substr(dot + 1);
    frac.resize(9, '0');
    poses.push_back({std::stoll(stamp.substr(0, dot)) * 1000000000LL + std::stoll(frac),
                     {tx, ty, tz}, Eigen::Quaterniond(qw, qx, qy, qz).normalized()});
  }
  return poses;
}

class Poses {
 public:
  explicit Poses(transport::Participant& p)
      : sub_(p, transport::topics::kCameraPose, [this](const msg::slam::CameraPose& pose, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(mutex_);
          poses_[pose.frame_index()] = pose;
        }) {}
  bool WaitFor(size_t n, std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (size() >= n) return true;
      std::this_thread::sleep_for(20ms);
    }
    return size() >= n;
  }
  // Discovery of the bridge (its poses are transient-local, so this is a wait, not a must).
  bool WaitForBridge(std::chrono::seconds timeout) { return sub_.WaitForPublishers(1, timeout); }
  size_t size() {
    std::lock_guard<std::mutex> lock(mutex_);
    return poses_.size();
  }
  std::map<uint64_t, msg::slam::CameraPose> all() {
    std::lock_guard<std::mutex> lock(mutex_);
    return poses_;
  }

 private:
  std::mutex mutex_;
  std::map<uint64_t, msg::slam::CameraPose> poses_;
  transport::Subscriber<msg::slam::CameraPose> sub_;
};

TEST(IngestPoseTest, EveryFrameOfASimulatorDatasetGetsItsGroundTruthPose) {
  const std::string& dir = Dataset();
  const auto truth = ReadGroundTruth(dir + "/groundtruth.txt");
  ASSERT_EQ(truth.size(), 8u);
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  transport::Participant participant(options);
  Poses poses(participant);
  const std::string domain = std::to_string(testing::TestDomain());
  testing::ChildProcess bridge({Bin("terrain-pose-bridge"), "--domain", domain, "--groundtruth", dir,
                                "--qos-profile", "sensor_stream_reliable"});
  ASSERT_TRUE(poses.WaitForBridge(30s)) << bridge.ErrorOutput();
  testing::ChildProcess ingest({Bin("terrain-ingest"), "--domain", domain, "--dataset", dir, "--max-rate"});
  EXPECT_EQ(ingest.Wait(120s), 0) << ingest.ErrorOutput();
  ASSERT_TRUE(poses.WaitFor(truth.size(), 30s)) << bridge.ErrorOutput() << ingest.ErrorOutput();
  const auto received = poses.all();
  for (size_t i = 0; i < truth.size(); ++i) {
    ASSERT_TRUE(received.count(i)) << "frame " << i;
    const auto& pose = received.at(i);
    EXPECT_EQ(pose.state(), msg::slam::TRACKING) << "frame " << i;
    EXPECT_EQ(pose.header().stamp_ns(), truth[i].stamp_ns);
    const auto& p = pose.camera_to_map();
    EXPECT_LT((Eigen::Vector3d(p.position().x(), p.position().y(), p.position().z()) - truth[i].t).norm(), 1e-6);
    const Eigen::Quaterniond q(p.orientation().w(), p.orientation().x(), p.orientation().y(), p.orientation().z());
    EXPECT_LT(q.angularDistance(truth[i].q), 1e-6);
  }
  EXPECT_NE(ingest.ErrorOutput().find("published 8 frames"), std::string::npos) << ingest.ErrorOutput();
}

TEST(IngestPoseTest, BadFrameIsSkippedAndCountedNotFatal) {
  const std::string broken = ::testing::TempDir() + "/ingest_pose_broken";
  fs::remove_all(broken);
  fs::copy(Dataset(), broken, fs::copy_options::recursive);
  // Remove the colour image of the third frame.
  std::ifstream index(broken + "/rgb.txt");
  std::string line, victim;
  int n = 0;
  while (std::getline(index, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (n++ == 2) victim = line.substr(line.find(' ') + 1);
  }
  ASSERT_FALSE(victim.empty());
  fs::remove(broken + "/" + victim);
  std::string out, err;
  const int code = testing::RunCommand({Bin("terrain-ingest"), "--domain", std::to_string(testing::TestDomain()),
                                        "--dataset", broken, "--max-rate", "--min-subscribers", "0"},
                                       &out, &err, 120s);
  EXPECT_EQ(code, 0) << err;
  EXPECT_NE(err.find(victim), std::string::npos) << "the error must name the file: " << err;
  EXPECT_NE(err.find("published 7 frames"), std::string::npos) << err;
  EXPECT_NE(err.find("skipped 1"), std::string::npos) << err;
}

// Runs terrain-ingest with `args` to completion and returns what a reliable reader of
// terrain/frames received (frame index, stamp, depth pixels of each frame).
struct ReceivedFrame {
  uint64_t index;
  int64_t stamp_ns;
  size_t pixels;
};
std::vector<ReceivedFrame> IngestFrames(const std::vector<std::string>& args, std::string* log) {
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  transport::Participant participant(options);
  std::mutex mutex;
  std::vector<ReceivedFrame> received;
  transport::Subscriber<msg::sensor::RgbdFrame> frames(
      participant, transport::topics::kFrames,
      [&](const msg::sensor::RgbdFrame& f, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        received.push_back({f.frame_index(), f.header().stamp_ns(), f.depth().size()});
      },
      "sensor_stream_reliable");
  std::vector<std::string> argv = {Bin("terrain-ingest"), "--domain", std::to_string(testing::TestDomain())};
  argv.insert(argv.end(), args.begin(), args.end());
  testing::ChildProcess ingest(argv);
  EXPECT_EQ(ingest.Wait(120s), 0) << ingest.ErrorOutput();
  std::this_thread::sleep_for(200ms);
  *log = ingest.ErrorOutput();
  std::lock_guard<std::mutex> lock(mutex);
  return received;
}

TEST(IngestPoseTest, SimulatorSourcePublishesFrames) {
  std::string log;
  const auto frames = IngestFrames({"--sim", "lab", "--seed", "2", "--frames", "3", "--max-rate"}, &log);
  std::vector<uint64_t> indices;
  for (const auto& f : frames) indices.push_back(f.index);
  EXPECT_EQ(indices, (std::vector<uint64_t>{0, 1, 2})) << log;
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back().pixels, 512u * 424u);
}

TEST(IngestPoseTest, LoopRepeatsTheSourceWithIncreasingFrameIndices) {
  std::string log;
  const auto frames = IngestFrames({"--sim", "lab", "--seed", "2", "--frames", "3", "--loop", "--max-frames", "7",
                                    "--fps", "20", "--qos-profile", "sensor_stream_reliable"},
                                   &log);
  std::vector<uint64_t> indices;
  for (const auto& f : frames) indices.push_back(f.index);
  EXPECT_EQ(indices, (std::vector<uint64_t>{0, 1, 2, 3, 4, 5, 6})) << log;
  ASSERT_EQ(frames.size(), 7u);
  for (size_t i = 3; i < frames.size(); ++i) EXPECT_EQ(frames[i].stamp_ns, frames[i % 3].stamp_ns) << "frame " << i;
  EXPECT_LT(frames[0].stamp_ns, frames[1].stamp_ns);
  EXPECT_NE(log.find("publishing 7 in a loop at 20.000000 frames/s"), std::string::npos) << log;
}

TEST(IngestPoseTest, UsageAndConfigErrorsExitNonZero) {
  std::string out, err;
  EXPECT_EQ(testing::RunCommand({Bin("terrain-ingest")}, &out, &err), 2);
  EXPECT_NE(err.find("exactly one of --dataset DIR or --sim SCENE"), std::string::npos) << err;
  EXPECT_EQ(testing::RunCommand({Bin("terrain-ingest"), "--sim", "moon"}, &out, &err), 1);
  EXPECT_NE(err.find("moon"), std::string::npos) << err;
  const std::string bad = ::testing::TempDir() + "/bad_ingest.pbtxt";
  std::ofstream(bad) << "ingest { rate_factor: -1 }\n";
  EXPECT_EQ(testing::RunCommand({Bin("terrain-ingest"), "--config", bad, "--sim", "lab"}, &out, &err), 1);
  EXPECT_NE(err.find(bad + ":1:10: field 'ingest.rate_factor': -1 is below the minimum 0.001"), std::string::npos) << err;
  EXPECT_EQ(testing::RunCommand({Bin("terrain-ingest"), "--version"}, &out, &err), 0);
  EXPECT_EQ(testing::RunCommand({Bin("terrain-pose-bridge"), "--help"}, &out, &err), 0);
}

}  // namespace
}  // namespace terrain
