#include "terrain/service/service_main.h"

#include <chrono>

#include "terrain/core/resources.h"
#include "terrain/core/shutdown.h"

namespace terrain {
namespace service {

std::string DeployPath(const std::string& relative) { return ResourcePath(relative); }

void RunUntilShutdown(double progress_period_s, const std::function<void()>& step,
                      const std::function<void()>& progress) {
  const auto period = std::chrono::duration<double>(progress_period_s);
  auto last_progress = std::chrono::steady_clock::now();
  while (!ShutdownRequested()) {
    step();
    const auto now = std::chrono::steady_clock::now();
    if (progress && progress_period_s > 0 && now - last_progress >= period) {
      last_progress = now;
      progress();
    }
  }
}

void AddServiceOptions(CommandLine* cli, const std::string& default_config) {
  cli->AddOption("config", "FILE", "service options (protobuf text)", default_config);
  cli->AddOption("domain", "ID", "DDS domain id (overrides the options and TERRAIN_DDS_DOMAIN)");
  cli->AddOption("security", "DIR",
                 "DDS Security directory of this host (deploy/security/make-security.sh OUTDIR/<host>; "
                 "overrides the options and TERRAIN_DDS_SECURITY)");
  cli->AddFlag("print-config", "print the effective options and exit");
}

}  // namespace service
}  // namespace terrain
