// terrain sim: render a simulated RGB-D dataset of a scene preset (TUM layout, labels,
// camera.json, gt/ rasters with start and goal), and optionally preview pictures.
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "common/sim/sim_options.pb.h"
#include "subcommands.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/sim/simulator.h"

namespace terrain {
namespace cli {

int RunSim(int argc, const char* const* argv) {
  (void)terrain::sim::SimOptions::descriptor();  // `terrain config --message terrain.sim.SimOptions`
  CommandLine cli(argv[0],
                  "Renders a simulated RGB-D dataset of a scene preset (campus, park, plaza, lab) in "
                  "the TUM RGB-D layout with labels/, camera.json and the top-down ground truth in gt/.");
  cli.AddOption("scene", "NAME", "campus, park, plaza, lab or passage (default: the options' scene)");
  cli.AddOption("seed", "N", "seed of layout, colours, lighting and noise");
  cli.AddOption("frames", "N", "number of frames (0 = cover the planning area every `step` m)");
  cli.AddOption("size-x", "M", "world size along x [m] (0 = preset default)");
  cli.AddOption("size-y", "M", "world size along y [m] (0 = preset default)");
  cli.AddOption("lighting", "PRESET", "light and season of outdoor scenes: noon (default), evening, overcast, wet "
                                     "or autumn (world.lighting.preset; other fields via --config)");
  cli.AddOption("sun-elevation", "DEG", "sun elevation above the horizon [deg] (world.lighting.sun_elevation_deg)");
  cli.AddOption("sun-azimuth", "DEG", "sun azimuth from +x, counter-clockwise [deg] (world.lighting.sun_azimuth_deg)");
  cli.AddOption("threads", "N", "rendering threads (0 = all)");
  cli.AddOption("config", "FILE", "terrain.sim.SimOptions in protobuf text format");
  cli.AddOption("out", "DIR", "output dataset directory");
  cli.AddOption("pictures", "DIR", "also write sim_<scene>_classes.png and sim_<scene>_rgb.png here");
  cli.AddOption("picture-frame", "N", "frame for the RGB picture (default: nearest to the midpoint of start and goal)");
  cli.AddOption("picture-size", "PX", "longer side of the RGB picture (0 = full frame)", "384");
  cli.AddOption("people", "N", "people walking across the camera's path (moving.people; label 255)");
  cli.AddOption("carts", "N", "carts pushed across the camera's path (moving.carts; label 255)");
  cli.AddOption("blocker-until", "F", "people stand side by side in the passage (scene passage) until this "
                                     "fraction of the walk, then walk away (moving.blocker_until)");
  cli.AddFlag("no-noise", "exact depth and colour (no sensor noise)");
  cli.AddFlag("pictures-only", "write only the pictures, no dataset");
  if (!cli.Parse(argc, argv)) return cli.exit_code();

  sim::SimOptions options;
  if (cli.Has("config")) config::LoadTextFile(cli.Get("config"), &options);
  if (cli.Has("scene")) options.mutable_world()->set_scene(cli.Get("scene"));
  if (cli.Has("seed")) options.mutable_world()->set_seed(static_cast<uint64_t>(cli.GetInt("seed")));
  if (cli.Has("frames")) options.mutable_trajectory()->set_frames(static_cast<int32_t>(cli.GetInt("frames")));
  if (cli.Has("size-x")) options.mutable_world()->set_size_x(cli.GetDouble("size-x"));
  if (cli.Has("size-y")) options.mutable_world()->set_size_y(cli.GetDouble("size-y"));
  if (cli.Has("lighting")) options.mutable_world()->mutable_lighting()->set_preset(cli.Get("lighting"));
  if (cli.Has("sun-elevation")) options.mutable_world()->mutable_lighting()->set_sun_elevation_deg(cli.GetDouble("sun-elevation"));
  if (cli.Has("sun-azimuth")) options.mutable_world()->mutable_lighting()->set_sun_azimuth_deg(cli.GetDouble("sun-azimuth"));
  if (cli.Has("threads")) options.set_threads(static_cast<int32_t>(cli.GetInt("threads")));
  if (cli.Has("people")) options.mutable_moving()->set_people(static_cast<int32_t>(cli.GetInt("people")));
  if (cli.Has("carts")) options.mutable_moving()->set_carts(static_cast<int32_t>(cli.GetInt("carts")));
  if (cli.Has("blocker-until")) options.mutable_moving()->set_blocker_until(cli.GetDouble("blocker-until"));
  if (cli.Flag("no-noise")) options.mutable_camera()->mutable_noise()->set_enabled(false);
  const bool pictures_only = cli.Flag("pictures-only");
  if (!pictures_only && !cli.Has("out")) {
    std::cerr << argv[0] << ": --out DIR is required (or --pictures DIR --pictures-only)\n";
    return 2;
  }
  if (pictures_only && !cli.Has("pictures")) {
    std::cerr << argv[0] << ": --pictures-only needs --pictures DIR\n";
    return 2;
  }

  const auto t0 = std::chrono::steady_clock::now();
  sim::Simulator simulator(options);
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& scene = simulator.scene();
  log::Info("sim") << "scene " << scene.name << " seed " << options.world().seed() << ": "
                   << scene.world->size_x() << " x " << scene.world->size_y() << " m, "
                   << scene.world->primitives().size() << " objects, " << simulator.size()
                   << " frames, built in " << std::fixed << std::setprecision(2) << build_s << " s";

  if (cli.Has("pictures")) {
    const std::filesystem::path dir = cli.Get("pictures");
    std::filesystem::create_directories(dir);
    const std::string stem = "sim_" + scene.name;
    sim::WriteClassMapPng(simulator.GroundTruth(), simulator.catalogue(), (dir / (stem + "_classes.png")).string(), 800);
    // Default: the frame whose camera is nearest to the midpoint of start and goal.
    size_t index = 0;
    if (cli.Has("picture-frame")) {
      index = static_cast<size_t>(cli.GetInt("picture-frame"));
    } else {
      const Eigen::Vector2d mid(0.5 * (scene.start.x + scene.goal.x), 0.5 * (scene.start.y + scene.goal.y));
      double best = 1e18;
      for (size_t i = 0; i < simulator.size(); ++i) {
        const double d = (simulator.trajectory()[i].camera_to_world.translation().head<2>() - mid).norm();
        if (d < best) { best = d; index = i; }
      }
    }
    sim::WriteRgbPng(simulator.RenderFrame(index), (dir / (stem + "_rgb.png")).string(),
                     static_cast<int>(cli.GetInt("picture-size")));
    log::Info("sim") << "pictures in " << dir.string();
  }
  if (pictures_only) return 0;

  const std::string out = cli.Get("out");
  const double period = options.progress_period_s();
  auto last = std::chrono::steady_clock::now();
  const auto start = last;
  const auto stats = sim::WriteDataset(simulator, out, [&](size_t done, size_t total) {
    const auto now = std::chrono::steady_clock::now();
    if (done != total && (period <= 0 || std::chrono::duration<double>(now - last).count() < period)) return;
    last = now;
    const double elapsed = std::chrono::duration<double>(now - start).count();
    const double fps = done / std::max(elapsed, 1e-9);
    log::Info("sim") << "frame " << done << "/" << total << " (" << std::fixed << std::setprecision(0)
                     << 100.0 * done / total << " %), " << std::setprecision(1) << fps << " frames/s, ETA "
                     << std::setprecision(0) << (total - done) / std::max(fps, 1e-9) << " s";
  });
  std::cout << "wrote " << stats.frames << " frames of scene " << scene.name << " to " << out << " in "
            << std::fixed << std::setprecision(1) << stats.total_seconds << " s ("
            << stats.frames / std::max(stats.render_seconds, 1e-9) << " frames/s rendering)\n";
  return 0;
}

}  // namespace cli
}  // namespace terrain
