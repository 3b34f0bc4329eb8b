// The shared domain types: keys, their orders and hash, the spatial shard, the plane, the
// camera model's validation.
#include <array>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <set>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "terrain/map_types/camera_model.h"
#include "terrain/map_types/keys.h"
#include "terrain/map_types/plane.h"
#include "terrain/map_types/shard.h"

namespace terrain {
namespace map_types {
namespace {

// Independent reference of the spatial shard: the order-3 Hilbert curve walked forwards
// (d -> tile, Wikipedia's d2xy), inverted into a table tile -> d.
std::array<std::array<uint32_t, 8>, 8> HilbertTable() {
  std::array<std::array<uint32_t, 8>, 8> table{};
  for (uint32_t d = 0; d < 64; ++d) {
    uint32_t x = 0, y = 0, t = d;
    for (uint32_t s = 1; s < 8; s *= 2) {
      const uint32_t rx = 1 & (t / 2), ry = 1 & (t ^ rx);
      if (ry == 0) {
        if (rx == 1) {
          x = s - 1 - x;
          y = s - 1 - y;
        }
        std::swap(x, y);
      }
      x += s * rx;
      y += s * ry;
      t /= 4;
    }
    table[x][y] = d;
  }
  return table;
}

uint32_t ReferenceShard(int32_t x, int32_t y) {
  static const auto table = HilbertTable();
  auto tile = [](int64_t v) {
    return static_cast<size_t>(((v >= 0 ? v / 2 : -((-v + 1) / 2)) % 8 + 8) % 8);
  };
  return table[tile(x)][tile(y)];
}

TEST(Shard, ShardIsHilbertIndexOfTwoByTwoRegionTiles) {
  for (int x = -40; x <= 40; ++x)
    for (int y = -40; y <= 40; ++y)
      for (int z = -1; z <= 1; ++z) {
        const uint32_t s = ShardOf(RegionKey{x, y, z});
        ASSERT_LT(s, kShardCount);
        ASSERT_EQ(s, ReferenceShard(x, y)) << x << " " << y << " " << z;
      }
  EXPECT_EQ(ShardOf(RegionKey{0, 0, 0}), 0u);
  EXPECT_EQ(ShardOf(RegionKey{1, 1, 5}), 0u);     // same 2 x 2 tile, any z
  EXPECT_EQ(ShardOf(RegionKey{-1, 0, 0}), 63u);   // floor(-1 / 2) = -1 = tile 7: the curve's end
  EXPECT_EQ(ShardOf(RegionKey{16, -16, 3}), 0u);  // period 16 regions
  EXPECT_EQ(ShardOf(RegionKey{INT32_MIN, INT32_MAX, -1}), ReferenceShard(INT32_MIN, INT32_MAX));
}

TEST(Shard, ConsecutiveShardsAreAdjacentTilesAndHalvesAreCompact) {
  // Tile of each shard in one period.
  std::vector<std::pair<int, int>> tile(64, {-1, -1});
  for (int tx = 0; tx < 8; ++tx)
    for (int ty = 0; ty < 8; ++ty) {
      const uint32_t s = ShardOf(RegionKey{2 * tx, 2 * ty, 0});
      ASSERT_EQ(tile[s].first, -1) << "shard " << s << " twice";
      tile[s] = {tx, ty};
    }
  for (int s = 0; s + 1 < 64; ++s) {
    EXPECT_EQ(
        std::abs(tile[s].first - tile[s + 1].first) + std::abs(tile[s].second - tile[s + 1].second),
        1)
        << "shards " << s << " and " << s + 1;
  }
  // Two replicas' halves: shards 0..31 are the tiles x in 0..3, 32..63 x in 4..7.
  for (int s = 0; s < 64; ++s) EXPECT_EQ(tile[s].first < 4, s < 32) << s;
}

TEST(Keys, OrdersAreXMajorByDefaultAndZMajorOnRequest) {
  const BlockKey a{0, 1, 2}, b{1, 0, 0};
  EXPECT_TRUE(a < b);                // x first
  EXPECT_FALSE(ZMajorLess()(a, b));  // z first: b (z 0) before a (z 2)
  EXPECT_TRUE(ZMajorLess()(b, a));
  EXPECT_TRUE((BlockKey{0, 0, 1} < BlockKey{0, 1, 0}));
  EXPECT_TRUE(ZMajorLess()(BlockKey{5, 0, 0}, BlockKey{0, 1, 0}));
  EXPECT_EQ(ToString(BlockKey{-1, 2, -3}), "(-1, 2, -3)");
  EXPECT_EQ(ToString(RegionKey{4, 5, 6}), "(4, 5, 6)");
}

TEST(Keys, FloorDivRoundsTowardsMinusInfinityAndRegionOfBlockUsesIt) {
  EXPECT_EQ(FloorDiv(7, 8), 0);
  EXPECT_EQ(FloorDiv(8, 8), 1);
  EXPECT_EQ(FloorDiv(0, 8), 0);
  EXPECT_EQ(FloorDiv(-1, 8), -1);
  EXPECT_EQ(FloorDiv(-8, 8), -1);
  EXPECT_EQ(FloorDiv(-9, 8), -2);
  EXPECT_EQ(FloorDiv(INT32_MIN, 2), INT32_MIN / 2);
  // Every block of region (-1, 0, 2) with 8 blocks per edge maps to it, and its neighbours out.
  for (int32_t x = -8; x <= -1; ++x) {
    EXPECT_EQ(RegionOfBlock(BlockKey{x, 7, 16}, 8), (RegionKey{-1, 0, 2}));
  }
  EXPECT_EQ(RegionOfBlock(BlockKey{-9, 8, 15}, 8), (RegionKey{-2, 1, 1}));
}

TEST(Keys, HashSeparatesNeighbouringKeys) {
  std::unordered_set<size_t> hashes;
  for (int x = -5; x <= 5; ++x)
    for (int y = -5; y <= 5; ++y)
      for (int z = -5; z <= 5; ++z) hashes.insert(KeyHash()(BlockKey{x, y, z}));
  EXPECT_EQ(hashes.size(), 11u * 11u * 11u);
}

TEST(Plane, HeightAndHeightAtAgreeOnATiltedPlane) {
  Plane p;
  p.normal = Eigen::Vector3d(0.1, -0.2, 1.0).normalized();
  p.offset = 0.3;
  const double z = p.HeightAt(1.5, -2.0);
  EXPECT_NEAR(p.Height(Eigen::Vector3d(1.5, -2.0, z)), 0.0, 1e-12);
  EXPECT_NEAR(p.Height(Eigen::Vector3d(1.5, -2.0, z + 1.0)), p.normal.z(), 1e-12);
}

TEST(CameraModel, DefaultsAreValidAndEachBadFieldIsNamed) {
  EXPECT_NO_THROW(CameraModel().Validate());
  auto message = [](CameraModel k) {
    try {
      k.Validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("valid");
  };
  CameraModel k;
  k.fx = 0;
  EXPECT_NE(message(k).find("fx and fy"), std::string::npos);
  k = CameraModel();
  k.height = 0;
  EXPECT_NE(message(k).find("width and height"), std::string::npos);
  k = CameraModel();
  k.cy = std::nan("");
  EXPECT_NE(message(k).find("cx and cy"), std::string::npos);
  k = CameraModel();
  k.depth_scale = -1;
  EXPECT_NE(message(k).find("depth_scale"), std::string::npos);
  k = CameraModel();
  k.min_depth = 5;
  k.max_depth = 5;
  EXPECT_NE(message(k).find("min_depth < max_depth"), std::string::npos);
}

}  // namespace
}  // namespace map_types
}  // namespace terrain
