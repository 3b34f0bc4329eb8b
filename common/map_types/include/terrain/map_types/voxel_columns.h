#pragma once
// The occupied fine voxels of one region, per (x, y) column (IDL VoxelColumns without header):
// what the octree publishes and the elevation grid rasterises. The batch is the complete state
// of its columns: a column without voxels makes its cells unknown.
#include <cstdint>
#include <vector>

#include "terrain/map_types/keys.h"
#include "terrain/map_types/plane.h"

namespace terrain {
namespace map_types {

struct VoxelColumns {
  RegionKey region;
  uint64_t map_version = 0;
  double resolution = 0.0;   // fine voxel edge [m]
  int32_t origin_key_x = 0;  // fine voxel index of the region's first column (x)
  int32_t origin_key_y = 0;  // fine voxel index of the region's first column (y)
  uint32_t size_x = 0;       // columns along x
  uint32_t size_y = 0;       // columns along y
  // size_x * size_y + 1 offsets into z_index / labels; column (cx, cy) is cy * size_x + cx.
  std::vector<uint32_t> column_start;
  std::vector<int32_t> z_index;  // fine voxel index along z, strictly ascending per column
  std::vector<uint8_t> labels;   // class id per voxel, 255 = unknown
  // Per voxel (same length as z_index) or empty: the surface elevation estimate [m], the
  // point-weighted mean elevation of the voxels of its column within the octree's
  // column_band_voxels of it. Empty: consumers use the voxel centres.
  std::vector<float> elevations;
  Plane ground_plane;  // local ground (the grid's max-robot-height rule)
};

}  // namespace map_types
}  // namespace terrain
