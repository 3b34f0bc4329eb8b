#pragma once
// Test harness for runs of the mapping pipeline as separate processes over DDS
// (pipeline_replay_test, fault_injection_test): the services' heartbeat counters, the
// octree / classifier / grid stages with their snapshot directories, "settled" detection and
// the content digests of the final map (`terrain digest`).
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"
#include "terrain_idl/terrain_system.h"

namespace terrain {
namespace pipeline_harness {

inline std::string Bin(const std::string& name) { return testing::BinDir() + "/" + name; }
inline std::string Config(const std::string& name) {
  return testing::SourceDir() + "/deploy/config/" + name + ".pbtxt";
}
inline std::string Domain() { return std::to_string(testing::TestDomain()); }

// Runs a tool to completion; a non-zero exit fails the test with its stderr.
inline void RunTool(const std::vector<std::string>& argv) {
  std::string out, err;
  ASSERT_EQ(testing::RunCommand(argv, &out, &err, std::chrono::seconds(300)), 0)
      << argv[0] << " " << argv[1] << ":\n" << err;
}

// A fresh DIR with a small campus walk (DIR/dataset, `frames` frames, 6 m x 6 m, seed 5) and a
// small model trained on its own offline map (DIR/model; the labels' quality does not matter
// to these tests, only that every run computes the same ones).
inline void MakeDatasetAndModel(const std::string& dir, int frames) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  RunTool({Bin("terrain"), "sim", "--scene", "campus", "--seed", "5", "--size-x", "6", "--size-y", "6", "--frames",
           std::to_string(frames), "--out", dir + "/dataset"});
  RunTool({Bin("terrain"), "map", "--dataset", dir + "/dataset", "--out", dir + "/training_map"});
  RunTool({Bin("terrain"), "train", "--maps", dir + "/training_map", "--out", dir + "/model", "--trees", "20", "--seed",
           "3", "--progress-period", "0"});
}

// The latest heartbeat counters of every service on the domain (by service name; with
// several instances of one service, the last heartbeat wins).
class Counters {
 public:
  explicit Counters(transport::Participant& participant)
      : sub_(participant, transport::topics::kHeartbeat,
             [this](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
               std::lock_guard<std::mutex> lock(mutex_);
               auto& c = latest_[h.service()];
               c.clear();
               for (const auto& counter : h.counters()) c[counter.name()] = counter.value();
             }) {}
  uint64_t Get(const std::string& service, const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto s = latest_.find(service);
    if (s == latest_.end()) return 0;
    auto c = s->second.find(name);
    return c == s->second.end() ? 0 : c->second;
  }
  void Clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    latest_.clear();
  }

 private:
  std::mutex mutex_;
  std::map<std::string, std::map<std::string, uint64_t>> latest_;
  transport::Subscriber<msg::system::Heartbeat> sub_;
};

