// terrain config: check an options file against a component's options message, or print
// a message's fields with their defaults.
#include <iostream>
#include <memory>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/message.h>

#include "subcommands.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"

// The option messages linked into this tool (their descriptors register themselves).
#include "common/config/logging_options.pb.h"
#include "common/robot/robot_description.pb.h"
#include "common/transport/transport_options.pb.h"
#include "services/planner/planner_service_options.pb.h"
#include "services/pose_bridge/lib/pose_bridge_options.pb.h"

namespace terrain {
namespace cli {
namespace {

std::unique_ptr<google::protobuf::Message> NewMessage(const std::string& full_name) {
  const auto* descriptor =
      google::protobuf::DescriptorPool::generated_pool()->FindMessageTypeByName(full_name);
  if (descriptor == nullptr) {
    throw std::invalid_argument("unknown options message '" + full_name +
                                "' (e.g. terrain.transport.TransportOptions)");
  }
  const auto* prototype =
      google::protobuf::MessageFactory::generated_factory()->GetPrototype(descriptor);
  return std::unique_ptr<google::protobuf::Message>(prototype->New());
}

}  // namespace

int RunConfig(int argc, const char* const* argv) {
  // Keep the linker from dropping the option messages this tool knows.
  (void)terrain::transport::TransportOptions::descriptor();
  (void)terrain::config::LoggingOptions::descriptor();
  (void)terrain::robot::RobotDescription::descriptor();
  (void)terrain::pose_bridge::PoseBridgeOptions::descriptor();
  (void)terrain::planner::PlannerServiceOptions::descriptor();
  (void)terrain::planner::ClassPolicy::descriptor();

  CommandLine cli(argv[0],
                  "Validates a protobuf text options file (exit 1 with file:line:column and the "
                  "field on error), or prints the effective options of a message.");
  cli.AddOption("message", "NAME", "options message, e.g. terrain.transport.TransportOptions");
  cli.AddFlag("print", "print the options (the file's, or the defaults) as text");
  cli.AllowPositional("[FILE]", "options file in protobuf text format");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  auto options = NewMessage(cli.Get("message"));
  if (!cli.positional().empty()) {
    const std::string path = cli.positional().front();
    try {
      config::LoadTextFile(path, options.get());
    } catch (const config::ConfigError& e) {
      std::cerr << e.what() << "\n";
      return 1;
    }
    if (!cli.Flag("print")) std::cout << path << ": ok\n";
  } else {
    config::Validate(*options, "<defaults>");
  }
  if (cli.Flag("print") || cli.positional().empty()) std::cout << config::ToText(*options);
  return 0;
}

}  // namespace cli
}  // namespace terrain
