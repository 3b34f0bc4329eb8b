// terrain plan: plans on a grid directory (raster exchange format: the simulator's gt/ or the
// output of `terrain grid`) and writes the documented JSON plan.
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>

#include "services/planner/planner_service_options.pb.h"
#include "pose_argument.h"
#include "subcommands.h"
#include "terrain/core/resources.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/elevation_grid/export.h"
#include "terrain/planner/planning_session.h"
#include "terrain/raster/raster.h"

namespace terrain {
namespace cli {

int RunPlan(int argc, const char* const* argv) {
  CommandLine cli(argv[0], "Plans a path on a grid directory (height.tiff, classes.png, grid.json) and "
                           "writes the JSON plan (services/planner/README.md).");
  cli.AddOption("grid", "DIR", "grid directory (raster exchange format; e.g. a dataset's gt/ or `terrain grid` output)");
  cli.AddOption("start", "X,Y,YAW", "start pose [m, m, rad] (default: grid.json's start)");
  cli.AddOption("goal", "X,Y,YAW", "goal pose [m, m, rad] (default: grid.json's goal)");
  cli.AddOption("weights", "FILE", "class policy (terrain.planner.ClassPolicy text) replacing the configured one");
  cli.AddFlag("geometric-only", "geometry only, no class in cost, rejection or gait (method B of the paper's Table 1)");
  cli.AddFlag("semantic-rejection", "with --geometric-only: still reject bushes, trees and walls by their class label");
  cli.AddFlag("coarse-only", "the A* corridor only, no full-state RRT");
  cli.AddOption("config", "FILE", "planner options (terrain.planner.PlannerServiceOptions)",
                ResourcePath("config/planner.pbtxt"));
  cli.AddOption("out", "FILE", "JSON plan (default: standard output)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  planner::PlannerServiceOptions options;
  config::LoadTextFile(cli.Get("config"), &options);
  if (cli.Has("weights")) {
    planner::ClassPolicy policy;
    config::LoadTextFile(cli.Get("weights"), &policy);
    *options.mutable_planner()->mutable_classes() = policy;
  }
  const raster::RasterGrid raster = raster::ReadRaster(cli.Get("grid"));
  grid::ElevationGridOptions grid_options;
  grid_options.set_resolution(raster.resolution);
  grid_options.set_catalogue(options.planner().classes().catalogue());
  grid::ElevationGrid grid(grid_options);
  const size_t cells = grid::ImportRaster(grid, raster);
  log::Info("plan") << "grid " << cli.Get("grid") << ": " << raster.width << " x " << raster.height
                    << " cells of " << raster.resolution << " m, " << cells << " known";
  planner::PlanQuery query;
  query.id = "cli";
  if (cli.Has("start")) query.start = Eigen::Vector3d(ParsePoseArgument("start", cli.Get("start")).data());
  else if (raster.start) query.start = {raster.start->x, raster.start->y, raster.start->yaw};
  else throw std::invalid_argument("no --start and the grid has no start");
  if (cli.Has("goal")) query.goal = Eigen::Vector3d(ParsePoseArgument("goal", cli.Get("goal")).data());
  else if (raster.goal) query.goal = {raster.goal->x, raster.goal->y, raster.goal->yaw};
  else throw std::invalid_argument("no --goal and the grid has no goal");
  query.geometric_only = cli.Flag("geometric-only");
  if (cli.Flag("semantic-rejection")) {
    if (!query.geometric_only) throw std::invalid_argument("--semantic-rejection needs --geometric-only");
    options.mutable_planner()->mutable_astar()->set_semantic_rejection(true);
  }
  query.full_plan = options.full_plan() && !cli.Flag("coarse-only");
  auto last_progress = std::chrono::steady_clock::now();
  query.progress = [&](const rrt::GuidedProgress& p) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_progress < std::chrono::duration<double>(options.logging().progress_period_s())) return;
    last_progress = now;
    log::Info("plan") << "RRT: " << p.distance_covered << " / " << p.total_distance << " m of the A* path, "
                      << p.iterations << " iterations, " << p.replans << " RRT runs";
  };
  const std::string robot_path = options.robot_description().empty()
                                     ? ResourcePath("robots/messor2.pbtxt")
                                     : options.robot_description();
  const robot::Robot robot = robot::Robot::Load(robot_path);
  const planner::PlanningSession session(options.planner(), robot, options.area_margin(), options.rrt());
  if (session.predictor() != nullptr) {
    log::Info("plan") << "feasibility predictor: " << session.predictor()->positives() << " feasible / "
                      << session.predictor()->negatives() << " infeasible training transitions, validation accuracy "
                      << session.predictor()->validation_accuracy();
  }
  const planner::PlanReport report = session.Plan(grid, query);
  const std::string json = planner::PlanToJson(report, grid.catalogue());
  if (cli.Has("out")) {
    std::ofstream out(cli.Get("out"));
    out << json;
    if (!out) throw std::runtime_error("cannot write " + cli.Get("out"));
  } else {
    std::cout << json;
  }
  log::Info("plan") << planner::PlanStatusName(report.status) << ": " << report.statistics.length_m << " m in "
                    << report.planning_time_s << " s (cost map " << report.cost_map_time_s << " s, "
                    << report.astar_expanded << " cells expanded)" << (report.message.empty() ? "" : ": ")
                    << report.message;
  return report.status == planner::PlanStatus::kOk ? 0 : 3;
}

}  // namespace cli
}  // namespace terrain
