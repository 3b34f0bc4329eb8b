#pragma once
// Shared start-up of every service executable (terrain-<service>):
//   --config FILE     protobuf text of the service's options message (validated once)
//   --domain ID       DDS domain (also TERRAIN_DDS_DOMAIN)
//   --security DIR    DDS Security directory of this host (also TERRAIN_DDS_SECURITY)
//   --print-config    print the effective options and exit
// The options message must have `transport` (terrain.transport.TransportOptions) and
// `logging` (terrain.config.LoggingOptions) fields, like every *ServiceOptions message.
//
//   terrain::CommandLine cli("terrain-octree", "...");
//   terrain::service::AddServiceOptions(&cli, "deploy/config/octree.pbtxt");
//   if (!cli.Parse(argc, argv)) return cli.exit_code();
//   OctreeServiceOptions options;
//   if (auto code = terrain::service::LoadServiceOptions(cli, &options)) return *code;
#include <functional>
#include <iostream>
#include <optional>
#include <string>

#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/transport/participant.h"

namespace terrain {
namespace service {

// The main loop of a service: calls `step` (one round of work; it may block briefly or sleep)
// until a shutdown is requested (SIGINT / SIGTERM, terrain/core/shutdown.h), and `progress`
// every progress_period_s [s] (0: never) - the "N frames integrated, ..." log lines.
void RunUntilShutdown(double progress_period_s, const std::function<void()>& step,
                      const std::function<void()>& progress = {});

// Path of an installed resource (terrain/core/resources.h), e.g. "config/grid.pbtxt".
std::string DeployPath(const std::string& relative);

void AddServiceOptions(CommandLine* cli, const std::string& default_config);

// Loads --config into `options`, applies --domain / TERRAIN_DDS_DOMAIN, --security /
// TERRAIN_DDS_SECURITY and --log-level.
// Returns an exit code when the program should stop now (printed config: 0; bad file: 1).
template <typename OptionsT>
std::optional<int> LoadServiceOptions(const CommandLine& cli, OptionsT* options) {
  const std::string path = cli.GetOr("config", "");
  try {
    if (!path.empty()) config::LoadTextFile(path, options);
    config::Validate(*options, path.empty() ? "<defaults>" : path);
    *options->mutable_transport() = transport::WithEnvironmentOverrides(options->transport());
    if (cli.Has("domain")) options->mutable_transport()->set_domain_id(static_cast<int>(cli.GetInt("domain")));
    if (cli.Has("security")) options->mutable_transport()->set_security_dir(cli.Get("security"));
    if (!cli.Has("log-level") && std::getenv("TERRAIN_LOG_LEVEL") == nullptr) {
      log::SetLevel(log::ParseLevel(options->logging().level()));
    }
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  if (cli.Flag("print-config")) {
    std::cout << config::ToText(*options);
    return 0;
  }
  return std::nullopt;
}

}  // namespace service
}  // namespace terrain
