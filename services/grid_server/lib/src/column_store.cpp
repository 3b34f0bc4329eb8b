#include "terrain/grid_server/column_store.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace terrain {
namespace grid_server {

const char* OfferStatusName(OfferStatus status) {
  switch (status) {
    case OfferStatus::kAccepted: return "accepted";
    case OfferStatus::kDuplicate: return "duplicate";
    case OfferStatus::kStale: return "stale";
    case OfferStatus::kInvalid: return "invalid";
  }
  return "?";
}

std::string CheckColumns(const grid::VoxelColumns& c, double resolution) {
  if (!std::isfinite(c.resolution) || std::abs(c.resolution - resolution) > 1e-9 + 1e-6 * resolution) {
    return "resolution " + std::to_string(c.resolution) + " m differs from the grid resolution " +
           std::to_string(resolution) + " m";
  }
  if (c.size_x > 65536 || c.size_y > 65536) {
    return "size " + std::to_string(c.size_x) + "x" + std::to_string(c.size_y) +
           " exceeds 65536 columns a side";
  }
  const size_t n = static_cast<size_t>(c.size_x) * c.size_y;
  if (c.column_start.size() != n + 1) {
    return "column_start has " + std::to_string(c.column_start.size()) +
           " entries, expected size_x*size_y+1 = " + std::to_string(n + 1);
  }
  if (c.z_index.size() != c.labels.size()) {
    return std::to_string(c.z_index.size()) + " z indices but " + std::to_string(c.labels.size()) +
           " labels";
  }
  if (!c.elevations.empty() && c.elevations.size() != c.z_index.size()) {
    return std::to_string(c.elevations.size()) + " elevations for " + std::to_string(c.z_index.size()) +
           " voxels (give one per voxel or none)";
  }
  for (const float e : c.elevations) {
    if (!std::isfinite(e)) return "elevations must be finite";
  }
  if (c.column_start.front() != 0 || c.column_start.back() != c.z_index.size()) {
    return "column_start must run from 0 to the number of voxels (" +
           std::to_string(c.z_index.size()) + ")";
  }
  if (static_cast<int64_t>(c.origin_key_x) + c.size_x > INT32_MAX ||
      static_cast<int64_t>(c.origin_key_y) + c.size_y > INT32_MAX) {
    return "origin key out of range";
  }
  for (size_t i = 0; i < n; ++i) {
    const uint32_t b = c.column_start[i], e = c.column_start[i + 1];
    if (b > e) return "column_start decreases at column " + std::to_string(i);
    // Before the z order is read: an offset beyond the voxels (e.g. {0, 100, 7} with 7 voxels)
    // read past z_index (heap overflow found by dds_grid_fuzzer).
    if (e > c.z_index.size()) {
      return "column_start of column " + std::to_string(i) + " (" + std::to_string(e) +
             ") is beyond the " + std::to_string(c.z_index.size()) + " voxels";
    }
    for (uint32_t k = b + 1; k < e; ++k) {
      if (c.z_index[k - 1] >= c.z_index[k]) {
        return "z indices of column " + std::to_string(i) + " are not strictly ascending";
      }
    }
  }
  const Eigen::Vector3d& nrm = c.ground_plane.normal;
  if (!nrm.allFinite() || !std::isfinite(c.ground_plane.offset) || nrm.norm() < 1e-9 ||
      nrm.z() / nrm.norm() <= 0.1) {
    return "ground plane normal does not point up";
  }
  return "";
}

ColumnStore::ColumnStore(double resolution) : resolution_(resolution) {}

OfferResult ColumnStore::Offer(const RegionKey& region, const grid::VoxelColumns& columns) {
  OfferResult result;
  auto it = regions_.find(region);
  if (it != regions_.end()) {
    if (columns.map_version < it->second.map_version) {
      result.status = OfferStatus::kStale;
      result.message = "map_version " + std::to_string(columns.map_version) +
                       " older than the applied " + std::to_string(it->second.map_version);
      return result;
    }
    if (columns.map_version == it->second.map_version) {
      result.status = OfferStatus::kDuplicate;
      return result;
    }
  }
  result.message = CheckColumns(columns, resolution_);
  if (!result.message.empty()) {
    result.status = OfferStatus::kInvalid;
    return result;
  }
  if (it != regions_.end()) {
    const Footprint old_fp = FootprintOf(it->second);
    if (old_fp != FootprintOf(columns)) {
      auto& old_stack = stacks_[old_fp];
      old_stack.erase(std::remove(old_stack.begin(), old_stack.end(), region), old_stack.end());
      if (old_stack.empty()) stacks_.erase(old_fp);
      it = regions_.end();
    }
  }
  if (it == regions_.end()) {
    auto& stack = stacks_[FootprintOf(columns)];
    stack.insert(std::upper_bound(stack.begin(), stack.end(), region), region);
  }
  grid::VoxelColumns stored = columns;
  stored.region = region;
  regions_[region] = std::move(stored);
  result.status = OfferStatus::kAccepted;
  return result;
}

std::optional<grid::VoxelColumns> ColumnStore::Merged(const RegionKey& region) const {
  auto it = regions_.find(region);
  if (it == regions_.end()) return std::nullopt;
  const std::vector<RegionKey>& stack = stacks_.at(FootprintOf(it->second));
  if (stack.size() == 1) return it->second;
  std::vector<const grid::VoxelColumns*> parts;
  const grid::VoxelColumns* newest = nullptr;
  for (const RegionKey& r : stack) {
    const grid::VoxelColumns& c = regions_.at(r);
    parts.push_back(&c);
    if (!newest || c.map_version > newest->map_version) newest = &c;
  }
  grid::VoxelColumns out;
  out.region = region;
  out.map_version = newest->map_version;
  out.resolution = it->second.resolution;
  out.origin_key_x = it->second.origin_key_x;
  out.origin_key_y = it->second.origin_key_y;
  out.size_x = it->second.size_x;
  out.size_y = it->second.size_y;
  out.ground_plane = newest->ground_plane;
  const size_t n = static_cast<size_t>(out.size_x) * out.size_y;
  out.column_start.assign(n + 1, 0);
  // Elevations when any layer has them; a layer without (an older octree) gets its voxel
  // centres, which is what the grid would have used for it.
  bool any_elevations = false;
  for (const grid::VoxelColumns* p : parts) any_elevations = any_elevations || !p->elevations.empty();
  struct Voxel {
    int32_t z;
    uint8_t label;
    float elevation;
  };
  std::vector<Voxel> voxels;
  for (size_t col = 0; col < n; ++col) {
    voxels.clear();
    for (const grid::VoxelColumns* p : parts) {
      for (uint32_t k = p->column_start[col]; k < p->column_start[col + 1]; ++k) {
        const float e = !p->elevations.empty() ? p->elevations[k]
                                                : static_cast<float>((p->z_index[k] + 0.5) * out.resolution);
        voxels.push_back(Voxel{p->z_index[k], p->labels[k], e});
      }
    }
    // Regions of a stack have disjoint z ranges; sort anyway and keep one voxel per z.
    std::stable_sort(voxels.begin(), voxels.end(),
                     [](const Voxel& a, const Voxel& b) { return a.z < b.z; });
    for (size_t i = 0; i < voxels.size(); ++i) {
      if (i + 1 < voxels.size() && voxels[i + 1].z == voxels[i].z) continue;
      out.z_index.push_back(voxels[i].z);
      out.labels.push_back(voxels[i].label);
      if (any_elevations) out.elevations.push_back(voxels[i].elevation);
    }
    out.column_start[col + 1] = static_cast<uint32_t>(out.z_index.size());
  }
  return out;
}

OfferResult ColumnStore::Apply(const RegionKey& region, const grid::VoxelColumns& columns,
                               grid::ElevationGrid& grid, grid::ColumnUpdateStats* stats) {
  OfferResult result = Offer(region, columns);
  if (result.status != OfferStatus::kAccepted) return result;
  const grid::ColumnUpdateStats s = grid.UpdateFromColumns(*Merged(region));
  if (stats) *stats = s;
  return result;
}

uint64_t ColumnStore::Version(const RegionKey& region) const {
  auto it = regions_.find(region);
  return it == regions_.end() ? 0 : it->second.map_version;
}

}  // namespace grid_server
}  // namespace terrain
