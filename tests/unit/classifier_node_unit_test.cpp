// terrain_classifier_node without DDS traffic: wire conversions (validation of what comes
// from outside) and the replicas' shard arithmetic (base ranges, take-over, filters).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

#include "terrain/map_types/shard.h"
#include "terrain/classifier/synthetic.h"
#include "terrain/classifier_node/conversions.h"
#include "terrain/classifier_node/sharding.h"
#include "terrain/octree_node/conversions.h"

namespace terrain {
namespace classifier_node {
namespace {

std::vector<classifier::BlockSample> SmallMap() {
  classifier::SyntheticMapOptions o;
  o.nx = 20;
  o.ny = 12;
  o.layers = 2;
  o.seed = 5;
  return classifier::MakeSyntheticMap(o);
}

TEST(ClassifierConversions, BatchesRoundTripEveryBlockExactly) {
  const auto map = SmallMap();
  const auto batches = ToBatches(map, 8, 7, 0.18, 123);
  EXPECT_EQ(batches.size(), 3u * 2u);  // x: 0..19 -> 3 regions, y: 0..11 -> 2, z: 0..1 -> 1
  size_t blocks = 0;
  std::map<classifier::BlockKey, classifier::BlockSample> back;
  for (const auto& [region, batch] : batches) {
    EXPECT_EQ(batch.shard(), map_types::ShardOf({region.x(), region.y(), region.z()}));
    EXPECT_EQ(batch.map_version(), 7u);
    for (const auto& s : FromMessage(batch, BatchCheck{})) back[s.key] = s;
    blocks += batch.blocks().size();
  }
  ASSERT_EQ(blocks, map.size());
  ASSERT_EQ(back.size(), map.size());
  for (const auto& s : map) {
    const auto& b = back.at(s.key);
    EXPECT_EQ(b.median_height, s.median_height);
    EXPECT_EQ(b.hue_histogram, s.hue_histogram);
    EXPECT_EQ(b.saturation_histogram, s.saturation_histogram);
    EXPECT_EQ(b.mean_rgb, s.mean_rgb);
    EXPECT_EQ(b.point_count, s.point_count);
    EXPECT_EQ(b.label, classifier::kUnknownLabel);  // ground truth is not on the wire
    EXPECT_TRUE(b.extended.empty());
  }
  // With the descriptors beyond the paper (layout "extended"): carried exactly too.
  classifier::SyntheticMapOptions o;
  o.nx = 20;
  o.ny = 12;
  o.seed = 5;
  o.extended_noise = 0.1;
  const auto extended = classifier::MakeSyntheticMap(o);
  for (const auto& [region, batch] : ToBatches(extended, 8, 7, 0.18, 123)) {
    for (const auto& s : FromMessage(batch, BatchCheck{})) back[s.key] = s;
  }
  for (const auto& s : extended) {
    ASSERT_EQ(s.extended.size(), static_cast<size_t>(classifier::kExtendedFeatureCount));
    EXPECT_EQ(back.at(s.key).extended, s.extended);
  }
}

class BadBatch : public ::testing::Test {
 protected:
  void SetUp() override {
    batch_ = ToBatches(SmallMap(), 8, 1, 0.18, 0).begin()->second;
  }
  void ExpectRefused(const std::string& fragment) {
    try {
      FromMessage(batch_, BatchCheck{});
      FAIL() << "accepted; expected an error containing '" << fragment << "'";
    } catch (const BatchError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("region (0, 0, 0)"), std::string::npos) << e.what();
    }
  }
  msg::blocks::BlockFeatureBatch batch_;
};

TEST_F(BadBatch, NanFeatureNamesBlockAndValue) {
  batch_.blocks()[3].hue_histogram()[5] = std::numeric_limits<float>::quiet_NaN();
  ExpectRefused("hue_histogram[5] is not finite");
}

TEST_F(BadBatch, ExtendedFeaturesOfTheWrongCountOrNotFinite) {
  batch_.blocks()[2].extended(std::vector<float>(5, 0.5f));
  ExpectRefused("extended has 5 values, expected 29 (or none)");
  batch_.blocks()[2].extended(std::vector<float>(19, 0.5f));  // an octree before the context group
  ExpectRefused("extended has 19 values, expected 29 (or none)");
  std::vector<float> e(classifier::kExtendedFeatureCount, 0.5f);
  e[4] = std::numeric_limits<float>::quiet_NaN();
  batch_.blocks()[2].extended(e);
  ExpectRefused("extended[4] is not finite");
}

TEST_F(BadBatch, NanHeight) {
  batch_.blocks()[0].median_height(std::numeric_limits<float>::infinity());
  ExpectRefused("median_height is not finite");
}

TEST_F(BadBatch, HistogramNotNormalised) {
  batch_.blocks()[1].saturation_histogram()[0] += 0.5f;
  ExpectRefused("saturation_histogram sums to");
}

TEST_F(BadBatch, BlockOutsideItsRegionIsUnknownKey) {
  batch_.blocks()[2].key().x(100);
  ExpectRefused("unknown block key");
}

TEST_F(BadBatch, DuplicateKey) {
  batch_.blocks()[1].key(batch_.blocks()[0].key());
  ExpectRefused("two blocks with the key");
}

TEST_F(BadBatch, OtherMapConfigurationAndFrame) {
  batch_.block_size(0.1);
  ExpectRefused("block_size 0.1 m differs");
  batch_.block_size(0.18);
  batch_.header().frame_id("camera");
  ExpectRefused("frame_id is 'camera'");
  batch_.header().frame_id("map");
  batch_.shard(64);
  ExpectRefused("shard 64");
}

TEST(ClassifierConversions, LabelBatchAnswersFeatureBatch) {
  auto batch = ToBatches(SmallMap(), 8, 42, 0.18, 0).begin()->second;
  const auto samples = FromMessage(batch, BatchCheck{});
  std::vector<classifier::BlockKey> keys;
  for (const auto& s : samples) keys.push_back(s.key);
  std::vector<uint8_t> labels(keys.size(), 3);
  cv::Mat p(static_cast<int>(keys.size()), 8, CV_32F, cv::Scalar(0.125f));
  msg::blocks::BlockLabelBatch out;
  ToLabelBatch(batch.region(), batch.shard(), batch.map_version(), keys, labels, p, "rt_crf",
               "outdoor", "m1", 5, 9, &out);
  EXPECT_EQ(out.map_version(), 42u);
  EXPECT_EQ(out.shard(), batch.shard());
  EXPECT_EQ(out.method(), msg::blocks::RANDOM_TREES_CRF);
  EXPECT_EQ(out.catalogue(), "outdoor");
  EXPECT_EQ(out.model_id(), "m1");
  ASSERT_EQ(out.labels().size(), keys.size());
  EXPECT_EQ(out.labels()[0].probabilities().size(), 8u);
  EXPECT_EQ(out.labels()[0].label(), 3);
  EXPECT_THROW(MethodFromName("knn"), std::invalid_argument);
  EXPECT_STREQ(MethodName(MethodFromName("svm")), "svm");
}

TEST(ClassifierConversions, RegionOfNegativeBlocksFloors) {
  const auto r = RegionMessageOfBlock(classifier::BlockKey{-1, -8, -9}, 8);
  EXPECT_EQ(r.x(), -1);
  EXPECT_EQ(r.y(), -1);
  EXPECT_EQ(r.z(), -2);
}

TEST(Sharding, ReplicaShardRangesAreCompactAreasWithASmallHalo) {
  // One period of 16 x 16 region columns: replica i of N owns a contiguous shard range; the
  // regions of the period that belong to other replicas and touch one of its regions
  // (8-neighbourhood) are its CRF halo. (A hashed shard made it most of the map.)
  for (int n : {2, 4}) {
    for (int i = 0; i < n; ++i) {
      const ShardRange own = BaseRange(i, n);
      auto mine = [&](int x, int y) { return Contains({own}, map_types::ShardOf({x, y, 0})); };
      int owned = 0, halo = 0;
      for (int x = 0; x < 16; ++x) {
        for (int y = 0; y < 16; ++y) {
          if (mine(x, y)) {
            ++owned;
            continue;
          }
          bool near = false;
          for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy) near = near || mine(x + dx, y + dy);
          halo += near ? 1 : 0;
        }
      }
      EXPECT_EQ(owned, 256 / n) << "replica " << i << " of " << n;
      // 2 replicas: 8 x 16 halves, the halo two columns of 16 (one across the wrap of the
      // period); 4 replicas: 8 x 8 quarters, four sides of 8 and four corners.
      EXPECT_EQ(halo, n == 2 ? 32 : 36) << "replica " << i << " of " << n;
    }
  }
}

TEST(Sharding, BaseRangesPartitionTheShards) {
  for (int n : {1, 2, 3, 5, 7, 64}) {
    std::vector<int> owner(64, -1);
    for (int i = 0; i < n; ++i) {
      const ShardRange r = BaseRange(i, n);
      for (uint32_t s = r.first; s <= r.last; ++s) {
        EXPECT_EQ(owner[s], -1);
        owner[s] = i;
      }
    }
    for (int s = 0; s < 64; ++s) EXPECT_GE(owner[s], 0) << n << " replicas, shard " << s;
  }
  EXPECT_EQ(BaseRange(0, 2), (ShardRange{0, 31}));
  EXPECT_EQ(BaseRange(1, 2), (ShardRange{32, 63}));
  EXPECT_THROW(BaseRange(2, 2), std::invalid_argument);
  EXPECT_THROW(BaseRange(0, 65), std::invalid_argument);
}

TEST(Sharding, DeadReplicasShardsGoToExactlyOneLiveSuccessor) {
  const int n = 4;
  for (int mask = 1; mask < (1 << n); ++mask) {  // every non-empty set of live replicas
    std::vector<bool> alive(n);
    for (int j = 0; j < n; ++j) alive[j] = (mask >> j) & 1;
    std::vector<int> owners(64, 0);
    for (int i = 0; i < n; ++i) {
      if (!alive[i]) continue;
      for (const ShardRange& r : OwnedRanges(i, n, alive)) {
        for (uint32_t s = r.first; s <= r.last; ++s) ++owners[s];
      }
    }
    for (int s = 0; s < 64; ++s) EXPECT_EQ(owners[s], 1) << "mask " << mask << " shard " << s;
  }
  // 0 of 2 alone takes everything; 1 of 3 succeeds a dead 0; 0 of 3 succeeds a dead 2 (ring).
  EXPECT_EQ(OwnedRanges(0, 2, {true, false}), (std::vector<ShardRange>{{0, 63}}));
  EXPECT_EQ(OwnedRanges(1, 3, {false, true, true}), (std::vector<ShardRange>{{0, 41}}));
  EXPECT_EQ(OwnedRanges(2, 3, {false, true, true}), (std::vector<ShardRange>{{42, 63}}));
  EXPECT_EQ(OwnedRanges(0, 3, {true, true, false}),
            (std::vector<ShardRange>{{0, 20}, {42, 63}}));
}

TEST(Sharding, FiltersAndComplements) {
  EXPECT_TRUE(ShardFilter({{0, 63}}).expression.empty());
  const auto f = ShardFilter({{0, 20}, {42, 63}});
  EXPECT_EQ(f.expression, "(shard >= %0 AND shard <= %1) OR (shard >= %2 AND shard <= %3)");
  EXPECT_EQ(f.parameters, (std::vector<std::string>{"0", "20", "42", "63"}));
  EXPECT_EQ(Complement({{0, 20}, {42, 63}}), (std::vector<ShardRange>{{21, 41}}));
  EXPECT_TRUE(Complement({{0, 63}}).empty());
  EXPECT_EQ(ShardCount({{0, 20}, {42, 63}}), 43u);
  EXPECT_EQ(ToString({{0, 20}, {42, 63}}), "0-20,42-63");
  EXPECT_TRUE(Contains({{0, 20}, {42, 63}}, 42));
  EXPECT_FALSE(Contains({{0, 20}, {42, 63}}, 21));
}

}  // namespace
}  // namespace classifier_node
}  // namespace terrain
