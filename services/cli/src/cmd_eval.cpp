// terrain eval: accuracy of a trained model on labelled map directories for SVM, RT and
// RT+CRF (the same ClassifyMap the service and `terrain classify` run): overall accuracy,
// per-class precision / recall, confusion matrices and the calibration of the probabilities
// (reliability table, expected calibration error) as text or JSON ({"protocol", "svm", "rt",
// "rt_crf"}), the matrices rendered side by side as a PNG like the paper's Fig. 9.
// Default protocol "service path": every block of a map is classified as terrain-classifier
// classifies it, the labelled ones are scored; --labelled-only removes the blocks without
// ground truth first (ground truth then shapes the CRF's graph; for comparison only).
//   terrain eval --model MODELDIR --maps MAPDIR... [--labelled-only] [--json] [--png confusion.png]
#include <iostream>
#include <map>

#include <nlohmann/json.hpp>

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
  cli.AddFlag("labelled-only",
              "the labelled-only protocol: remove the blocks without ground truth before classifying, so "
              "that ground truth decides the CRF's graph (for comparison with earlier figures). Default: the "
              "service path, every block classified as terrain-classifier does, the labelled ones scored");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const std::vector<std::string> dirs = MapArguments(cli.GetAll("maps"), cli.positional());
  if (dirs.empty() || !cli.Has("model")) {
    std::cerr << "terrain eval: give --model MODELDIR and --maps MAPDIR...\n" << cli.Usage();
    return 2;
  }
  const classifier::TerrainModel model = classifier::LoadModel(cli.Get("model"));
  const classes::Catalogue& catalogue = classes::Catalogue::ByName(model.metadata.catalogue);
  classifier::CheckCompatible(model.metadata, classifier::FeatureLayout::ByName(model.metadata.layout.name),
                              catalogue, cli.Get("model"));
  std::vector<std::vector<classifier::BlockSample>> maps;
  for (const std::string& dir : dirs) {
    ClassifierMap m = ReadClassifierMap(dir, catalogue);
    log::Info("eval") << dir << ": " << m.samples.size() << " blocks, " << m.file.LabelledCount()
                      << " labelled";
    if (m.file.LabelledCount() == 0) {
      throw std::runtime_error(dir + " has no block with ground truth (a map built from frames with label "
                                     "images is needed): nothing to score");
    }
    maps.push_back(std::move(m.samples));
  }
  const int min_points = cli.Has("min-points") ? static_cast<int>(cli.GetInt("min-points"))
                                               : model.options.min_point_count();
  const classifier::EvaluationProtocol protocol = cli.Flag("labelled-only")
                                                      ? classifier::EvaluationProtocol::kLabelledOnly
                                                      : classifier::EvaluationProtocol::kServicePath;
  log::Info("eval") << "protocol: " << classifier::ProtocolName(protocol)
                    << (protocol == classifier::EvaluationProtocol::kServicePath
                            ? " (every block classified, the labelled ones scored)"
                            : " (blocks without ground truth removed before classifying)");
  const auto report = classifier::EvaluateModel(model, maps, model.options.crf(), min_points, protocol);
  const std::map<std::string, std::string> titles = {
      {classifier::kMethodSvm, "SVM"}, {classifier::kMethodRt, "RT"}, {classifier::kMethodRtCrf, "RT+CRF"}};
  if (cli.Flag("json")) {
    nlohmann::ordered_json j = nlohmann::ordered_json::parse(classifier::ReportJson(report));
    nlohmann::ordered_json out;
    out["protocol"] = classifier::ProtocolName(protocol);
    for (auto& [key, value] : j.items()) out[key] = value;
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << "protocol: " << classifier::ProtocolName(protocol) << "\n";
    for (const auto& m : report) {
      std::cout << classifier::ToText(m.evaluation, titles.at(m.method)) << "\n"
                << classifier::ToText(m.calibration, titles.at(m.method)) << "\n";
    }
  }
  if (!cli.Flag("no-png")) {
    std::vector<std::pair<std::string, classifier::Evaluation>> titled;
    for (const auto& m : report) titled.emplace_back(titles.at(m.method), m.evaluation);
    classifier::WriteConfusionPng(cli.Get("png"), titled);
    log::Info("eval") << "confusion matrices -> " << cli.Get("png");
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
