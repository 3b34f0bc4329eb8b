#pragma once
// The planner node tests' map (shared by the in-process and the multi-process test).
#include <cstddef>

#include "terrain/elevation_grid/elevation_grid.h"

namespace terrain {
namespace testing {

// 6 m x 4.5 m from the origin: a lawn (grass, x 1.5..4.5 m, y 0.6..3.9 m) between start
// (0.5, 2.25) and goal (5.5, 2.25), pavement around it; heights 5 mm sin(5 x) [m].
void FillLawnGrid(grid::ElevationGrid* grid);

// 6 m x 4.5 m from the origin of flat pavement, split by a wall 1 m high (x 2.8..3.2 m, class
// wall) whose only gap, 0.8 m wide, is at y 1.85..2.65 m; start (0.5, 2.25), goal (5.5, 2.25).
void FillPassageGrid(grid::ElevationGrid* grid);
// Puts a person (a disc of radius 0.3 m, 1.7 m tall: with a bag) in the middle of the gap, or takes
// them away (the pavement again). Returns the number of cells changed.
size_t SetPersonInPassage(grid::ElevationGrid* grid, bool present);

}  // namespace testing
}  // namespace terrain
