#pragma once
// The planner set-up shared by the plan fuzz targets: terrain-planner's options
// (deploy/config/planner.pbtxt) with short RRT time limits, the Messor II description and a
// tiny map (1.2 m x 1.2 m: pavement, a grass strip, a wall block) so one plan takes
// milliseconds.
#include "terrain/classes/catalogue.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/planner/planning_session.h"

namespace terrain {
namespace fuzz {

struct PlanFixture {
  const grid::ElevationGrid& grid;
  const planner::PlanningSession& session;
  const classes::Catalogue& catalogue;
};

// Built on first use (trains the feasibility predictor once).
const PlanFixture& Planner();

// Plans `query` and checks the report's invariants (a status, a finite path when ok, the
// request's id); traps on a violation.
planner::PlanReport PlanAndCheck(const planner::PlanQuery& query);

}  // namespace fuzz
}  // namespace terrain
