#pragma once
// The planner node tests' map (shared by the in-process and the multi-process test).
#include "terrain/elevation_grid/elevation_grid.h"

namespace terrain {
namespace testing {

// 6 m x 4.5 m from the origin: a lawn (grass, x 1.5..4.5 m, y 0.6..3.9 m) between start
// (0.5, 2.25) and goal (5.5, 2.25), pavement around it; heights 5 mm sin(5 x) [m].
void FillLawnGrid(grid::ElevationGrid* grid);

}  // namespace testing
}  // namespace terrain
