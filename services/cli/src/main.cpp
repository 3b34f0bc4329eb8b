// terrain: offline tools of the terrain-semantics pipeline (`terrain <subcommand> --help`).
#include <iostream>
#include <string>

#include "subcommands.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"

namespace terrain {
namespace cli {

const std::vector<Subcommand>& AllSubcommands() {
  static const std::vector<Subcommand> kAll = {
      {"config", "check an options file, or print a component's options with their defaults",
       &RunConfig},
      {"topics", "list the system's DDS topics, types and QoS profiles", &RunTopics},
      {"sim", "render a simulated RGB-D dataset (TUM layout + ground truth) of a scene preset",
       &RunSim},
      {"ate", "absolute (and relative) trajectory error of an estimate against ground truth",
       &RunAte},
      {"plan", "plan a path on a grid directory (A* with terrain-class costs) and write the JSON plan",
       &RunPlan},
      {"request", "send a plan request to terrain-planner over DDS and write the JSON plan", &RunRequest},
      {"map", "build the semantic octree of a dataset offline (octree.ot/.bt, ground plane, block features)",
       &RunMap},
      {"train", "train the terrain classifier (RT, SVM, CRF theta) on labelled map directories",
       &RunTrain},
      {"classify", "label a map directory in place with a trained classifier model", &RunClassify},
      {"eval", "accuracy, precision / recall and confusion of SVM, RT and RT+CRF on labelled maps",
       &RunEval},
      {"grid", "fine elevation grid of a map directory or OctoMap, exported as height.tiff/classes.png/grid.json + PCD",
       &RunGrid},
      {"render", "pictures of a grid folder: class map, elevation, spherical variance, plan paths",
       &RunRender},
      {"compare", "compare a grid folder with ground truth: coverage, height RMSE, label agreement",
       &RunCompare},
      {"status", "list the services running on the DDS domain (heartbeats)", &RunStatus},
      {"digest", "content digests of an octree and a grid snapshot (did two runs build the same map?)",
       &RunDigest},
  };
  return kAll;
}

}  // namespace cli
}  // namespace terrain

namespace {

void PrintUsage(std::ostream& out) {
  out << "Usage: terrain <subcommand> [options]   (terrain <subcommand> --help)\n\n"
         "Offline tools of the terrain-semantics mapping and planning pipeline.\n\n"
         "Subcommands:\n";
  for (const auto& sub : terrain::cli::AllSubcommands()) {
    std::string name = "  " + sub.name;
    out << name << std::string(name.size() < 12 ? 12 - name.size() : 1, ' ') << sub.summary
        << "\n";
  }
  out << "\nOptions: --help, --version\n";
}

}  // namespace

int main(int argc, char** argv) {
  terrain::log::InitFromEnvironment();
  if (argc < 2) {
    PrintUsage(std::cerr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    PrintUsage(std::cout);
    return 0;
  }
  if (name == "--version" || name == "version") {
    std::cout << terrain::VersionString() << "\n";
    return 0;
  }
  for (const auto& sub : terrain::cli::AllSubcommands()) {
    if (sub.name != name) continue;
    const std::string program = "terrain " + name;
    std::vector<const char*> args;
    args.push_back(program.c_str());
    for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
    try {
      return sub.run(static_cast<int>(args.size()), args.data());
    } catch (const std::exception& e) {
      std::cerr << program << ": error: " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << "terrain: unknown subcommand '" << name << "'\n";
  PrintUsage(std::cerr);
  return 2;
}
