// terrain-planner: answers plan requests (terrain/plan_request) with plans (terrain/plan_result)
// on the grid published by terrain-grid (terrain/grid_tiles): A* with terrain-class costs
// guiding RRT-Connect over the full hexapod state.
#include <iostream>
#include <thread>

#include "services/planner/planner_service_options.pb.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_node/grid_client.h"
#include "terrain/planner_node/planner_node.h"
#include "terrain/robot/robot.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/service_main.h"

int main(int argc, char** argv) {
  terrain::CommandLine cli("terrain-planner",
                           "Plans for terrain/plan_request on the grid of terrain/grid_tiles and "
                           "publishes terrain/plan_result and terrain/plan_progress.");
  terrain::service::AddServiceOptions(&cli, terrain::service::DeployPath("config/planner.pbtxt"));
  cli.AddOption("replica", "I/N", "this replica's index and the replica count, e.g. 0/2 (replica.index/count)");
  cli.AddOption("kept-results", "N", "results kept for late clients, newest first (kept_results)");
  cli.AddOption("peer-timeout", "S", "a replica silent this long is dead; its requests are taken over [s] (replica.peer_timeout_s)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::planner::PlannerServiceOptions options;
  if (auto code = terrain::service::LoadServiceOptions(cli, &options)) return *code;
  try {
    if (cli.Has("replica")) {
      int index = 0, count = 1;
      char tail = 0;
      if (std::sscanf(cli.Get("replica").c_str(), "%d/%d%c", &index, &count, &tail) != 2 || count < 1 || index < 0 ||
          index >= count) {
        std::cerr << "terrain-planner: --replica must be I/N with 0 <= I < N, got '" << cli.Get("replica") << "'\n";
        return 2;
      }
      options.mutable_replica()->set_index(index);
      options.mutable_replica()->set_count(count);
    }
    if (cli.Has("peer-timeout")) options.mutable_replica()->set_peer_timeout_s(cli.GetDouble("peer-timeout"));
    if (cli.Has("kept-results")) options.set_kept_results(static_cast<int32_t>(cli.GetInt("kept-results")));
    terrain::planner_node::ValidateServiceOptions(options);
    terrain::InstallShutdownHandler();
    const std::string robot_path = options.robot_description().empty()
                                       ? terrain::service::DeployPath("robots/messor2.pbtxt")
                                       : options.robot_description();
    const terrain::robot::Robot robot = terrain::robot::Robot::Load(robot_path);
    terrain::log::Info("planner") << "robot " << robot.description().name() << "; training the feasibility predictor";
    const terrain::planner::PlanningSession session(options.planner(), robot, options.area_margin(), options.rrt());
    terrain::transport::Participant participant(options.transport());
    terrain::service::ServiceStatus status;
    terrain::service::HeartbeatPublisher heartbeat(
        participant, terrain::planner_node::kServiceName, status,
        std::chrono::milliseconds(static_cast<int64_t>(options.replica().heartbeat_period_s() * 1000.0)));
    terrain::grid_node::GridClient grid(participant, options.grid());
    terrain::planner_node::PlannerNode node(participant, options, session, grid.grid(), status, [&grid] {
      const terrain::grid_node::MapCompleteness c = grid.Completeness();
      terrain::planner_node::MapProgress p;
      p.tile_samples = grid.stats().received;
      p.announced = c.announced;
      p.complete = c.complete();
      p.tiles = c.tiles;
      p.announced_tiles = c.announced_tiles;
      return p;
    });
    status.SetState(terrain::msg::system::SERVICE_RUNNING);
    terrain::log::Info("planner") << "ready (replica " << options.replica().index() << "/" << options.replica().count() << ")";
    terrain::service::RunUntilShutdown(0, [] { std::this_thread::sleep_for(std::chrono::milliseconds(50)); });
    terrain::log::Info("planner") << "stopping after " << node.answered() << " answered requests ("
                                  << node.taken_over() << " taken over from dead replicas)";
    return 0;
  } catch (const std::exception& e) {
    terrain::log::Error("planner") << e.what();
    return 1;
  }
}
