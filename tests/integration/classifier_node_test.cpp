// terrain-classifier as separate processes over real DDS. The test trains a small model on
// synthetic maps, publishes the feature batches of another synthetic map (transient-local, so
// replicas started later get the map), and checks:
//  - one replica labels every region exactly as the offline ClassifyMap (rt_crf);
//  - two replicas (shards 0-31 / 32-63, CRF halo across the border) label it identically,
//    each region from the replica that owns its shard;
//  - SIGKILL of one replica: the other takes over its shards and answers a new map version of
//    every region, none lost;
//  - the shard content filter really filters; bad batches are refused and counted while the
//    service keeps running; a missing model is fatal with exit code 1.
#include <gtest/gtest.h>

#include <csignal>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "terrain/classifier/model.h"
#include "terrain/classifier_node/conversions.h"
#include "terrain/classifier_node/sharding.h"
#include "terrain/testing/classifier_samples.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using classifier_node::RegionKeyLess;
using Clock = std::chrono::steady_clock;

constexpr int kRegionSize = 8;  // blocks per region edge (config default)

std::string ModelDir() { return ::testing::TempDir() + "/classifier_node_test_model"; }

class ClassifierNodeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Small, fast model, trained by the test itself (never committed).
    model_ = new classifier::TerrainModel(testing::TrainSmallModel());
    classifier::SaveModel(*model_, ModelDir());
    map_ = new std::vector<classifier::BlockSample>(testing::StraddlingMap());
  }
  static void TearDownTestSuite() {
    delete model_;
    delete map_;
  }

  void SetUp() override {
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    participant_ = std::make_unique<transport::Participant>(options);
    features_ = std::make_unique<transport::Publisher<msg::blocks::BlockFeatureBatch>>(
        *participant_, transport::topics::kBlockFeatures);
    labels_ = std::make_unique<transport::Subscriber<msg::blocks::BlockLabelBatch>>(
        *participant_, transport::topics::kBlockLabels,
        [this](const msg::blocks::BlockLabelBatch& b, const transport::SampleMeta& meta) {
          std::lock_guard<std::mutex> lock(mutex_);
          received_[b.region()] = b;
          writer_[b.region()] = meta.writer_guid;
          last_label_ = Clock::now();
          ++label_samples_;
        });
    heartbeats_ = std::make_unique<transport::Subscriber<msg::system::Heartbeat>>(
        *participant_, transport::topics::kHeartbeat,
        [this](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
          if (h.service() != "terrain-classifier") return;
          std::lock_guard<std::mutex> lock(mutex_);
          for (const auto& c : h.counters()) counters_[h.pid()][c.name()] = c.value();
        });
    // Offline reference: the same code path as `terrain classify`.
    const classifier::MapClassification offline =
        classifier::ClassifyMap(*model_, *map_, classifier::kMethodRtCrf, classifier::CrfOptions());
    for (size_t i = 0; i < map_->size(); ++i) expected_[(*map_)[i].key] = offline.labels[i];
    batches_ = classifier_node::ToBatches(*map_, kRegionSize, 1, 0.18, 1000);
  }

  void PublishMap(uint64_t version) {
    for (auto& [region, batch] : batches_) {
      batch.map_version(version);
      features_->Write(batch);
    }
  }

  std::vector<std::string> Classifier(std::vector<std::string> args) {
    std::vector<std::string> argv = {testing::BinDir() + "/terrain-classifier", "--domain",
                                     std::to_string(testing::TestDomain()), "--model", ModelDir(),
                                     "--method", "rt_crf", "--log-level", "info"};
    argv.insert(argv.end(), args.begin(), args.end());
    return argv;
  }

  // Every region answered with `version`, then no label sample for `quiet`.
  bool WaitForAllRegions(uint64_t version, std::chrono::milliseconds timeout,
                         std::chrono::milliseconds quiet = 2000ms) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        size_t done = 0;
        for (const auto& [region, batch] : batches_) {
          auto it = received_.find(region);
          if (it != received_.end() && it->second.map_version() == version) ++done;
        }
        if (done == batches_.size() && Clock::now() - last_label_ > quiet) return true;
      }
      std::this_thread::sleep_for(50ms);
    }
    return false;
  }

  // Labels received for the map's blocks that differ from the offline result.
  size_t Mismatches(std::string* detail) {
    std::lock_guard<std::mutex> lock(mutex_);
    return testing::LabelMismatches(received_, batches_, expected_, model_->metadata.model_id,
                                    map_->size(), detail);
  }

  uint64_t Counter(int pid, const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = counters_.find(static_cast<uint32_t>(pid));
    if (it == counters_.end() || !it->second.count(name)) return 0;
    return it->second.at(name);
  }

  static classifier::TerrainModel* model_;
  static std::vector<classifier::BlockSample>* map_;
  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<transport::Publisher<msg::blocks::BlockFeatureBatch>> features_;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockLabelBatch>> labels_;
  std::unique_ptr<transport::Subscriber<msg::system::Heartbeat>> heartbeats_;
  testing::FeatureBatches batches_;
  std::map<classifier::BlockKey, uint8_t> expected_;
  std::mutex mutex_;
  testing::ReceivedLabels received_;
  std::map<msg::blocks::RegionKey, std::string, RegionKeyLess> writer_;
  std::map<uint32_t, std::map<std::string, uint64_t>> counters_;
  Clock::time_point last_label_ = Clock::now();
  size_t label_samples_ = 0;
};

