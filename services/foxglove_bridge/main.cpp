// terrain-foxglove-bridge: a Foxglove WebSocket protocol server (foxglove.websocket.v1) for the
// live operator view. Subscribes the pipeline's topics and serves them in Foxglove's schemas
// (/grid, /plan, /plan_progress, /tf, /camera, /log) and the project's own topics raw (cdr);
// goals published by a client on /goal become plan requests. services/foxglove_bridge/README.md.
//   terrain-foxglove-bridge [--config deploy/config/foxglove_bridge.pbtxt] [--port N] [--address A]
#include <chrono>
#include <iostream>
#include <memory>
#include <thread>

#include "services/foxglove_bridge/foxglove_bridge_options.pb.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/foxglove_bridge_node/bridge_node.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/service_main.h"

int main(int argc, char** argv) {
  terrain::CommandLine cli(
      "terrain-foxglove-bridge",
      "Serves the live map, plans, camera and service health to Foxglove over the Foxglove "
      "WebSocket protocol, and turns goals published by a client into plan requests.");
  terrain::service::AddServiceOptions(&cli,
                                      terrain::service::DeployPath("config/foxglove_bridge.pbtxt"));
  cli.AddOption("port", "N",
                "TCP port of the WebSocket server (0 = ephemeral; overrides server.port)");
  cli.AddOption("address", "A",
                "bind address (overrides server.address; 0.0.0.0 opens it to the LAN)");
  cli.AddFlag("no-camera",
              "do not subscribe to terrain/frames (camera.enabled false): on a workstation the "
              "frames then stay off the robot link");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::foxglove_bridge::FoxgloveBridgeOptions options;
  if (auto code = terrain::service::LoadServiceOptions(cli, &options)) return *code;
  try {
    if (cli.Has("port"))
      options.mutable_server()->set_port(static_cast<int32_t>(cli.GetInt("port")));
    if (cli.Has("address")) options.mutable_server()->set_address(cli.Get("address"));
    if (cli.Has("no-camera")) options.mutable_camera()->set_enabled(false);
    terrain::config::Validate(options, "command line");
    // Fail on a bad raw_topics before any DDS entity exists.
    const bool raw_topics =
        !terrain::foxglove_bridge_node::SelectRawTopics(options.raw_topics()).empty();
    terrain::InstallShutdownHandler();
    // Two participants in this process (typed and raw): no intraprocess delivery between them
    // (participant.h says why: a use after free in Fast DDS 2.9.1 at shutdown).
    terrain::transport::DisableIntraprocessDelivery();
    terrain::transport::Participant participant(options.transport());
    // Raw and typed access to one type must not share a participant (raw_topic.h).
    std::unique_ptr<terrain::transport::Participant> raw;
    if (raw_topics) raw = std::make_unique<terrain::transport::Participant>(options.transport());
    terrain::service::ServiceStatus status;
    terrain::service::HeartbeatPublisher heartbeat(participant, "terrain-foxglove-bridge", status,
                                                   std::chrono::seconds(1));
    terrain::foxglove_bridge_node::BridgeNode node(participant, raw.get(), options, status);
    status.SetState(terrain::msg::system::SERVICE_RUNNING);
    terrain::log::Info("foxglove") << "running on domain " << participant.domain_id() << ", ws://"
                                   << options.server().address() << ":" << node.port();
    std::cout << "terrain-foxglove-bridge ready on port " << node.port() << std::endl;
    auto next_status = std::chrono::steady_clock::now();
    const auto status_period = std::chrono::duration<double>(options.status_period_s());
    terrain::service::RunUntilShutdown(
        options.logging().progress_period_s(),
        [&] {
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
          if (std::chrono::steady_clock::now() >= next_status) {
            node.UpdateStatus();
            next_status +=
                std::chrono::duration_cast<std::chrono::steady_clock::duration>(status_period);
          }
        },
        [&] {
          const auto s = node.core().stats();
          terrain::log::Info("foxglove")
              << s.server.clients << " clients, " << s.server.messages_sent << " messages sent ("
              << s.server.bytes_sent << " bytes), " << s.server.messages_dropped << " dropped, "
              << s.tiles << " tiles, " << s.plans << " plans, " << s.goals_sent << " goals sent";
        });
    status.SetState(terrain::msg::system::SERVICE_STOPPING);
    node.UpdateStatus();
    node.Shutdown();
    terrain::log::Info("foxglove") << "stopped";
    return 0;
  } catch (const std::exception& e) {
    terrain::log::Error("foxglove") << e.what();
    return 1;
  }
}
