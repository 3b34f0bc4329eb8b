// terrain train: trains the classifier model (Random Trees, RBF-SVM, CRF theta) on the blocks
// and ground-truth labels of labelled map directories (`terrain map` output), offline, with
// the library of terrain-classifier (services/classifier/lib).
//   terrain train --maps MAPDIR... --out MODELDIR [--config classifier_options.pbtxt]
#include <filesystem>
#include <algorithm>
#include <iomanip>
#include <iostream>

#include "services/classifier/lib/classifier_options.pb.h"
#include "classifier_maps.h"
#include "subcommands.h"
#include "terrain/classes/catalogue.h"
#include "terrain/classifier/model.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"

namespace terrain {
namespace cli {

int RunTrain(int argc, const char* const* argv) {
  CommandLine cli("terrain train",
                  "Trains Random Trees, the RBF-SVM baseline and the CRF parameters on labelled "
                  "map directories (blocks.pb of `terrain map`) and writes a model directory.");
  cli.AddRepeatedOption("maps", "MAPDIR", "labelled map directory (several: --maps A B C)");
  cli.AllowPositional("MAPDIR...", "more map directories");
  cli.AddOption("out", "MODELDIR", "output model directory (created)");
  cli.AddOption("config", "FILE", "terrain.classifier.ClassifierOptions in protobuf text format");
  cli.AddOption("seed", "N", "seed of every random choice (default: the options', 42)");
  cli.AddOption("trees", "N", "Random Trees: number of trees (default: the options', 200)");
  cli.AddOption("progress-period", "S", "seconds between progress lines (0 = off)");
  cli.AddOption("layout", "NAME", "feature layout: outdoor (the paper's), indoor, extended or extended/GROUPS "
                                  "(default: the options', outdoor)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const std::vector<std::string> dirs = MapArguments(cli.GetAll("maps"), cli.positional());
  if (dirs.empty() || !cli.Has("out")) {
    std::cerr << "terrain train: give --maps MAPDIR... and --out MODELDIR\n" << cli.Usage();
    return 2;
  }
  classifier::ClassifierOptions options;
  if (cli.Has("config")) options = config::LoadOptions<classifier::ClassifierOptions>(cli.Get("config"));
  if (cli.Has("seed")) options.set_seed(static_cast<uint64_t>(cli.GetInt("seed")));
  if (cli.Has("trees")) options.mutable_random_trees()->set_trees(static_cast<int>(cli.GetInt("trees")));
  if (cli.Has("layout")) options.set_layout(cli.Get("layout"));
  if (cli.Has("progress-period")) options.set_progress_period(cli.GetDouble("progress-period"));
  config::Validate(options, "command line");
  const classes::Catalogue& catalogue = classes::Catalogue::ByName(options.catalogue());
  std::vector<std::vector<classifier::BlockSample>> maps;
  for (size_t i = 0; i < dirs.size(); ++i) {
    ClassifierMap m = ReadClassifierMap(dirs[i], catalogue);
    log::Info("train") << "[" << i + 1 << "/" << dirs.size() << "] " << dirs[i] << ": "
                       << m.samples.size() << " blocks, " << m.file.LabelledCount() << " labelled";
    maps.push_back(std::move(m.samples));
  }
  const classifier::TerrainModel model = classifier::TrainModel(maps, options);
  classifier::SaveModel(model, cli.Get("out"));
  std::cout << "model " << model.metadata.model_id << " -> " << cli.Get("out") << "\n";
  for (const auto& t : model.metadata.training) {
    std::cout << "  " << std::setw(4) << t.method << ": " << t.samples << " samples, training accuracy "
              << std::fixed << std::setprecision(4) << t.training_accuracy << ", "
              << std::setprecision(1) << t.seconds << " s\n";
  }
  std::cout << "  crf: theta_node (poorly / well observed)";
  for (size_t l = 0; l + 1 < model.crf.theta_node.size(); l += 2) {
    std::cout << " " << std::setprecision(3) << model.crf.theta_node[l] << "/" << model.crf.theta_node[l + 1];
  }
  std::cout << ", theta_edge (horizontal R G B h; vertical R G B h)";
  for (double v : model.crf.theta_edge) std::cout << " " << std::setprecision(3) << v;
  if (!model.crf.theta_pair.empty()) {
    double largest = 0.0;
    for (double v : model.crf.theta_pair) largest = std::max(largest, v);
    std::cout << ", " << model.crf.theta_pair.size() << " class-pair weights (largest " << largest << ")";
  }
  std::cout << (model.no_class ? ", no-class detector" : ", no no-class detector");
  std::cout << ", pseudo-log-likelihood " << std::setprecision(4)
            << model.metadata.crf_learning.initial_pll << " -> "
            << model.metadata.crf_learning.final_pll << " nats/block\n";
  const classifier::LearningStats& learning = model.metadata.crf_learning;
  if (learning.crf_accuracy >= 0) {
    std::cout << "  cross-fitted (unseen tiles of the training maps, service path): RT " << std::setprecision(2)
              << 100.0 * learning.unary_accuracy << " %, RT+CRF " << 100.0 * learning.crf_accuracy << " %\n";
  }
  if (learning.ece >= 0) {
    std::cout << "  published probabilities: temperature " << std::setprecision(3) << model.crf.belief_temperature
              << ", cross-fitted expected calibration error " << learning.ece_at_unit_temperature << " -> "
              << learning.ece << "\n";
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