// The mapping stages of one run (octree, classifier, grid), each writing its snapshot into
// DIR/octree and DIR/grid on exit. A stage can be killed and started again with the same
// command line (its snapshot directory is kept).
class Stages {
 public:
  // `frames_profile`: QoS profile of the octree's frame reader; `octree_extra`: more octree
  // arguments; `octree_config`: its option file (empty: deploy/config/octree.pbtxt);
  // `grid_extra`: more terrain-grid arguments.
  Stages(const std::string& dir, const std::string& model, const std::string& frames_profile,
         std::vector<std::string> octree_extra = {}, const std::string& octree_config = "",
         std::vector<std::string> grid_extra = {})
      : dir_(dir) {
    std::filesystem::create_directories(dir);
    argv_["octree"] = {Bin("terrain-octree"), "--domain", Domain(), "--config",
                       octree_config.empty() ? Config("octree") : octree_config,
                       "--qos-profile", frames_profile, "--snapshot-dir", dir + "/octree"};
    argv_["octree"].insert(argv_["octree"].end(), octree_extra.begin(), octree_extra.end());
    argv_["classifier"] = {Bin("terrain-classifier"), "--domain", Domain(), "--config", Config("classifier"),
                           "--model", model};
    argv_["grid"] = {Bin("terrain-grid"), "--domain", Domain(), "--config", Config("grid"), "--snapshot",
                     dir + "/grid"};
    argv_["grid"].insert(argv_["grid"].end(), grid_extra.begin(), grid_extra.end());
    for (const char* name : {"octree", "classifier", "grid"}) Start(name);
  }
  void Start(const std::string& name) {
    processes_[name] = std::make_unique<testing::ChildProcess>(argv_.at(name));
  }
  testing::ChildProcess& process(const std::string& name) { return *processes_.at(name); }
  // Ready: classifier model loaded, grid listening, octree running.
  bool WaitReady() {
    return WaitReady("classifier") && WaitReady("grid") && WaitReady("octree");
  }
  bool WaitReady(const std::string& name) {
    if (name == "classifier") return process(name).WaitForOutput("ready", std::chrono::seconds(60));
    if (name == "grid") return process(name).WaitForOutput("terrain-grid ready", std::chrono::seconds(60));
    return process(name).Running();
  }
  // Waits until the octree's map holds `frames` frames (heartbeat counter map_frames, restored
  // snapshots included) and labels, columns and tiles have stopped changing for `quiet`.
  ::testing::AssertionResult WaitSettled(Counters& counters, uint64_t frames, std::chrono::seconds quiet) {
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + std::chrono::seconds(240);
    while (counters.Get("terrain-octree", "map_frames") < frames) {
      if (Clock::now() > deadline) {
        return ::testing::AssertionFailure() << "the octree's map holds " << counters.Get("terrain-octree", "map_frames")
                                             << " of " << frames << " frames\n" << process("octree").ErrorOutput();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    auto snapshot = [&] {
      return std::vector<uint64_t>{counters.Get("terrain-octree", "feature_batches_published"),
                                   counters.Get("terrain-octree", "voxel_columns_published"),
                                   counters.Get("terrain-octree", "labels_applied"),
                                   counters.Get("terrain-classifier", "label_batches_published"),
                                   counters.Get("terrain-grid", "tiles_published")};
    };
    std::vector<uint64_t> last = snapshot();
    auto since = Clock::now();
    while (Clock::now() - since < quiet) {
      if (Clock::now() > deadline) return ::testing::AssertionFailure() << "the map never settled";
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      const std::vector<uint64_t> now = snapshot();
      if (now != last) {
        last = now;
        since = Clock::now();
      }
    }
    return ::testing::AssertionSuccess();
  }
  // SIGTERM: the services write their snapshots and exit 0.
  void Stop() {
    for (auto& [name, p] : processes_) p->Signal(SIGTERM);
    for (auto& [name, p] : processes_) EXPECT_EQ(p->Wait(std::chrono::seconds(60)), 0) << name << ":\n" << p->ErrorOutput();
  }
  // `terrain digest` of the snapshots written by Stop().
  nlohmann::json Digest() const {
    std::string out, err;
    EXPECT_EQ(testing::RunCommand({Bin("terrain"), "digest", "--octree", dir_ + "/octree", "--grid",
                                   dir_ + "/grid/grid_snapshot.pb", "--json"},
                                  &out, &err),
              0)
        << err;
    return nlohmann::json::parse(out, nullptr, false);
  }
  std::string Errors() {
    std::string all;
    for (auto& [name, p] : processes_) all += "--- " + name + ":\n" + p->ErrorOutput();
    return all;
  }

 private:
  std::string dir_;
  std::map<std::string, std::vector<std::string>> argv_;
  std::map<std::string, std::unique_ptr<testing::ChildProcess>> processes_;
};

// Test fixture with a participant on the test's domain and the services' heartbeat counters.
class PipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    participant_ = std::make_unique<transport::Participant>(options);
    counters_ = std::make_unique<Counters>(*participant_);
  }

  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<Counters> counters_;
};

}  // namespace pipeline_harness
}  // namespace terrain