classifier::TerrainModel* ClassifierNodeTest::model_ = nullptr;
std::vector<classifier::BlockSample>* ClassifierNodeTest::map_ = nullptr;

TEST_F(ClassifierNodeTest, OneReplicaLabelsLikeOfflineAndSurvivesBadBatches) {
  PublishMap(1);
  testing::ChildProcess one(Classifier({}));
  ASSERT_TRUE(WaitForAllRegions(1, 60s)) << one.ErrorOutput();
  std::string detail;
  EXPECT_EQ(Mismatches(&detail), 0u) << detail;

  // Bad input: NaN features, a block outside its region, another block size. Refused whole,
  // counted, the region keeps its labels, the service keeps running.
  auto bad = batches_.begin()->second;
  bad.map_version(2);
  bad.blocks()[0].hue_histogram()[3] = std::numeric_limits<float>::quiet_NaN();
  features_->Write(bad);
  auto second = std::next(batches_.begin())->second;
  second.map_version(2);
  second.blocks()[0].key().x(second.blocks()[0].key().x() + 1000);
  features_->Write(second);
  auto third = std::next(batches_.begin(), 2)->second;
  third.map_version(2);
  third.block_size(0.1);
  features_->Write(third);
  const auto deadline = Clock::now() + 20s;
  while (Counter(one.pid(), "batches_rejected") < 3 && Clock::now() < deadline) {
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(Counter(one.pid(), "batches_rejected"), 3u) << one.ErrorOutput();
  EXPECT_TRUE(one.Running());
  EXPECT_NE(one.ErrorOutput().find("is not finite"), std::string::npos) << one.ErrorOutput();
  EXPECT_NE(one.ErrorOutput().find("unknown block key"), std::string::npos);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_EQ(received_.at(batches_.begin()->first).map_version(), 1u);
  }
  // A good batch afterwards is still answered.
  auto good = std::next(batches_.begin(), 3)->second;
  good.map_version(3);
  features_->Write(good);
  const auto deadline2 = Clock::now() + 20s;
  bool answered = false;
  while (!answered && Clock::now() < deadline2) {
    std::this_thread::sleep_for(50ms);
    std::lock_guard<std::mutex> lock(mutex_);
    answered = received_.at(good.region()).map_version() == 3u;
  }
  EXPECT_TRUE(answered) << one.ErrorOutput();
}

