#pragma once
// The coarse cost map the A* searches (paper section 5): one cell per 9 cm coarse cell of the
// elevation grid over the planning area, with what eq. 11 needs — max height under the body,
// spherical variance of a body-sized patch, class probabilities by voting (eq. 4) — and what
// the feasibility predictor and the class policy use.
#include <array>
#include <cstdint>
#include <vector>

#include "services/planner/lib/planner_options.pb.h"
#include "terrain/classes/catalogue.h"
#include "terrain/elevation_grid/elevation_grid.h"

namespace terrain {
namespace planner {

struct CostCell {
  bool known = false;            // enough known fine cells under the body window
  float max_height = NAN;        // coarse cell max height [m]
  float body_max_height = NAN;   // max height under the body window [m]
  float body_height_range = NAN; // max - min of the coarse heights under the body window [m]
  float omega = NAN;             // spherical variance of the body patch (NaN: no triangle)
  float slope = NAN;             // ground slope from the body window's heights [rad]
  bool non_negotiable = false;   // a non-negotiable class under the body window
  std::array<float, grid::kMaxClasses> probabilities{};  // eq. 4 of the coarse cell
};

class CostMap {
 public:
  // Builds the map over [min_x, max_x) x [min_y, max_y) [m] (snapped outward to coarse cells)
  // from one consistent View of the grid. `body_size` [m]: side of the body window.
  // Throws std::invalid_argument for an empty / non-finite box or one over 4e6 coarse cells.
  static CostMap Build(const grid::ElevationGrid& grid, double min_x, double min_y, double max_x,
                       double max_y, double body_size, const PlannerOptions& options);

  int size_x() const { return size_x_; }
  int size_y() const { return size_y_; }
  double resolution() const { return resolution_; }  // [m]
  double origin_x() const { return origin_x_; }      // lower-left corner [m]
  double origin_y() const { return origin_y_; }
  int window() const { return window_; }             // body window side [coarse cells]
  const classes::Catalogue& catalogue() const { return *catalogue_; }

  bool InBounds(int cx, int cy) const { return cx >= 0 && cy >= 0 && cx < size_x_ && cy < size_y_; }
  const CostCell& at(int cx, int cy) const { return cells_[static_cast<size_t>(cy) * size_x_ + cx]; }
  // Cell containing (x, y) [m]; may be out of bounds.
  void CellOf(double x, double y, int* cx, int* cy) const;
  double CentreX(int cx) const { return origin_x_ + (cx + 0.5) * resolution_; }
  double CentreY(int cy) const { return origin_y_ + (cy + 0.5) * resolution_; }

 private:
  int size_x_ = 0, size_y_ = 0, window_ = 1;
  double resolution_ = 0.09, origin_x_ = 0, origin_y_ = 0;
  const classes::Catalogue* catalogue_ = nullptr;
  std::vector<CostCell> cells_;
};

// Features of one transition between neighbouring coarse cells, as the feasibility predictor
// sees them: step height [m], slope at the destination [rad], height range under the body at
// the destination [m].
struct TransitionFeatures {
  double step = 0;
  double slope = 0;
  double body_range = 0;
};
TransitionFeatures FeaturesOf(const CostCell& from, const CostCell& to);

}  // namespace planner
}  // namespace terrain
