#pragma once
// Which grid tiles a re-plan watch (PlanOptions.replan) covers, and whether any of them changed
// since the watch was taken. Tile versions go up with every change of a tile (ElevationGrid), on
// the planner's grid as on terrain-grid's, so a watch compares versions, not cells.
#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Core>

#include "terrain/elevation_grid/types.h"

namespace terrain {
namespace grid {
class ElevationGrid;
}  // namespace grid

namespace planner_node {

class TileWatch {
 public:
  // Every tile the grid holds now; a tile that appears, goes or changes later is a change.
  static TileWatch WholeMap(const grid::ElevationGrid& grid);
  // The tiles that hold a cell within `margin` [m] (square neighbourhood) of the polyline `path`
  // [m], with their versions now, or, given `versions_from` (a whole-map watch taken earlier,
  // e.g. when the plan started), with the versions it holds: a change since then counts. A
  // watched tile the grid (or `versions_from`) does not hold has version 0 and changes when it
  // arrives. A path of one point watches around that point; an empty path, the whole map (or
  // `versions_from`). Throws std::invalid_argument for a negative or non-finite margin or a
  // non-finite point.
  static TileWatch AlongPath(const grid::ElevationGrid& grid, const std::vector<Eigen::Vector2d>& path,
                             double margin, const TileWatch* versions_from = nullptr);

  // Whether a watched tile's version differs from when the watch was taken.
  bool Changed(const grid::ElevationGrid& grid) const;
  bool whole_map() const { return whole_map_; }
  size_t tile_count() const { return versions_.size(); }

 private:
  bool whole_map_ = true;
  std::map<grid::TileIndex, uint64_t> versions_;  // tile -> version when taken (0: not held)
};

}  // namespace planner_node
}  // namespace terrain