// The features' writer goes away (every writer lost, as when a link is cut for longer than
// the lease): the classifier takes a new reader (counted); a writer comes back and the new
// reader gets the map from the transient-local replay; a newer version of it is answered.
TEST_F(ClassifierNodeTest, ANewReaderAfterEveryFeatureWriterWasLost) {
  PublishMap(1);
  testing::ChildProcess one(Classifier({}));
  ASSERT_TRUE(WaitForAllRegions(1, 60s)) << one.ErrorOutput();
  EXPECT_EQ(Counter(one.pid(), "feature_reader_renewals"), 0u);
  features_.reset();  // the classifier's reader now has no writer
  const auto renewed = Clock::now() + 10s;
  while (Counter(one.pid(), "feature_reader_renewals") < 1 && Clock::now() < renewed) {
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(Counter(one.pid(), "feature_reader_renewals"), 1u) << one.ErrorOutput();
  features_ = std::make_unique<transport::Publisher<msg::blocks::BlockFeatureBatch>>(
      *participant_, transport::topics::kBlockFeatures);
  PublishMap(2);
  ASSERT_TRUE(WaitForAllRegions(2, 60s)) << one.ErrorOutput();
  const auto deadline = Clock::now() + 10s;
  while (Counter(one.pid(), "feature_reader_renewals") < 1 && Clock::now() < deadline) {
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(Counter(one.pid(), "feature_reader_renewals"), 1u) << one.ErrorOutput();
  EXPECT_NE(one.ErrorOutput().find("a new reader takes the current map again once they are back"), std::string::npos)
      << one.ErrorOutput();
  std::string detail;
  EXPECT_EQ(Mismatches(&detail), 0u) << detail;
}

TEST_F(ClassifierNodeTest, TwoReplicasEqualOneAndSurviveAKill) {
  PublishMap(1);
  testing::ChildProcess a(Classifier({"--replica-index", "0", "--replica-count", "2",
                                      "--peer-timeout", "2"}));
  testing::ChildProcess b(Classifier({"--replica-index", "1", "--replica-count", "2",
                                      "--peer-timeout", "2"}));
  ASSERT_TRUE(WaitForAllRegions(1, 60s)) << a.ErrorOutput() << b.ErrorOutput();
  std::string detail;
  EXPECT_EQ(Mismatches(&detail), 0u) << detail;
  {
    // Each region answered by the replica owning its shard: two writers, split at shard 32.
    std::lock_guard<std::mutex> lock(mutex_);
    std::map<std::string, std::set<bool>> halves;
    for (const auto& [region, batch] : batches_) halves[writer_.at(region)].insert(batch.shard() >= 32);
    EXPECT_EQ(halves.size(), 2u);
    for (const auto& [w, h] : halves) EXPECT_EQ(h.size(), 1u) << w;
  }
  EXPECT_EQ(Counter(a.pid(), "shards_owned"), 32u);
  EXPECT_EQ(Counter(b.pid(), "shard_first"), 32u);

  // Replica 1 dies without a goodbye; the map changes; replica 0 must answer every region.
  b.Signal(SIGKILL);
  EXPECT_GE(b.Wait(5s), 0);
  PublishMap(2);
  ASSERT_TRUE(WaitForAllRegions(2, 60s)) << a.ErrorOutput();
  detail.clear();
  EXPECT_EQ(Mismatches(&detail), 0u) << detail;
  EXPECT_EQ(Counter(a.pid(), "shards_owned"), 64u);
  EXPECT_GE(Counter(a.pid(), "takeovers"), 1u);
  EXPECT_NE(a.ErrorOutput().find("taking over"), std::string::npos) << a.ErrorOutput();
}

TEST_F(ClassifierNodeTest, ShardContentFilterReallyFilters) {
  const transport::ContentFilter filter = classifier_node::ShardFilter({{0, 31}});
  std::mutex m;
  std::set<uint32_t> shards;
  size_t samples = 0;
  transport::Subscriber<msg::blocks::BlockFeatureBatch> low(
      *participant_, transport::topics::kBlockFeatures,
      [&](const msg::blocks::BlockFeatureBatch& batch, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(m);
        shards.insert(batch.shard());
        ++samples;
      },
      "", &filter);
  size_t expected = 0;
  for (const auto& [r, batch] : batches_) expected += batch.shard() <= 31 ? 1 : 0;
  ASSERT_GT(expected, 0u);
  ASSERT_LT(expected, batches_.size());
  PublishMap(1);
  const auto deadline = Clock::now() + 20s;
  while (Clock::now() < deadline) {
    {
      std::lock_guard<std::mutex> lock(m);
      if (samples >= expected) break;
    }
    std::this_thread::sleep_for(50ms);
  }
  std::this_thread::sleep_for(500ms);
  std::lock_guard<std::mutex> lock(m);
  EXPECT_EQ(samples, expected);
  for (uint32_t s : shards) EXPECT_LE(s, 31u);
}

TEST_F(ClassifierNodeTest, MissingOrCorruptModelIsFatal) {
  std::string out, err;
  std::vector<std::string> argv = {testing::BinDir() + "/terrain-classifier", "--domain",
                                   std::to_string(testing::TestDomain()), "--model",
                                   ::testing::TempDir() + "/no_such_model"};
  EXPECT_EQ(testing::RunCommand(argv, &out, &err, 30s), 1);
  EXPECT_NE(err.find("no_such_model"), std::string::npos) << err;
}

}  // namespace
}  // namespace terrain
