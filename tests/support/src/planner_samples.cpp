#include "terrain/testing/planner_samples.h"

#include <cmath>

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

}  // namespace testing
}  // namespace terrain
