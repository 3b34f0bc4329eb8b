#include "terrain/octree/semantic_octree.h"

#include <istream>
#include <ostream>

namespace terrain {
namespace octree {

SemanticOcTreeNode::SemanticOcTreeNode(const SemanticOcTreeNode& rhs)
    : octomap::OcTreeNode(rhs),
      mean_elevation_(rhs.mean_elevation_),
      count_(rhs.count_),
      label_(rhs.label_) {
  for (int i = 0; i < 3; ++i) mean_rgb_[i] = rhs.mean_rgb_[i];
}

bool SemanticOcTreeNode::operator==(const SemanticOcTreeNode& rhs) const {
  return rhs.value == value && rhs.count_ == count_ && rhs.label_ == label_ &&
         rhs.mean_elevation_ == mean_elevation_ && rhs.mean_rgb_[0] == mean_rgb_[0] &&
         rhs.mean_rgb_[1] == mean_rgb_[1] && rhs.mean_rgb_[2] == mean_rgb_[2];
}

void SemanticOcTreeNode::copyData(const SemanticOcTreeNode& from) {
  octomap::OcTreeNode::copyData(from);
  for (int i = 0; i < 3; ++i) mean_rgb_[i] = from.mean_rgb_[i];
  mean_elevation_ = from.mean_elevation_;
  count_ = from.count_;
  label_ = from.label_;
}

void SemanticOcTreeNode::AddStatistics(uint32_t k, double sum_r, double sum_g, double sum_b,
                                       double sum_z) {
  if (k == 0) return;
  const double n = static_cast<double>(count_);
  const double total = n + static_cast<double>(k);
  mean_rgb_[0] = static_cast<float>((n * mean_rgb_[0] + sum_r) / total);
  mean_rgb_[1] = static_cast<float>((n * mean_rgb_[1] + sum_g) / total);
  mean_rgb_[2] = static_cast<float>((n * mean_rgb_[2] + sum_b) / total);
  mean_elevation_ = static_cast<float>((n * mean_elevation_ + sum_z) / total);
  // Saturates instead of wrapping (4e9 points in one 1.5 cm voxel is not a real case).
  const uint64_t c = static_cast<uint64_t>(count_) + k;
  count_ = c > 0xffffffffull ? 0xffffffffu : static_cast<uint32_t>(c);
}

void SemanticOcTreeNode::SetStatistics(uint32_t count, float r, float g, float b,
                                       float elevation) {
  count_ = count;
  mean_rgb_[0] = r;
  mean_rgb_[1] = g;
  mean_rgb_[2] = b;
  mean_elevation_ = elevation;
}

std::istream& SemanticOcTreeNode::readData(std::istream& s) {
  s.read(reinterpret_cast<char*>(&value), sizeof(value));
  s.read(reinterpret_cast<char*>(mean_rgb_), sizeof(mean_rgb_));
  s.read(reinterpret_cast<char*>(&mean_elevation_), sizeof(mean_elevation_));
  s.read(reinterpret_cast<char*>(&count_), sizeof(count_));
  s.read(reinterpret_cast<char*>(&label_), sizeof(label_));
  return s;
}

std::ostream& SemanticOcTreeNode::writeData(std::ostream& s) const {
  s.write(reinterpret_cast<const char*>(&value), sizeof(value));
  s.write(reinterpret_cast<const char*>(mean_rgb_), sizeof(mean_rgb_));
  s.write(reinterpret_cast<const char*>(&mean_elevation_), sizeof(mean_elevation_));
  s.write(reinterpret_cast<const char*>(&count_), sizeof(count_));
  s.write(reinterpret_cast<const char*>(&label_), sizeof(label_));
  return s;
}

uint64_t MortonCode(const octomap::OcTreeKey& key) {
  uint64_t code = 0;
  for (int bit = 15; bit >= 0; --bit) {
    code = (code << 3) | octomap::computeChildIdx(key, bit);
  }
  return code;
}

SemanticOcTree::StaticMemberInitializer::StaticMemberInitializer() {
  // OctoMap's factory keeps this prototype for the life of the process (its API takes a raw
  // pointer and owns it; this is the ColorOcTree pattern).
  SemanticOcTree* tree = new SemanticOcTree(0.1);
  tree->clearKeyRays();
  octomap::AbstractOcTree::registerTreeType(tree);
}

SemanticOcTree::StaticMemberInitializer SemanticOcTree::semantic_octree_member_init_;

SemanticOcTree::SemanticOcTree(double resolution)
    : octomap::OccupancyOcTreeBase<SemanticOcTreeNode>(resolution) {
  semantic_octree_member_init_.ensureLinking();
}

size_t SemanticOcTree::ApplySortedUpdates(const std::vector<VoxelUpdate>& updates) {
  if (updates.empty()) return 0;
  bool created_root = false;
  if (root == nullptr) {
    root = new SemanticOcTreeNode();  // owned by the tree (OctoMap's ownership model)
    ++tree_size;
    created_root = true;
  }
  size_t freed = 0;
  ApplyRange(root, created_root, 0, updates.data(), updates.data() + updates.size(), &freed);
  size_changed = true;
  return freed;
}

void SemanticOcTree::ApplyRange(SemanticOcTreeNode* node, bool just_created, unsigned depth,
                                const VoxelUpdate* begin, const VoxelUpdate* end, size_t* freed) {
  if (depth == tree_depth) {
    // Leaf: one update per key (keys are unique). Same arithmetic as updateNodeLogOdds.
    updateNodeLogOdds(node, begin->log_odds);
    node->AddStatistics(begin->count, begin->sum_r, begin->sum_g, begin->sum_b, begin->sum_z);
    // A voxel with statistics that a free-space update made free loses them: what it held
    // (a person who walked away) must not return with its next hit.
    if (begin->count == 0 && node->count() > 0 && !isNodeOccupied(node)) {
      node->SetStatistics(0, 0.f, 0.f, 0.f, 0.f);
      // Its label too: a free voxel's label would otherwise depend on when the last label
      // batch came (SetBlockLabel labels occupied voxels only), and the map on message timing.
      node->set_label(kUnknownLabel);
      ++*freed;
    }
    return;
  }
  // A childless node that existed before is a pruned leaf: expand it first (updateNodeRecurs).
  if (!nodeHasChildren(node) && !just_created) expandNode(node);
  const int level = static_cast<int>(tree_depth) - 1 - static_cast<int>(depth);
  const unsigned shift = static_cast<unsigned>(3 * level);
  const VoxelUpdate* it = begin;
  while (it != end) {
    const unsigned child = static_cast<unsigned>((it->morton >> shift) & 7u);
    const VoxelUpdate* run_end = it + 1;
    while (run_end != end && ((run_end->morton >> shift) & 7u) == child) ++run_end;
    bool created = false;
    if (!nodeChildExists(node, child)) {
      createNodeChild(node, child);
      created = true;
    }
    ApplyRange(getNodeChild(node, child), created, depth + 1, it, run_end, freed);
    it = run_end;
  }
  if (!pruneNode(node)) node->updateOccupancyChildren();
}

bool SemanticOcTree::IdenticalTo(const SemanticOcTree& other) const {
  if (resolution != other.resolution || tree_size != other.tree_size) return false;
  if ((root == nullptr) != (other.root == nullptr)) return false;
  if (root == nullptr) return true;
  return IdenticalRecurs(root, other.root);
}

bool SemanticOcTree::IdenticalRecurs(const SemanticOcTreeNode* a,
                                     const SemanticOcTreeNode* b) const {
  if (!(*a == *b)) return false;
  for (unsigned c = 0; c < 8; ++c) {
    const bool ea = nodeChildExists(a, c);
    if (ea != nodeChildExists(b, c)) return false;
    if (ea && !IdenticalRecurs(getNodeChild(a, c), getNodeChild(b, c))) return false;
  }
  return true;
}

}  // namespace octree
}  // namespace terrain
