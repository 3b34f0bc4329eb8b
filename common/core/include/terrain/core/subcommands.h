#pragma once
// The dispatcher of a tool made of subcommands (`terrain`, `terrain-recorder`): usage with the
// list of subcommands, --help / --version, and the one place where an exception a subcommand
// throws becomes "<tool> <subcommand>: error: <what>" and exit code 1.
#include <string>
#include <vector>

namespace terrain {

struct Subcommand {
  std::string name;
  std::string summary;  // one line for the usage
  // Takes the arguments after the name (argv[0] is "<tool> <name>"); returns the exit code.
  int (*run)(int argc, const char* const* argv);
};

struct SubcommandTool {
  std::string program;                 // "terrain"
  std::string description;             // one paragraph for the usage
  bool version_names_program = false;  // --version prints "<program> <version>", else "<version>"
};

// Runs the subcommand argv[1] with the arguments after it. Exit codes: the subcommand's; 1 when
// it throws; 0 for --help / --version; 2 for no or an unknown subcommand (usage on stderr).
int RunSubcommands(const SubcommandTool& tool, const std::vector<Subcommand>& subcommands, int argc,
                   char** argv);

}  // namespace terrain
