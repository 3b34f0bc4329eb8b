// classifier_node::ClassifierNode on a transport::InProcessBus: no network, no domain, no
// sleeps. The test drives the node's Process() itself (settle_s = 0: the second Process after
// a change runs the full CRF inference, as the service does after 0.5 s of quiet) and checks
//  - one replica labels every region exactly as the offline ClassifyMap (rt_crf);
//  - bad batches (NaN feature, block outside its region, other block size) are refused and
//    counted, the region keeps its labels, a later good batch is answered;
//  - two replicas (shards 0-31 / 32-63, reading every shard for the CRF halo) label it as one,
//    each region published by the replica owning its shard; when replica 1 says goodbye
//    (a STOPPING heartbeat), replica 0 takes over its shards and answers a new map version of
//    every region.
// The multi-process test (tests/integration/classifier_node_test.cpp) covers the same over
// Fast DDS, the shard content filter and a SIGKILLed replica.
#include <gtest/gtest.h>

#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "terrain/classifier/model.h"
#include "terrain/classifier_node/classifier_node.h"
#include "terrain/classifier_node/conversions.h"
#include "terrain/service/service_status.h"
#include "terrain/testing/classifier_samples.h"
#include "terrain/transport/in_process_bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

using classifier_node::ClassifierNode;
using classifier_node::RegionKeyLess;

constexpr int kRegionSize = 8;  // blocks per region edge (config default)

std::string ModelDir() { return ::testing::TempDir() + "/classifier_node_inprocess_model"; }

class ClassifierNodeInProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = std::make_unique<classifier::TerrainModel>(testing::TrainSmallModel());
    classifier::SaveModel(*model_, ModelDir());
    map_ = std::make_unique<std::vector<classifier::BlockSample>>(testing::StraddlingMap());
  }
  static void TearDownTestSuite() {
    model_.reset();
    map_.reset();
  }

  void SetUp() override {
    features_ = std::make_unique<transport::Publisher<msg::blocks::BlockFeatureBatch>>(
        bus_, transport::topics::kBlockFeatures);
    labels_ = std::make_unique<transport::Subscriber<msg::blocks::BlockLabelBatch>>(
        bus_, transport::topics::kBlockLabels,
        [this](const msg::blocks::BlockLabelBatch& b, const transport::SampleMeta& meta) {
          std::lock_guard<std::mutex> lock(mutex_);
          received_[b.region()] = b;
          writer_[b.region()] = meta.writer_guid;
        });
    const classifier::MapClassification offline =
        classifier::ClassifyMap(*model_, *map_, classifier::kMethodRtCrf, classifier::CrfOptions());
    for (size_t i = 0; i < map_->size(); ++i) expected_[(*map_)[i].key] = offline.labels[i];
    batches_ = classifier_node::ToBatches(*map_, kRegionSize, 1, 0.18, 1000);
  }

  static classifier::ClassifierServiceOptions Options(int index, int count) {
    classifier::ClassifierServiceOptions options;
    options.set_method("rt_crf");
    options.set_settle_s(0.0);
    options.mutable_replica()->set_index(index);
    options.mutable_replica()->set_count(count);
    options.mutable_replica()->set_peer_timeout_s(600.0);  // start-up grace for the whole test
    return options;
  }

  std::unique_ptr<ClassifierNode> MakeNode(int index, int count, service::ServiceStatus& status) {
    const classifier::ClassifierServiceOptions options = Options(index, count);
    // As terrain-classifier does: the node gets the model loaded from its directory.
    return std::make_unique<ClassifierNode>(
        bus_, options,
        classifier::LoadModel(ModelDir(),
                              classifier::FeatureLayout::ByName(options.classifier().layout()),
                              classes::Catalogue::ByName(options.classifier().catalogue())),
        status);
  }

  void PublishMap(uint64_t version) {
    for (auto& [region, batch] : batches_) {
      batch.map_version(version);
      features_->Write(batch);
    }
  }

  // Delivers what was written, then lets every node classify and settle.
  void Settle(const std::vector<ClassifierNode*>& nodes) {
    for (int round = 0; round < 2; ++round) {
      ASSERT_TRUE(bus_.WaitUntilIdle());
      for (ClassifierNode* node : nodes) node->Process();
    }
    ASSERT_TRUE(bus_.WaitUntilIdle());
  }

  size_t RegionsAt(uint64_t version) {
    std::lock_guard<std::mutex> lock(mutex_);
    size_t done = 0;
    for (const auto& [region, batch] : batches_) {
      auto it = received_.find(region);
      if (it != received_.end() && it->second.map_version() == version) ++done;
    }
    return done;
  }

  // Labels received for the map's blocks that differ from the offline result.
  size_t Mismatches(std::string* detail) {
    std::lock_guard<std::mutex> lock(mutex_);
    return testing::LabelMismatches(received_, batches_, expected_, model_->metadata.model_id,
                                    map_->size(), detail);
  }

  static std::unique_ptr<classifier::TerrainModel> model_;
  static std::unique_ptr<std::vector<classifier::BlockSample>> map_;
  transport::InProcessBus bus_;
  std::unique_ptr<transport::Publisher<msg::blocks::BlockFeatureBatch>> features_;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockLabelBatch>> labels_;
  testing::FeatureBatches batches_;
  std::map<classifier::BlockKey, uint8_t> expected_;
  std::mutex mutex_;
  testing::ReceivedLabels received_;
  std::map<msg::blocks::RegionKey, std::string, RegionKeyLess> writer_;
};

