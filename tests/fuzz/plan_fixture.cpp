#include "plan_fixture.h"

#include <cmath>
#include <memory>

#include "fuzz_support.h"
#include "services/planner/planner_service_options.pb.h"
#include "terrain/config/options_file.h"
#include "terrain/robot/robot.h"

namespace terrain {
namespace fuzz {

const PlanFixture& Planner() {
  static const PlanFixture* fixture = [] {
    auto options = config::LoadOptions<planner::PlannerServiceOptions>(SourcePath("deploy/config/planner.pbtxt"));
    // Bounded per input: the fuzzer needs many executions a second, not good plans.
    options.mutable_rrt()->set_time_limit(0.05);                   // [s]
    options.mutable_rrt()->mutable_rrt()->set_time_limit(0.02);   // [s]
    options.mutable_planner()->mutable_feasibility()->set_training_samples(500);
    static const robot::Robot robot = robot::Robot::Load(SourcePath("deploy/robots/messor2.pbtxt"));
    static grid::ElevationGrid grid(options.grid());
    const auto& catalogue = grid.catalogue();
    const uint8_t pavement = catalogue.IdOf("pavement");
    const uint8_t grass = catalogue.IdOf("grass");
    const uint8_t wall = catalogue.IdOf("wall");
    const int n = static_cast<int>(1.2 / grid.resolution());
    for (int iy = 0; iy < n; ++iy) {
      for (int ix = 0; ix < n; ++ix) {
        const double x = grid.CellCentreX(ix), y = grid.CellCentreY(iy);
        uint8_t label = pavement;
        float height = 0.0f;  // [m]
        if (x > 0.5 && x < 0.7) label = grass;
        if (x > 0.9 && x < 1.0 && y > 0.2 && y < 0.4) {
          label = wall;
          height = 0.5f;
        }
        grid.SetCell({ix, iy}, height, label);
      }
    }
    static const planner::PlanningSession session(options.planner(), robot, options.area_margin(), options.rrt());
    return new PlanFixture{grid, session, catalogue};
  }();
  return *fixture;
}

planner::PlanReport PlanAndCheck(const planner::PlanQuery& query) {
  const PlanFixture& f = Planner();
  planner::PlanReport report = f.session.Plan(f.grid, query);
  if (report.id != query.id) __builtin_trap();
  if (report.status == planner::PlanStatus::kOk) {
    for (const auto& p : report.path) {
      if (!p.allFinite()) __builtin_trap();
    }
    for (const auto& step : report.steps) {
      const auto& b = step.state.body;
      if (!std::isfinite(b.x) || !std::isfinite(b.y) || !std::isfinite(b.z)) __builtin_trap();
    }
  }
  (void)planner::PlanToJson(report, f.catalogue);
  return report;
}

}  // namespace fuzz
}  // namespace terrain
