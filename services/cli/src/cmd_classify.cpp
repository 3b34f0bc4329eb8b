// terrain classify: labels a map directory in place with a trained model - the same library
// calls as terrain-classifier (ClassifyMap: RT / SVM probabilities, CRF over the whole map).
// Writes MAPDIR/labels.json (per block: key, label, probabilities) and the labels into the
// voxels of the octree snapshot (octree.ot + map_state.pb) when the map has one.
//   terrain classify --map MAPDIR --model MODELDIR [--method svm|rt|rt_crf]
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>

#include "services/octree/lib/octree_options.pb.h"
#include "classifier_maps.h"
#include "subcommands.h"
#include "terrain/classes/catalogue.h"
#include "terrain/classifier/model.h"
#include "terrain/core/atomic_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace cli {

int RunClassify(int argc, const char* const* argv) {
  CommandLine cli("terrain classify",
                  "Labels the blocks (and their voxels) of a map directory in place with a "
                  "trained model: MAPDIR/labels.json, and octree.ot when present.");
  cli.AddOption("map", "MAPDIR", "map directory of `terrain map`");
  cli.AddOption("model", "MODELDIR", "model directory of `terrain train`");
  cli.AddOption("method", "NAME", "svm, rt or rt_crf", "rt_crf");
  cli.AddFlag("no-voxels", "do not write the labels into the octree snapshot");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (!cli.Has("map") || !cli.Has("model")) {
    std::cerr << "terrain classify: give --map MAPDIR and --model MODELDIR\n" << cli.Usage();
    return 2;
  }
  const std::string method = cli.Get("method");
  if (method != classifier::kMethodSvm && method != classifier::kMethodRt &&
      method != classifier::kMethodRtCrf) {
    std::cerr << "terrain classify: unknown method '" << method << "' (svm, rt or rt_crf)\n";
    return 2;
  }
  const std::string dir = cli.Get("map");
  const classifier::TerrainModel model = classifier::LoadModel(cli.Get("model"));
  const classes::Catalogue& catalogue = classes::Catalogue::ByName(model.metadata.catalogue);
  classifier::CheckCompatible(model.metadata, classifier::FeatureLayout::ByName(model.metadata.layout.name),
                              catalogue, cli.Get("model"));
  const ClassifierMap map = ReadClassifierMap(dir, catalogue);
  const classifier::MapClassification c =
      classifier::ClassifyMap(model, map.samples, method, model.options.crf());

  // Everything that can fail on the input happens before anything is written: a bad map,
  // model or snapshot leaves labels.json and the octree snapshot as they were.
  std::optional<octree::SemanticMap> semantic;
  size_t voxels = 0;
  if (!cli.Flag("no-voxels") && std::filesystem::exists(dir + "/octree.ot") &&
      std::filesystem::exists(dir + "/map_state.pb")) {
    octree::OctreeOptions octree_options;
    octree_options.set_resolution(map.file.resolution);
    octree_options.set_block_size_voxels(map.file.block_size_voxels);
    semantic.emplace(octree_options);
    semantic->RestoreSnapshot(dir);
    for (size_t i = 0; i < map.samples.size(); ++i) {
      const auto& k = map.samples[i].key;
      voxels += semantic->SetBlockLabel(octree::BlockKey{k.x, k.y, k.z}, c.labels[i]);
    }
  }

  nlohmann::json j;
  j["model_id"] = model.metadata.model_id;
  j["method"] = method;
  j["catalogue"] = catalogue.name();
  j["classes"] = catalogue.Names();
  j["map_version"] = map.file.map_version;
  nlohmann::json blocks = nlohmann::json::array();
  std::vector<int64_t> counts(catalogue.size(), 0);
  size_t correct = 0, labelled = 0;
  for (size_t i = 0; i < map.samples.size(); ++i) {
    const auto& s = map.samples[i];
    const float* p = c.probabilities.ptr<float>(static_cast<int>(i));
    blocks.push_back({{"key", {s.key.x, s.key.y, s.key.z}},
                      {"label", c.labels[i]},
                      {"probabilities", std::vector<float>(p, p + c.probabilities.cols)}});
    ++counts[c.labels[i]];
    if (s.label != classifier::kUnknownLabel) {
      ++labelled;
      correct += s.label == c.labels[i] ? 1 : 0;
    }
  }
  j["blocks"] = std::move(blocks);
  const std::string labels_path = dir + "/labels.json";
  {
    // Checked writes, fsync and rename: a full disk leaves the previous labels.json whole.
    AtomicFile out(labels_path);
    out.Write(j.dump() + "\n");
    out.Commit();
  }
  if (semantic) semantic->SaveSnapshot(dir);
  std::cout << dir << ": " << map.samples.size() << " blocks labelled by " << method
            << " (model " << model.metadata.model_id << ")";
  if (voxels > 0) std::cout << ", " << voxels << " voxels";
  std::cout << "\n";
  for (size_t l = 0; l < counts.size(); ++l) {
    if (counts[l] > 0) std::cout << "  " << catalogue.classes()[l].name << ": " << counts[l] << "\n";
  }
  if (labelled > 0) {
    std::cout << "  agreement with the map's ground truth: " << correct << "/" << labelled
              << " (" << 100.0 * static_cast<double>(correct) / static_cast<double>(labelled) << " %)\n";
  }
  if (c.crf.sweeps > 0) {
    std::cout << "  crf: " << c.crf.sweeps << " sweeps, " << (c.crf.converged ? "converged" : "not converged")
              << ", " << c.crf.seconds * 1e3 << " ms\n";
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
