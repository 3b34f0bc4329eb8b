// terrain render: pictures of a grid in the raster exchange format (a `terrain grid` output or
// a simulator's gt/ folder): class map with legend, elevation map with colour bar, spherical
// variance over a robot-body patch, with plan paths (and footholds) drawn on them.
//   terrain render --grid GRIDDIR [--path plan.json ...] --out DIR
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "common/robot/robot_description.pb.h"
#include "subcommands.h"
#include "terrain/core/resources.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/export.h"
#include "terrain/grid_server/grid_files.h"
#include "terrain/raster/raster.h"

namespace terrain {
namespace cli {

int RunRender(int argc, const char* const* argv) {
  CommandLine cli(argv[0],
                  "Writes DIR/classes.png (class map with legend), DIR/elevation.png (colour bar in "
                  "metres, hillshade) and DIR/spherical_variance.png (omega over a robot-body patch per "
                  "coarse cell) of a raster exchange folder, with the paths of plan JSON files "
                  "(\"path\": [[x, y], ...], optional \"states\"[].\"feet\") drawn on them.");
  cli.AddOption("grid", "GRIDDIR", "raster exchange folder (height.tiff, classes.png, grid.json)");
  cli.AddRepeatedOption("path", "PLAN.json", "plan file whose path (and footholds) are drawn; repeatable");
  cli.AddOption("out", "DIR", "output directory (created)");
  cli.AddOption("robot", "FILE", "robot description for the spherical-variance patch", "messor2.pbtxt");
  cli.AddOption("max-size", "PX", "longer side of the map area [px]", "1200");
  cli.AddOption("crop", "X0,Y0,X1,Y1", "render only this window [m] (e.g. a close-up of the footholds at the start)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (!cli.Has("grid") || !cli.Has("out")) {
    std::cerr << argv[0] << ": --grid GRIDDIR and --out DIR are required\n";
    return 2;
  }
  raster::RasterGrid raster = raster::ReadRaster(cli.Get("grid"));
  if (cli.Has("crop")) {
    double w[4];
    if (std::sscanf(cli.Get("crop").c_str(), "%lf,%lf,%lf,%lf", &w[0], &w[1], &w[2], &w[3]) != 4 ||
        !(w[2] > w[0]) || !(w[3] > w[1])) {
      throw std::invalid_argument("--crop must be X0,Y0,X1,Y1 with X1 > X0 and Y1 > Y0 [m]");
    }
    // The cells of the window, rows still ordered largest y first.
    const raster::Cell lo = raster.CellAt(w[0], w[3]), hi = raster.CellAt(w[2], w[1]);
    const int c0 = std::max(0, lo.col), c1 = std::min(raster.width - 1, hi.col);
    const int r0 = std::max(0, lo.row), r1 = std::min(raster.height - 1, hi.row);
    if (c1 < c0 || r1 < r0) throw std::invalid_argument("--crop window lies outside the grid");
    raster::RasterGrid window;
    window.resolution = raster.resolution;
    window.classes = raster.classes;
    window.origin_x = raster.origin_x + c0 * raster.resolution;
    window.origin_y = raster.origin_y + (raster.height - 1 - r1) * raster.resolution;
    window.Resize(c1 - c0 + 1, r1 - r0 + 1);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const size_t from = raster.Index({r, c}), to = window.Index({r - r0, c - c0});
        window.heights[to] = raster.heights[from];
        window.class_ids[to] = raster.class_ids[from];
      }
    }
    raster = std::move(window);
  }
  grid_server::PlanOverlay overlay;
  for (const std::string& plan : cli.GetAll("path")) grid_server::ReadPlanJson(plan, &overlay);
  grid_server::PictureOptions options;
  options.max_size_px = static_cast<int>(cli.GetInt("max-size"));
  std::string robot = cli.Get("robot");
  if (!std::filesystem::exists(robot)) robot = ResourcePath("robots/" + robot);
  robot::RobotDescription description;
  config::LoadTextFile(robot, &description);
  options.patch_length = description.body().length();
  options.patch_width = description.body().width();
  // The spherical variance needs the grid model: the raster imported into one.
  grid::ElevationGridOptions grid_options;
  grid_options.set_resolution(raster.resolution);
  grid_options.set_catalogue(grid_server::CatalogueForClassNames(raster.classes));
  grid::ElevationGrid grid(grid_options);
  const grid::ElevationGrid* grid_ptr = &grid;
  try {
    grid::ImportRaster(grid, raster);
  } catch (const std::exception& e) {
    log::Warn("render") << "no spherical-variance map: " << e.what();
    grid_ptr = nullptr;
  }
  for (const std::string& f : grid_server::WritePictures(raster, grid_ptr, cli.Get("out"), options, overlay)) {
    std::cout << "wrote " << f << "\n";
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
