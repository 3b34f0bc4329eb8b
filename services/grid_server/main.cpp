// terrain-grid: the grid service. Subscribes terrain/voxel_columns, keeps the 1.5 cm
// elevation grid with labels, publishes changed tiles on terrain/grid_tiles, answers
// terrain/grid_query_request, writes snapshots and pictures.
//   terrain-grid [--config deploy/config/grid.pbtxt] [--pictures DIR] [--snapshot DIR]
#include <chrono>
#include <iostream>

#include "services/grid_server/grid_service_options.pb.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/elevation_grid/export.h"
#include "terrain/grid_node/grid_node.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/service_main.h"

int main(int argc, char** argv) {
  terrain::CommandLine cli("terrain-grid",
                           "Builds the elevation grid with terrain labels from terrain/voxel_columns, "
                           "publishes its tiles on terrain/grid_tiles and answers grid queries.");
  terrain::service::AddServiceOptions(&cli, terrain::service::DeployPath("config/grid.pbtxt"));
  cli.AddOption("pictures", "DIR", "write classes.png, elevation.png, spherical_variance.png into DIR");
  cli.AddOption("pictures-period", "S", "also every S seconds while the grid changes (0 = at shutdown)");
  cli.AddOption("snapshot", "DIR", "snapshot directory (restored at start, written periodically and at shutdown)");
  cli.AddOption("export", "DIR", "at shutdown, export the grid in the raster exchange format (height.tiff, classes.png, grid.json)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::grid::GridServiceOptions options;
  if (auto code = terrain::service::LoadServiceOptions(cli, &options)) return *code;
  try {
    if (cli.Has("pictures")) options.mutable_pictures()->set_directory(cli.Get("pictures"));
    if (cli.Has("pictures-period")) options.mutable_pictures()->set_period_s(cli.GetDouble("pictures-period"));
    if (cli.Has("snapshot")) options.mutable_snapshot()->set_directory(cli.Get("snapshot"));
    terrain::config::Validate(options, "command line");
    terrain::InstallShutdownHandler();
    terrain::transport::Participant participant(options.transport());
    terrain::service::ServiceStatus status;
    terrain::service::HeartbeatPublisher heartbeat(participant, "terrain-grid", status, std::chrono::seconds(1));
    terrain::grid_node::GridNode node(participant, options, status);
    status.SetState(terrain::msg::system::SERVICE_RUNNING);
    terrain::log::Info("grid") << "running on domain " << participant.domain_id() << ", resolution "
                               << node.core().grid_options().resolution() << " m, max robot height "
                               << node.core().grid_options().max_robot_height() << " m";
    std::cout << "terrain-grid ready" << std::endl;
    terrain::service::RunUntilShutdown(
        options.logging().progress_period_s(),
        [&] {
          node.WaitForWork(std::chrono::milliseconds(5));
          node.Process();
        },
        [&] {
          terrain::log::Info("grid") << node.columns_applied() << " column batches applied, "
                                     << node.tiles_published() << " tiles published, "
                                     << node.queries_answered() << " queries answered, "
                                     << node.core().known_cells() << " known cells";
        });
    status.SetState(terrain::msg::system::SERVICE_STOPPING);
    node.Shutdown();
    if (cli.Has("export")) {
      terrain::grid::ExportRasterDir(node.core().grid(), cli.Get("export"));
      terrain::log::Info("grid") << "exported the grid to " << cli.Get("export");
    }
    terrain::log::Info("grid") << "stopped: " << node.columns_applied() << " column batches, "
                               << node.tiles_published() << " tiles published";
    return 0;
  } catch (const std::exception& e) {
    terrain::log::Error("grid") << e.what();
    return 1;
  }
}
