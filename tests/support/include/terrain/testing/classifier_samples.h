#pragma once
// The classifier node tests' model, map and checks (shared by the in-process and the
// multi-process test): a small model trained on synthetic maps, a held-out synthetic map that
// straddles the two replicas' shard halves, and the comparison of received label batches with
// the offline classification.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <terrain_idl/terrain_blocks.h>

#include "terrain/classifier/features.h"
#include "terrain/classifier/model.h"
#include "terrain/classifier_node/conversions.h"

namespace terrain {
namespace testing {

// Label batches as received, the latest per region.
using ReceivedLabels =
    std::map<msg::blocks::RegionKey, msg::blocks::BlockLabelBatch, classifier_node::RegionKeyLess>;
using FeatureBatches = std::map<msg::blocks::RegionKey, msg::blocks::BlockFeatureBatch,
                                classifier_node::RegionKeyLess>;

// A small, fast model (40 trees of depth 8) trained on synthetic maps of seeds 11 and 12
// (32 x 32 blocks, 2 layers, 20 patches).
classifier::TerrainModel TrainSmallModel();

// The synthetic map of seed 99 (40 x 40 blocks) moved to blocks x 44..83 = regions 5..10: shards
// are spatial (tiles of 2 x 2 regions, shards 0-31 = tile x mod 8 in 0..3), so it straddles the
// two replicas' halves at region x = 8 instead of lying in one of them.
std::vector<classifier::BlockSample> StraddlingMap();

// Labels of `received` (for the regions of `batches`) that differ from `expected`; gtest
// expectations on the batches' method (RANDOM_TREES_CRF), model id, shard, label count and
// that every block of the map (`map_blocks`) was answered. The first differences in `detail`.
size_t LabelMismatches(const ReceivedLabels& received, const FeatureBatches& batches,
                       const std::map<classifier::BlockKey, uint8_t>& expected,
                       const std::string& model_id, size_t map_blocks, std::string* detail);

}  // namespace testing
}  // namespace terrain
