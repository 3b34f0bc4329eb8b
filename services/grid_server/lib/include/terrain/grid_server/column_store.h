#pragma once
// ColumnStore: the latest voxel columns of every map region, merged per (x, y) footprint for
// the elevation grid. Pure library (no DDS): the terrain-grid node and
// `terrain grid --map` both build their grids through it.
//
// Why a store: the octree's regions are 3-D (region_size_blocks^3 blocks), so several regions
// (different region z) cover the same (x, y) columns, each holding only the voxels of its z
// range. A cell's height is the top admissible voxel of the WHOLE column, so the batch given
// to ElevationGrid::UpdateFromColumns must hold the voxels of every region of the stack. The
// store keeps the last accepted sample of every region and, for a changed region, hands out
// the merged batch of all regions with the same footprint (origin and size).
//
// Version policy (documented in services/grid_server/README.md):
//   - a sample whose map_version is older than the region's last accepted map_version is
//     ignored (kStale): DDS may deliver an old sample after a newer one (history replay to a
//     late joiner, two octree writers);
//   - a sample with the same map_version as the last accepted one is ignored (kDuplicate):
//     map_version changes with every map change, so it carries the same content;
//   - a malformed sample (sizes, offsets, z order, resolution, ground plane) is rejected
//     (kInvalid, with the reason) and leaves the store unchanged.
// The versions live in memory only: after a restart of terrain-grid the first sample of
// every region is accepted (the octree republishes its current state to late joiners).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/types.h"

namespace terrain {
namespace grid_server {

using RegionKey = map_types::RegionKey;  // the octree's 3-D region index

enum class OfferStatus {
  kAccepted = 0,  // stored; its footprint must be re-applied to the grid
  kDuplicate,     // same map_version as the stored sample: ignored
  kStale,         // older map_version than the stored sample: ignored
  kInvalid,       // malformed: ignored, reason in `message`
};
const char* OfferStatusName(OfferStatus status);

struct OfferResult {
  OfferStatus status = OfferStatus::kInvalid;
  std::string message;
};

// Checks a batch as ElevationGrid::UpdateFromColumns would (resolution, sizes, offsets,
// strictly ascending z per column, ground plane normal pointing up). Empty string: valid.
std::string CheckColumns(const grid::VoxelColumns& columns, double resolution);

class ColumnStore {
 public:
  // `resolution` [m]: the grid's; samples of another resolution are invalid.
  explicit ColumnStore(double resolution);

  // Stores the sample of `region` (columns.region is ignored: the key is the
  // wire key) unless it is stale, a duplicate or malformed.
  OfferResult Offer(const RegionKey& region, const grid::VoxelColumns& columns);
  // The merged columns of every region sharing the footprint of `region` (empty if the
  // store does not hold `region`): z indices of all regions per column, ascending; the
  // ground plane and map_version of the newest sample of the stack.
  std::optional<grid::VoxelColumns> Merged(const RegionKey& region) const;
  // Offer, then (when accepted) UpdateFromColumns with the merged stack. Returns the offer
  // result; `stats` (optional) receives the grid update statistics.
  OfferResult Apply(const RegionKey& region, const grid::VoxelColumns& columns,
                    grid::ElevationGrid& grid, grid::ColumnUpdateStats* stats = nullptr);

  // Last accepted map_version of a region (0 = none).
  uint64_t Version(const RegionKey& region) const;
  size_t region_count() const { return regions_.size(); }
  // Every stored region with its latest accepted columns (for snapshots).
  const std::map<RegionKey, grid::VoxelColumns>& regions() const { return regions_; }

 private:
  using Footprint = std::tuple<int32_t, int32_t, uint32_t, uint32_t>;  // origin x, y, size x, y
  static Footprint FootprintOf(const grid::VoxelColumns& c) {
    return Footprint{c.origin_key_x, c.origin_key_y, c.size_x, c.size_y};
  }
  double resolution_;  // [m]
  std::map<RegionKey, grid::VoxelColumns> regions_;
  std::map<Footprint, std::vector<RegionKey>> stacks_;  // footprint -> regions, sorted
};

}  // namespace grid_server
}  // namespace terrain
