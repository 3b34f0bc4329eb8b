// terrain-plan-check: checks a JSON plan (`terrain plan` / `terrain request`) against a raster
// grid folder and the robot description with the independent plan checker. Exit status: 0 the
// plan passes, 1 it does not (the reasons on standard output), 2 bad arguments or input.
// Interface: services/planner/README.md, "Checking plans".
#include <exception>
#include <iostream>

#include "terrain/core/resources.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/plan_check/plan_checker.h"
#include "terrain/plan_check/plan_json.h"
#include "terrain/raster/raster.h"

int main(int argc, char** argv) {
  terrain::log::InitFromEnvironment();
  terrain::CommandLine cli("terrain-plan-check",
                           "Checks a JSON plan against a grid folder with the independent plan checker: exit 0 "
                           "when the plan passes, 1 with the reasons when not, 2 on bad input.");
  cli.AddOption("grid", "DIR", "grid folder the plan was made on (height.tiff, classes.png, grid.json)");
  cli.AddOption("plan", "FILE", "JSON plan written by `terrain plan --out` or `terrain request --out`");
  cli.AddOption("robot", "FILE", "robot description (terrain.robot.RobotDescription)",
                terrain::ResourcePath("robots/messor2.pbtxt"));
  cli.AddFlag("json", "print the report as JSON (ok, reasons, findings, ...) instead of text");
  cli.AddOption("position-tolerance", "M", "first / last state this close to the plan's start / goal [m]", "0.05");
  cli.AddOption("yaw-tolerance", "RAD", "and within this heading [rad]", "0.2");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  try {
    if (!cli.Has("grid") || !cli.Has("plan")) throw std::invalid_argument("--grid and --plan are required");
    const auto description = terrain::config::LoadOptions<terrain::robot::RobotDescription>(cli.Get("robot"));
    const terrain::plan_check::PlanFile file = terrain::plan_check::ReadPlanJson(cli.Get("plan"));
    const terrain::plan_check::HeightField terrain =
        terrain::plan_check::HeightField::FromRaster(terrain::raster::ReadRaster(cli.Get("grid")));
    terrain::plan_check::Options options;
    options.position_tolerance = cli.GetDouble("position-tolerance");
    options.yaw_tolerance = cli.GetDouble("yaw-tolerance");
    if (!(options.position_tolerance >= 0) || !(options.yaw_tolerance >= 0)) {
      throw std::invalid_argument("tolerances must be >= 0");
    }
    const terrain::plan_check::Report report =
        terrain::plan_check::CheckPlanFile(description, terrain, file, options);
    if (cli.Flag("json")) {
      std::cout << terrain::plan_check::ReportToJson(report, file.plan.size());
    } else {
      std::cout << cli.Get("plan") << ": " << file.plan.size() << " states, " << report.Summary() << "\n";
    }
    return report.ok() ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "terrain-plan-check: error: " << e.what() << "\n";
    return 2;
  }
}
