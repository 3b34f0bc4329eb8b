#include "terrain/testing/grid_samples.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace terrain {
namespace testing {

// A region of columns: ground at z index ~ (smooth function), label by position, every 7th
// column empty; region z = 1 holds an overhang at 1.6 m (above the robot: ignored).
map_types::VoxelColumns Region(int rx, int ry, int rz, uint64_t version, int bump) {
  map_types::VoxelColumns c;
  c.region = {rx, ry, rz};
  c.map_version = version;
  c.resolution = kGridTestResolution;
  c.origin_key_x = rx * kGridTestRegion;
  c.origin_key_y = ry * kGridTestRegion;
  c.size_x = c.size_y = kGridTestRegion;
  c.column_start.push_back(0);
  for (int cy = 0; cy < kGridTestRegion; ++cy) {
    for (int cx = 0; cx < kGridTestRegion; ++cx) {
      const int gx = c.origin_key_x + cx, gy = c.origin_key_y + cy;
      if ((gx * 31 + gy * 17) % 7 == 0) {
        c.column_start.push_back(static_cast<uint32_t>(c.z_index.size()));  // no voxels
        continue;
      }
      if (rz == 0) {
        const int top =
            static_cast<int>(std::lround(3 * std::sin(gx * 0.05) + 2 * std::cos(gy * 0.07))) + bump;
        c.z_index.push_back(top - 2);
        c.labels.push_back(5);
        c.z_index.push_back(top);
        // Class ids by stripes; 200 is outside the outdoor catalogue (becomes unknown).
        c.labels.push_back(static_cast<uint8_t>((gx / 20) % 9 == 8 ? 200 : (gx / 20) % 8));
      } else if ((gx + gy) % 3 == 0) {
        c.z_index.push_back(kGridTestRegion + 10);  // 1.59 m: above the robot's 0.45 m
        c.labels.push_back(2);
      }
      c.column_start.push_back(static_cast<uint32_t>(c.z_index.size()));
    }
  }
  return c;
}

bool SameFloat(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof(float)) == 0;
}

// Same keys, versions and cells.
void ExpectSameTiles(const std::vector<grid::TileRaster>& a,
                     const std::vector<grid::TileRaster>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE("tile (" + std::to_string(a[i].key.x) + ", " + std::to_string(a[i].key.y) + ")");
    EXPECT_EQ(a[i].key.x, b[i].key.x);
    EXPECT_EQ(a[i].key.y, b[i].key.y);
    EXPECT_EQ(a[i].version, b[i].version);
    ASSERT_EQ(a[i].heights.size(), b[i].heights.size());
    size_t diff = 0;
    for (size_t k = 0; k < a[i].heights.size(); ++k)
      diff += !SameFloat(a[i].heights[k], b[i].heights[k]);
    EXPECT_EQ(diff, 0u);
    EXPECT_EQ(a[i].labels, b[i].labels);
  }
}

void ExpectSameReply(const grid_server::GridReply& a, const grid_server::GridReply& b) {
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.level, b.level);
  EXPECT_DOUBLE_EQ(a.resolution, b.resolution);
  EXPECT_DOUBLE_EQ(a.origin_x, b.origin_x);
  EXPECT_DOUBLE_EQ(a.origin_y, b.origin_y);
  EXPECT_EQ(a.size_x, b.size_x);
  EXPECT_EQ(a.size_y, b.size_y);
  ASSERT_EQ(a.heights.size(), b.heights.size());
  size_t diff = 0;
  for (size_t k = 0; k < a.heights.size(); ++k) diff += !SameFloat(a.heights[k], b.heights[k]);
  EXPECT_EQ(diff, 0u);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.class_count, b.class_count);
  EXPECT_EQ(a.class_probabilities, b.class_probabilities);
}

grid::ElevationGridOptions GridOptions() {
  grid::ElevationGridOptions o;
  o.set_max_robot_height(0.45);
  return o;
}

grid::TileRaster Tile(int32_t kx, int32_t ky, uint64_t version, float height) {
  grid::TileRaster t;
  t.key.x = kx;
  t.key.y = ky;
  t.version = version;
  t.resolution = kGridTestResolution;
  t.size_x = t.size_y = 64;
  t.origin_x = kx * 64 * kGridTestResolution;
  t.origin_y = ky * 64 * kGridTestResolution;
  t.heights.assign(64 * 64, height);
  t.labels.assign(64 * 64, 3);
  t.catalogue = "outdoor";
  return t;
}

}  // namespace testing
}  // namespace terrain
