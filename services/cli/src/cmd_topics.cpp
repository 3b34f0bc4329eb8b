// terrain topics: the system's DDS topics with their types and QoS profiles.
#include <iomanip>
#include <iostream>

#include "subcommands.h"
#include "terrain/core/command_line.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace cli {

int RunTopics(int argc, const char* const* argv) {
  CommandLine cli(argv[0], "Lists the DDS topics of the pipeline (profiles: deploy/dds/profiles.xml).");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  std::cout << std::left << std::setw(30) << "TOPIC" << std::setw(38) << "TYPE" << std::setw(16)
            << "QOS PROFILE" << "KEYED\n";
  for (const auto& t : transport::AllTopics()) {
    std::cout << std::left << std::setw(30) << t.name << std::setw(38) << t.type_name
              << std::setw(16) << t.qos_profile << (t.keyed ? "yes" : "no") << "\n";
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
