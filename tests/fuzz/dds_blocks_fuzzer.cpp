// Fuzz target: terrain/block_features and terrain/block_labels samples decoded from arbitrary
// bytes with our subscribers' type support, then what the consumers do with them:
//   BlockFeatureBatch -> terrain-classifier's batch validation (classifier_node FromMessage with
//                        the service's BatchCheck: frame, block size, shard, keys in the region,
//                        finite features, histograms) and the octree's conversion.
//   BlockLabelBatch   -> terrain-octree's label application path: region and block keys, the
//                        region test and SetBlockLabel on a map.
// Input: first byte selects the type (even: features, odd: labels), the rest is the payload.
#include <cstddef>
#include <cstdint>
#include <string>

#include <terrain_idl/terrain_blocks.h>

#include "fuzz_support.h"
#include "terrain/map_types/shard.h"
#include "terrain/classifier_node/conversions.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/octree_node/conversions.h"

namespace {

namespace oc = terrain::octree;
namespace cn = terrain::classifier_node;

void Features(const terrain::msg::blocks::BlockFeatureBatch& batch) {
  try {
    const auto samples = cn::FromMessage(batch, cn::BatchCheck());
    for (size_t i = 1; i < samples.size(); ++i) {
      // Sorted in the classifier's block order (z-major), unique.
      if (!terrain::classifier::BlockKeyLess()(samples[i - 1].key, samples[i].key)) __builtin_trap();
    }
  } catch (const cn::BatchError&) {
  }
  (void)cn::RegionMessageOfBlock(cn::FromMessage(batch.blocks().empty() ? terrain::msg::blocks::BlockKey()
                                                                  : batch.blocks().front().key()),
                          8);
  const oc::RegionBlocks region = oc::FromMessage(batch);
  (void)terrain::map_types::ShardOf(region.region);
}

void Labels(const terrain::msg::blocks::BlockLabelBatch& batch) {
  static oc::SemanticMap map{oc::OctreeOptions()};
  const oc::RegionKey region = oc::FromMessage(batch.region());
  for (const auto& label : batch.labels()) {
    const oc::BlockKey key = oc::FromMessage(label.key());
    if (map.RegionOf(key) != region) continue;
    (void)map.SetBlockLabel(key, label.label());
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  if (data[0] % 2 == 0) {
    terrain::msg::blocks::BlockFeatureBatch batch;
    if (terrain::fuzz::Deserialize(data + 1, size - 1, &batch)) Features(batch);
  } else {
    terrain::msg::blocks::BlockLabelBatch batch;
    if (terrain::fuzz::Deserialize(data + 1, size - 1, &batch)) Labels(batch);
  }
  return 0;
}
