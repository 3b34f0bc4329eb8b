#include "terrain/testing/planner_samples.h"

#include <cmath>
#include <cstddef>

#include "terrain/classes/catalogue.h"

namespace terrain {
namespace testing {

void FillLawnGrid(grid::ElevationGrid* grid) {
  namespace oc = classes::outdoor;
  const int nx = static_cast<int>(6.0 / grid->resolution());
  const int ny = static_cast<int>(4.5 / grid->resolution());
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      const double x = grid->CellCentreX(ix), y = grid->CellCentreY(iy);
      const bool lawn = x > 1.5 && x < 4.5 && y > 0.6 && y < 3.9;
      grid->SetCell({ix, iy}, static_cast<float>(0.005 * std::sin(5 * x)),
                    lawn ? oc::kGrass : oc::kPavement);
    }
  }
}

namespace {
constexpr double kPassageWidth = 6.0, kPassageDepth = 4.5;                                   // [m]
constexpr double kWallX0 = 2.8, kWallX1 = 3.2;                                               // [m]
constexpr double kGapY0 = 1.85, kGapY1 = 2.65;                                               // [m]
constexpr double kPersonX = 3.0, kPersonY = 2.25, kPersonRadius = 0.3, kPersonHeight = 1.7;  // [m]
}  // namespace

void FillPassageGrid(grid::ElevationGrid* grid) {
  namespace oc = classes::outdoor;
  const int nx = static_cast<int>(kPassageWidth / grid->resolution());
  const int ny = static_cast<int>(kPassageDepth / grid->resolution());
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      const double x = grid->CellCentreX(ix), y = grid->CellCentreY(iy);
      const bool wall = x > kWallX0 && x < kWallX1 && (y < kGapY0 || y > kGapY1);
      grid->SetCell({ix, iy}, wall ? 1.0f : 0.0f, wall ? oc::kWall : oc::kPavement);
    }
  }
}

size_t SetPersonInPassage(grid::ElevationGrid* grid, bool present) {
  namespace oc = classes::outdoor;
  size_t changed = 0;
  const int i0 = static_cast<int>((kPersonX - kPersonRadius) / grid->resolution()) - 1;
  const int i1 = static_cast<int>((kPersonX + kPersonRadius) / grid->resolution()) + 1;
  const int j0 = static_cast<int>((kPersonY - kPersonRadius) / grid->resolution()) - 1;
  const int j1 = static_cast<int>((kPersonY + kPersonRadius) / grid->resolution()) + 1;
  for (int iy = j0; iy <= j1; ++iy) {
    for (int ix = i0; ix <= i1; ++ix) {
      const double dx = grid->CellCentreX(ix) - kPersonX, dy = grid->CellCentreY(iy) - kPersonY;
      if (dx * dx + dy * dy > kPersonRadius * kPersonRadius) continue;
      if (grid->SetCell({ix, iy}, present ? static_cast<float>(kPersonHeight) : 0.0f,
                        oc::kPavement))
        ++changed;
    }
  }
  return changed;
}

}  // namespace testing
}  // namespace terrain
