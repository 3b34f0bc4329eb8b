// terrain: offline tools of the terrain-semantics pipeline (`terrain <subcommand> --help`).
#include <vector>

#include "subcommands.h"
#include "terrain/core/subcommands.h"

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
      {"latency", "frame -> labelled tile latency of the running pipeline, per stage, live", &RunLatency},
      {"digest", "content digests of an octree and a grid snapshot (did two runs build the same map?)",
       &RunDigest},
  };
  return kAll;
}

}  // namespace cli
}  // namespace terrain

int main(int argc, char** argv) {
  const terrain::SubcommandTool tool{
      "terrain", "Offline tools of the terrain-semantics mapping and planning pipeline.", false};
  return terrain::RunSubcommands(tool, terrain::cli::AllSubcommands(), argc, argv);
}
