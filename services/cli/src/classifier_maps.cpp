#include "classifier_maps.h"

#include <algorithm>
#include <stdexcept>

namespace terrain {
namespace cli {

ClassifierMap ReadClassifierMap(const std::string& directory, const classes::Catalogue& catalogue) {
  ClassifierMap map;
  map.directory = directory;
  map.file = octree::ReadMapBlocks(directory);
  if (!map.file.class_names.empty() && map.file.class_names != catalogue.Names()) {
    std::string names;
    for (const auto& n : map.file.class_names) names += (names.empty() ? "" : ", ") + n;
    throw std::runtime_error(directory + ": the map's classes (" + names +
                             ") are not the '" + catalogue.name() + "' catalogue");
  }
  map.samples.reserve(map.file.blocks.size());
  for (const octree::BlockFeatures& b : map.file.blocks) {
    classifier::BlockSample s;
    s.key = classifier::BlockKey{b.key.x, b.key.y, b.key.z};
    s.median_height = b.median_height;
    std::copy(b.hue_histogram.begin(), b.hue_histogram.end(), s.hue_histogram.begin());
    std::copy(b.saturation_histogram.begin(), b.saturation_histogram.end(),
              s.saturation_histogram.begin());
    s.mean_hue = b.mean_hue;
    s.mean_saturation = b.mean_saturation;
    s.mean_rgb = b.mean_rgb;
    s.extended = b.extended;
    s.point_count = b.point_count;
    s.label = b.ground_truth_label;
    s.no_class = b.ground_truth_label == classifier::kUnknownLabel && b.ground_truth_no_class_votes > 0;
    if (s.label != classifier::kUnknownLabel && !catalogue.Contains(s.label)) {
      throw std::runtime_error(directory + ": block " + classifier::ToString(s.key) +
                               " has ground-truth label " + std::to_string(s.label) +
                               ", not a class of the '" + catalogue.name() + "' catalogue");
    }
    map.samples.push_back(s);
  }
  return map;
}

std::vector<std::string> MapArguments(const std::vector<std::string>& option_values,
                                      const std::vector<std::string>& positional) {
  std::vector<std::string> out = option_values;
  out.insert(out.end(), positional.begin(), positional.end());
  return out;
}

}  // namespace cli
}  // namespace terrain
