#pragma once
// Map directories (`terrain map` output, terrain/octree/map_files.h) as the classifier
// library's BlockSample vectors, for `terrain train`, `terrain classify` and `terrain eval`.
#include <string>
#include <vector>

#include "terrain/classes/catalogue.h"
#include "terrain/classifier/features.h"
#include "terrain/octree/map_files.h"

namespace terrain {
namespace cli {

struct ClassifierMap {
  std::string directory;
  octree::BlockFile file;                        // MAPDIR/blocks.pb
  std::vector<classifier::BlockSample> samples;  // in file order, label = ground truth
};

// Reads MAPDIR/blocks.pb. Throws std::runtime_error naming the directory when the file is
// missing or corrupt, or when its class names (if any) are not the catalogue's.
ClassifierMap ReadClassifierMap(const std::string& directory, const classes::Catalogue& catalogue);

// --maps A --maps B, and `--maps A B C` (the values after the first are positional).
std::vector<std::string> MapArguments(const std::vector<std::string>& option_values,
                                      const std::vector<std::string>& positional);

}  // namespace cli
}  // namespace terrain
