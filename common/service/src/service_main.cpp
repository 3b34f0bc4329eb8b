#include "terrain/service/service_main.h"

#include "terrain/core/resources.h"

namespace terrain {
namespace service {

std::string DeployPath(const std::string& relative) { return ResourcePath(relative); }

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
