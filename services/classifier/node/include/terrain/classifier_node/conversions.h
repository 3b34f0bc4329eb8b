#pragma once
// Wire types (idl/terrain_blocks.idl) <-> the classifier library's plain types
// (terrain/classifier/features.h). Everything that comes from outside is validated here: a bad
// batch is refused as a whole (BatchError naming the region, the block and the value) so that
// the region keeps its previous, good state.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <terrain_idl/terrain_blocks.h>

#include "terrain/msg_conversions/map_types_conversions.h"
#include "terrain/classifier/features.h"

namespace terrain {
namespace classifier_node {

// A feature batch that cannot be classified; what() names the region and the reason.
class BatchError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// map_types::RegionOfBlock as a wire key: floor(block / region_size_blocks) per axis.
msg::blocks::RegionKey RegionMessageOfBlock(const classifier::BlockKey& block, int region_size_blocks);
std::string ToString(const msg::blocks::RegionKey& region);  // "(x, y, z)"

struct RegionKeyLess {
  bool operator()(const msg::blocks::RegionKey& a, const msg::blocks::RegionKey& b) const {
    if (a.x() != b.x()) return a.x() < b.x();
    if (a.y() != b.y()) return a.y() < b.y();
    return a.z() < b.z();
  }
};

// Keys convert through the shared layer (terrain/msg_conversions/map_types_conversions.h).
using map_types::FromMessage;
using map_types::ToMessage;

// One block's features as a BlockSample (label unknown: ground truth is not on the wire).
// Throws BatchError when a value is not finite, a histogram has negative bins or does not sum
// to 1 (within 1e-3; an all-zero histogram is accepted only with voxel_count 0), or a colour
// is outside 0..255.
classifier::BlockSample FromMessage(const msg::blocks::BlockFeatures& features);

struct BatchCheck {
  int region_size_blocks = 8;  // blocks per region edge (octree region_size_blocks)
  double block_size = 0.18;    // expected block edge [m]
  uint32_t shard_count = msg::blocks::SHARD_COUNT;
};

// All blocks of a batch, sorted by key. Throws BatchError for: frame_id other than "map",
// block_size different from `check.block_size` (relative 1e-6), shard >= shard_count, a block
// whose key is not inside the batch's region (unknown block key), two blocks with one key,
// or any FromMessage error of a block.
std::vector<classifier::BlockSample> FromMessage(const msg::blocks::BlockFeatureBatch& batch,
                                                 const BatchCheck& check);

// The other direction (tests, benchmarks, replay of offline maps): a block's features on the
// wire. Counts and features copied; mean_rgb, hue and saturation as they are.
void ToMessage(const classifier::BlockSample& sample, msg::blocks::BlockFeatures* message);

// Groups samples into one feature batch per region (blocks sorted by key); shard from map_types::ShardOf,
// header.frame_id "map", header.stamp_ns = stamp_ns.
std::map<msg::blocks::RegionKey, msg::blocks::BlockFeatureBatch, RegionKeyLess> ToBatches(
    const std::vector<classifier::BlockSample>& samples, int region_size_blocks,
    uint64_t map_version, double block_size, int64_t stamp_ns);

// Wire enum of a method name ("svm", "rt", "rt_crf"); throws std::invalid_argument otherwise.
msg::blocks::ClassifierMethod MethodFromName(const std::string& method);
const char* MethodName(msg::blocks::ClassifierMethod method);

// A label batch of a region (its shard and the map_version it answers): one BlockLabel per
// key with labels[i] and the row i of probabilities (keys.size() x class_count CV_32F).
void ToLabelBatch(const msg::blocks::RegionKey& region, uint32_t shard, uint64_t map_version,
                  const std::vector<classifier::BlockKey>& keys, const std::vector<uint8_t>& labels,
                  const cv::Mat& probabilities, const std::string& method,
                  const std::string& catalogue, const std::string& model_id, int64_t stamp_ns,
                  uint64_t sequence, msg::blocks::BlockLabelBatch* message);

}  // namespace classifier_node
}  // namespace terrain
