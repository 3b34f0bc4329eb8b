// terrain eval: accuracy of a trained model on labelled map directories for SVM, RT and
// RT+CRF (the same ClassifyMap the service and `terrain classify` run): overall accuracy,
// per-class precision / recall, confusion matrices as text or JSON ({"svm", "rt", "rt_crf"}),
// rendered side by side as a PNG like the paper's Fig. 9.
//   terrain eval --model MODELDIR --maps MAPDIR... [--json] [--png confusion.png]
#include <iostream>

#include "classifier_maps.h"
#include "subcommands.h"
#include "terrain/classes/catalogue.h"
#include "terrain/classifier/evaluation.h"
#include "terrain/classifier/model.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"

namespace terrain {
namespace cli {

int RunEval(int argc, const char* const* argv) {
  CommandLine cli("terrain eval",
                  "Evaluates SVM, RT and RT+CRF of a model on labelled map directories: accuracy, "
                  "per-class precision / recall, confusion matrices (text, JSON, PNG).");
  cli.AddOption("model", "MODELDIR", "model directory of `terrain train`");
  cli.AddRepeatedOption("maps", "MAPDIR", "labelled map directory (several: --maps A B C)");
  cli.AllowPositional("MAPDIR...", "more map directories");
  cli.AddFlag("json", "print {\"svm\": .., \"rt\": .., \"rt_crf\": ..} as JSON instead of text");
  cli.AddOption("png", "FILE", "confusion matrices as a PNG (Fig. 9 style)", "confusion.png");
  cli.AddFlag("no-png", "do not write the PNG");
  cli.AddOption("min-points", "N", "evaluate blocks with at least N points (default: the model's training option)");
  cli.AddFlag("with-unlabelled",
              "also classify the blocks without ground truth (never scored): RT+CRF then uses them as "
              "neighbours, as the service does on a live map. Default: a map is evaluated as its labelled "
              "blocks, as the CRF is trained; in simulator maps the unlabelled blocks are the plain "
              "around the scene");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const std::vector<std::string> dirs = MapArguments(cli.GetAll("maps"), cli.positional());
  if (dirs.empty() || !cli.Has("model")) {
    std::cerr << "terrain eval: give --model MODELDIR and --maps MAPDIR...\n" << cli.Usage();
    return 2;
  }
  try {
    const classifier::TerrainModel model = classifier::LoadModel(cli.Get("model"));
    const classes::Catalogue& catalogue = classes::Catalogue::ByName(model.metadata.catalogue);
    classifier::CheckCompatible(model.metadata, classifier::FeatureLayout::ByName(model.metadata.layout.name),
                                catalogue, cli.Get("model"));
    std::vector<std::vector<classifier::BlockSample>> maps;
    for (const std::string& dir : dirs) {
      ClassifierMap m = ReadClassifierMap(dir, catalogue);
      log::Info("eval") << dir << ": " << m.samples.size() << " blocks, " << m.file.LabelledCount()
                        << " labelled";
      maps.push_back(std::move(m.samples));
    }
    const int min_points = cli.Has("min-points") ? static_cast<int>(cli.GetInt("min-points"))
                                                 : model.options.min_point_count();
    const classifier::UnlabelledBlocks unlabelled = cli.Flag("with-unlabelled")
                                                        ? classifier::UnlabelledBlocks::kClassified
                                                        : classifier::UnlabelledBlocks::kLeftOut;
    log::Info("eval") << (cli.Flag("with-unlabelled") ? "classifying every block, scoring the labelled ones"
                                                      : "classifying and scoring the labelled blocks");
    const auto report = classifier::EvaluateModel(model, maps, model.options.crf(), min_points, unlabelled);
    if (cli.Flag("json")) {
      std::cout << classifier::ReportJson(report) << "\n";
    } else {
      const std::map<std::string, std::string> titles = {
          {classifier::kMethodSvm, "SVM"}, {classifier::kMethodRt, "RT"}, {classifier::kMethodRtCrf, "RT+CRF"}};
      for (const auto& [method, evaluation] : report) {
        std::cout << classifier::ToText(evaluation, titles.at(method)) << "\n";
      }
    }
    if (!cli.Flag("no-png")) {
      std::vector<std::pair<std::string, classifier::Evaluation>> titled;
      for (const auto& [method, evaluation] : report) {
        titled.emplace_back(method == classifier::kMethodSvm ? "SVM"
                            : method == classifier::kMethodRt ? "RT" : "RT+CRF", evaluation);
      }
      classifier::WriteConfusionPng(cli.Get("png"), titled);
      log::Info("eval") << "confusion matrices -> " << cli.Get("png");
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "terrain eval: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace cli
}  // namespace terrain