std::unique_ptr<classifier::TerrainModel> ClassifierNodeInProcessTest::model_;
std::unique_ptr<std::vector<classifier::BlockSample>> ClassifierNodeInProcessTest::map_;

TEST_F(ClassifierNodeInProcessTest, OneReplicaLabelsLikeOfflineAndRefusesBadBatches) {
  service::ServiceStatus status;
  auto node = MakeNode(0, 1, status);
  PublishMap(1);
  Settle({node.get()});
  ASSERT_EQ(RegionsAt(1), batches_.size());
  std::string detail;
  EXPECT_EQ(Mismatches(&detail), 0u) << detail;
  EXPECT_EQ(node->regions_owned(), batches_.size());

  auto nan = batches_.begin()->second;
  nan.map_version(2);
  nan.blocks()[0].hue_histogram()[3] = std::numeric_limits<float>::quiet_NaN();
  features_->Write(nan);
  auto outside = std::next(batches_.begin())->second;
  outside.map_version(2);
  outside.blocks()[0].key().x(outside.blocks()[0].key().x() + 1000);
  features_->Write(outside);
  auto block_size = std::next(batches_.begin(), 2)->second;
  block_size.map_version(2);
  block_size.block_size(0.1);
  features_->Write(block_size);
  Settle({node.get()});
  EXPECT_EQ(node->rejected(), 3u);
  EXPECT_EQ(status.Get("batches_rejected"), 3u);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_EQ(received_.at(nan.region()).map_version(), 1u);
    EXPECT_EQ(received_.at(outside.region()).map_version(), 1u);
  }
  auto good = std::next(batches_.begin(), 3)->second;
  good.map_version(3);
  features_->Write(good);
  Settle({node.get()});
  std::lock_guard<std::mutex> lock(mutex_);
  EXPECT_EQ(received_.at(good.region()).map_version(), 3u);
}

TEST_F(ClassifierNodeInProcessTest, TwoReplicasEqualOneAndOneTakesOverAfterAGoodbye) {
  service::ServiceStatus status_a, status_b;
  auto a = MakeNode(0, 2, status_a);
  auto b = MakeNode(1, 2, status_b);
  PublishMap(1);
  Settle({a.get(), b.get()});
  ASSERT_EQ(RegionsAt(1), batches_.size());
  std::string detail;
  EXPECT_EQ(Mismatches(&detail), 0u) << detail;
  {
    // Each region answered by the replica owning its shard: two writers, split at shard 32.
    std::lock_guard<std::mutex> lock(mutex_);
    std::map<std::string, std::set<bool>> halves;
    for (const auto& [region, batch] : batches_)
      halves[writer_.at(region)].insert(batch.shard() >= 32);
    EXPECT_EQ(halves.size(), 2u);
    for (const auto& [w, h] : halves) EXPECT_EQ(h.size(), 1u) << w;
  }
  EXPECT_EQ(status_a.Get("shards_owned"), 32u);

  // Replica 1 says goodbye (its last heartbeat: STOPPING) and is gone; the map changes.
  msg::system::Heartbeat goodbye;
  status_b.SetState(msg::system::SERVICE_STOPPING);
  status_b.FillHeartbeat(&goodbye);
  goodbye.service(classifier_node::kServiceName);
  goodbye.instance_id(0x5eed);
  b.reset();
  transport::Publisher<msg::system::Heartbeat> heartbeats(bus_, transport::topics::kHeartbeat);
  heartbeats.Write(goodbye);
  PublishMap(2);
  Settle({a.get()});
  ASSERT_EQ(RegionsAt(2), batches_.size());
  detail.clear();
  EXPECT_EQ(Mismatches(&detail), 0u) << detail;
  EXPECT_EQ(status_a.Get("shards_owned"), 64u);
  EXPECT_GE(status_a.Get("takeovers"), 1u);
}

}  // namespace
}  // namespace terrain
