#pragma once
// The grid node tests' samples and checks (shared by the in-process and the multi-process
// test): voxel columns of a synthetic region, tiles, and exact comparisons of tiles and query
// replies (NaN heights equal bit for bit).
#include <cstdint>
#include <vector>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/types.h"
#include "terrain/grid_server/grid_query.h"
#include "terrain/map_types/voxel_columns.h"

namespace terrain {
namespace testing {

constexpr double kGridTestResolution = 0.015;  // [m]
constexpr int kGridTestRegion = 96;            // columns per region side (8 blocks x 12 voxels)

// A region of columns: ground at z index ~ (smooth function) + bump, label by position, every
// 7th column empty; region z = 1 holds an overhang at 1.6 m (above the robot: ignored).
map_types::VoxelColumns Region(int rx, int ry, int rz, uint64_t version, int bump = 0);

bool SameFloat(float a, float b);  // equal bits, or both NaN

// Same keys, versions and cells (gtest expectations).
void ExpectSameTiles(const std::vector<grid::TileRaster>& a,
                     const std::vector<grid::TileRaster>& b);
void ExpectSameReply(const grid_server::GridReply& a, const grid_server::GridReply& b);

// The grid options of the tests: the default grid, robot height 0.45 m.
grid::ElevationGridOptions GridOptions();

// A 64 x 64 tile (kx, ky) at `version`, every cell at `height` [m] with class 3.
grid::TileRaster Tile(int32_t kx, int32_t ky, uint64_t version, float height);

}  // namespace testing
}  // namespace terrain
