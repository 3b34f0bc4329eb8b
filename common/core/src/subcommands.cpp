#include "terrain/core/subcommands.h"

#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"

namespace terrain {
namespace {

void PrintUsage(const SubcommandTool& tool, const std::vector<Subcommand>& subcommands,
                std::ostream& out) {
  out << "Usage: " << tool.program << " <subcommand> [options]   (" << tool.program
      << " <subcommand> --help)\n\n"
      << tool.description << "\n\nSubcommands:\n";
  for (const Subcommand& sub : subcommands) {
    const std::string name = "  " + sub.name;
    out << name << std::string(name.size() < 12 ? 12 - name.size() : 1, ' ') << sub.summary << "\n";
  }
  out << "\nOptions: --help, --version\n";
}

}  // namespace

int RunSubcommands(const SubcommandTool& tool, const std::vector<Subcommand>& subcommands, int argc,
                   char** argv) {
  log::InitFromEnvironment();
  if (argc < 2) {
    PrintUsage(tool, subcommands, std::cerr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    PrintUsage(tool, subcommands, std::cout);
    return 0;
  }
  if (name == "--version" || name == "version") {
    std::cout << (tool.version_names_program ? tool.program + " " : "") << VersionString() << "\n";
    return 0;
  }
  for (const Subcommand& sub : subcommands) {
    if (sub.name != name) continue;
    const std::string program = tool.program + " " + name;
    std::vector<const char*> args{program.c_str()};
    for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
    try {
      return sub.run(static_cast<int>(args.size()), args.data());
    } catch (const std::exception& e) {
      std::cerr << program << ": error: " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << tool.program << ": unknown subcommand '" << name << "'\n";
  PrintUsage(tool, subcommands, std::cerr);
  return 2;
}

}  // namespace terrain
