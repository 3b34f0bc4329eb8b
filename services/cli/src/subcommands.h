#pragma once
// Subcommands of the umbrella `terrain` tool. Each takes the arguments after its name
// (argv[0] is "terrain <name>") and returns the process exit code.
#include <string>
#include <vector>

#include "terrain/core/subcommands.h"

namespace terrain {
namespace cli {

using terrain::Subcommand;  // terrain/core/subcommands.h

int RunConfig(int argc, const char* const* argv);
int RunTopics(int argc, const char* const* argv);
int RunSim(int argc, const char* const* argv);
int RunAte(int argc, const char* const* argv);
int RunPlan(int argc, const char* const* argv);
int RunRequest(int argc, const char* const* argv);
int RunCompare(int argc, const char* const* argv);
int RunMap(int argc, const char* const* argv);
int RunTrain(int argc, const char* const* argv);
int RunClassify(int argc, const char* const* argv);
int RunEval(int argc, const char* const* argv);
int RunGrid(int argc, const char* const* argv);
int RunRender(int argc, const char* const* argv);
int RunStatus(int argc, const char* const* argv);
int RunLatency(int argc, const char* const* argv);
int RunDigest(int argc, const char* const* argv);

// Every subcommand, in the order `terrain --help` lists them.
const std::vector<Subcommand>& AllSubcommands();

}  // namespace cli
}  // namespace terrain
