#include "terrain/testing/classifier_samples.h"

#include <gtest/gtest.h>

#include "terrain/classifier/synthetic.h"

namespace terrain {
namespace testing {
namespace {

classifier::SyntheticMapOptions MapOptions(uint64_t seed, int n) {
  classifier::SyntheticMapOptions o;
  o.nx = n;
  o.ny = n;
  o.layers = 2;
  o.patches = 20;
  o.seed = seed;
  return o;
}

}  // namespace

classifier::TerrainModel TrainSmallModel() {
  classifier::ClassifierOptions options;
  options.mutable_random_trees()->set_trees(40);
  options.mutable_random_trees()->set_max_depth(8);
  options.set_svm_max_samples(1500);
  options.mutable_crf()->set_learning_iterations(30);
  options.mutable_crf()->set_unary_folds(2);
  options.set_progress_period(0);
  const std::vector<std::vector<classifier::BlockSample>> maps = {
      classifier::MakeSyntheticMap(MapOptions(11, 32)),
      classifier::MakeSyntheticMap(MapOptions(12, 32))};
  return classifier::TrainModel(maps, options);
}

std::vector<classifier::BlockSample> StraddlingMap() {
  std::vector<classifier::BlockSample> map = classifier::MakeSyntheticMap(MapOptions(99, 40));
  for (classifier::BlockSample& s : map) s.key.x += 44;
  return map;
}

size_t LabelMismatches(const ReceivedLabels& received, const FeatureBatches& batches,
                       const std::map<classifier::BlockKey, uint8_t>& expected,
                       const std::string& model_id, size_t map_blocks, std::string* detail) {
  size_t wrong = 0, blocks = 0;
  for (const auto& [region, batch] : received) {
    if (!batches.count(region)) continue;
    EXPECT_EQ(batch.method(), msg::blocks::RANDOM_TREES_CRF);
    EXPECT_EQ(batch.catalogue(), "outdoor");
    EXPECT_EQ(batch.model_id(), model_id);
    EXPECT_EQ(batch.shard(), batches.at(region).shard());
    EXPECT_EQ(batch.labels().size(), batches.at(region).blocks().size());
    for (const auto& l : batch.labels()) {
      ++blocks;
      EXPECT_EQ(l.probabilities().size(), 8u);
      const classifier::BlockKey key = classifier_node::FromMessage(l.key());
      if (expected.at(key) != l.label()) {
        ++wrong;
        if (detail->size() < 400) {
          *detail += classifier::ToString(key) + ": " + std::to_string(l.label()) + " vs " +
                     std::to_string(expected.at(key)) + "; ";
        }
      }
    }
  }
  EXPECT_EQ(blocks, map_blocks);
  return wrong;
}

}  // namespace testing
}  // namespace terrain
