#pragma once
// SemanticOcTree: an OctoMap occupancy octree whose voxels also keep the running mean colour
// (eq. 3) and mean elevation (eq. 2) of the points integrated into them, the update count n,
// and a class label. Follows OctoMap's ColorOcTree pattern: own node type over OcTreeNode,
// own tree over OccupancyOcTreeBase, registered with AbstractOcTree so that
// octomap::AbstractOcTree::read("map.ot") returns a SemanticOcTree.
//
// Node layout (x86-64): OcTreeNode {children pointer 8, log-odds float 4} then mean RGB
// 3 x float, mean elevation float, count uint32, label uint8 -> sizeof 40 bytes.
// Inner nodes carry the maximum child occupancy (OctoMap's rule); their statistics are only
// meaningful for pruned leaves (eight identical children, copied on pruning).
//
// .ot node record (little-endian host order, as OctoMap writes floats): log-odds float,
// mean_rgb 3 x float, mean_elevation float, count uint32, label uint8 = 25 bytes.
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include <octomap/OcTreeNode.h>
#include <octomap/OccupancyOcTreeBase.h>

namespace terrain {
namespace octree {

constexpr uint8_t kUnknownLabel = 255;

class SemanticOcTree;

class SemanticOcTreeNode : public octomap::OcTreeNode {
 public:
  friend class SemanticOcTree;

  SemanticOcTreeNode() : octomap::OcTreeNode() {}
  // Copies the data, not the children (as ColorOcTreeNode does).
  SemanticOcTreeNode(const SemanticOcTreeNode& rhs);
  SemanticOcTreeNode& operator=(const SemanticOcTreeNode&) = delete;

  // Occupancy and every statistic equal: used by OctoMap to decide pruning.
  bool operator==(const SemanticOcTreeNode& rhs) const;
  void copyData(const SemanticOcTreeNode& from);

  // Mean colour of the integrated points, 0..255 per channel (R, G, B).
  float mean_r() const { return mean_rgb_[0]; }
  float mean_g() const { return mean_rgb_[1]; }
  float mean_b() const { return mean_rgb_[2]; }
  // Mean map-frame z of the integrated points [m].
  float mean_elevation() const { return mean_elevation_; }
  // Number of points integrated (n of eqs. 2-3).
  uint32_t count() const { return count_; }
  uint8_t label() const { return label_; }
  void set_label(uint8_t label) { label_ = label; }

  // Adds k points with colour sums (0..255 each) and elevation sum [m] at once:
  // mean_new = (n * mean + sum) / (n + k), identical to applying eqs. 2-3 point by point.
  void AddStatistics(uint32_t k, double sum_r, double sum_g, double sum_b, double sum_z);
  // Sets the statistics directly (snapshots, tests).
  void SetStatistics(uint32_t count, float r, float g, float b, float elevation);

  std::istream& readData(std::istream& s);
  std::ostream& writeData(std::ostream& s) const;

 private:
  float mean_rgb_[3] = {0.f, 0.f, 0.f};
  float mean_elevation_ = 0.f;  // [m]
  uint32_t count_ = 0;
  uint8_t label_ = kUnknownLabel;
};

// One voxel's change of one frame: an occupancy update and (for hits) the frame's sums.
struct VoxelUpdate {
  uint64_t morton = 0;        // tree order of `key` (see MortonCode)
  octomap::OcTreeKey key;
  float log_odds = 0.f;       // prob_hit_log or prob_miss_log of the tree
  uint32_t count = 0;         // points of this frame in the voxel (0 for free-space updates)
  double sum_r = 0, sum_g = 0, sum_b = 0;  // colour sums, 0..255 per point
  double sum_z = 0;           // elevation sum [m]
};

// Interleaves the key bits from the root down, so that sorting by this code groups every
// subtree's keys contiguously (children in OctoMap's child-index order).
uint64_t MortonCode(const octomap::OcTreeKey& key);

class SemanticOcTree : public octomap::OccupancyOcTreeBase<SemanticOcTreeNode> {
 public:
  explicit SemanticOcTree(double resolution);  // [m]

  // Required by AbstractOcTree's factory; OctoMap's API: the caller owns the result.
  SemanticOcTree* create() const override { return new SemanticOcTree(resolution); }
  std::string getTreeType() const override { return "SemanticOcTree"; }

  // Applies one frame's updates, which must be sorted by `morton` with unique keys, in a single
  // recursive pass: every touched node is visited once, leaves get their log-odds update
  // (with clamping, as updateNode) and statistics, inner nodes are pruned if collapsible, else
  // get the maximum child occupancy - the state updateNode(key, ..., lazy_eval=false) per key
  // would leave, in one pass instead of one root-to-leaf descent per key. A voxel with
  // statistics that a free-space update (count 0) leaves free loses its statistics and label. Returns the
  // number of such voxels.
  size_t ApplySortedUpdates(const std::vector<VoxelUpdate>& updates);

  // Calls fn(node, key, depth) for every leaf (of any depth) whose cube intersects the
  // inclusive key box [min_key, max_key]; `key` is the leaf's key at that depth.
  template <typename Fn>
  void ForEachLeafInBox(const octomap::OcTreeKey& min_key, const octomap::OcTreeKey& max_key,
                        Fn&& fn) const;
  // As above, non-const; leaves at depth < tree_depth that intersect the box are first
  // expanded down to single voxels when `expand(node)` returns true.
  template <typename Fn, typename ExpandPred>
  void ForEachLeafInBoxMutable(const octomap::OcTreeKey& min_key,
                               const octomap::OcTreeKey& max_key, ExpandPred&& expand, Fn&& fn);

  // Same structure, occupancy and statistics (exact float comparison).
  bool IdenticalTo(const SemanticOcTree& other) const;

 protected:
  // Registers the tree type with AbstractOcTree once per process (ColorOcTree pattern).
  class StaticMemberInitializer {
   public:
    StaticMemberInitializer();
    void ensureLinking() {}
  };
  static StaticMemberInitializer semantic_octree_member_init_;

 private:
  void ApplyRange(SemanticOcTreeNode* node, bool just_created, unsigned depth,
                  const VoxelUpdate* begin, const VoxelUpdate* end, size_t* freed);
  template <typename Fn>
  void BoxRecurs(const SemanticOcTreeNode* node, unsigned depth, const octomap::OcTreeKey& node_key,
                 const octomap::OcTreeKey& min_key, const octomap::OcTreeKey& max_key,
                 Fn& fn) const;
  template <typename Fn, typename ExpandPred>
  void BoxRecursMutable(SemanticOcTreeNode* node, unsigned depth, const octomap::OcTreeKey& node_key,
                        const octomap::OcTreeKey& min_key, const octomap::OcTreeKey& max_key,
                        ExpandPred& expand, Fn& fn);
  bool IdenticalRecurs(const SemanticOcTreeNode* a, const SemanticOcTreeNode* b) const;
};

// ---------------------------------------------------------------------------------------------
// Template implementations.

template <typename Fn>
void SemanticOcTree::ForEachLeafInBox(const octomap::OcTreeKey& min_key,
                                      const octomap::OcTreeKey& max_key, Fn&& fn) const {
  if (root == nullptr) return;
  octomap::OcTreeKey root_key(tree_max_val, tree_max_val, tree_max_val);
  BoxRecurs(root, 0, root_key, min_key, max_key, fn);
}

template <typename Fn>
void SemanticOcTree::BoxRecurs(const SemanticOcTreeNode* node, unsigned depth,
                               const octomap::OcTreeKey& node_key,
                               const octomap::OcTreeKey& min_key,
                               const octomap::OcTreeKey& max_key, Fn& fn) const {
  // The node at `depth` with centre key node_key covers [node_key - half, node_key + half - 1]
  // (root: [0, 65535]); at tree_depth it is the single key node_key.
  const unsigned level = tree_depth - depth;  // 0 at the leaves
  const int half = level == 0 ? 0 : (1 << (level - 1));
  for (int i = 0; i < 3; ++i) {
    const int lo = level == 0 ? node_key[i] : node_key[i] - half;
    const int hi = level == 0 ? node_key[i] : node_key[i] + half - 1;
    if (hi < min_key[i] || lo > max_key[i]) return;
  }
  if (!nodeHasChildren(node)) {
    fn(*node, node_key, depth);
    return;
  }
  // Offset of the child centres; at level 1 OctoMap's computeChildKey(.., 0, ..) gives the
  // leaf keys node_key - 1 and node_key.
  const int child_half = half >> 1;
  for (unsigned c = 0; c < 8; ++c) {
    if (!nodeChildExists(node, c)) continue;
    octomap::OcTreeKey child_key;
    octomap::computeChildKey(c, static_cast<octomap::key_type>(child_half), node_key, child_key);
    BoxRecurs(getNodeChild(node, c), depth + 1, child_key, min_key, max_key, fn);
  }
}

template <typename Fn, typename ExpandPred>
void SemanticOcTree::ForEachLeafInBoxMutable(const octomap::OcTreeKey& min_key,
                                             const octomap::OcTreeKey& max_key,
                                             ExpandPred&& expand, Fn&& fn) {
  if (root == nullptr) return;
  octomap::OcTreeKey root_key(tree_max_val, tree_max_val, tree_max_val);
  BoxRecursMutable(root, 0, root_key, min_key, max_key, expand, fn);
}

template <typename Fn, typename ExpandPred>
void SemanticOcTree::BoxRecursMutable(SemanticOcTreeNode* node, unsigned depth,
                                      const octomap::OcTreeKey& node_key,
                                      const octomap::OcTreeKey& min_key,
                                      const octomap::OcTreeKey& max_key, ExpandPred& expand,
                                      Fn& fn) {
  const unsigned level = tree_depth - depth;
  const int half = level == 0 ? 0 : (1 << (level - 1));
  for (int i = 0; i < 3; ++i) {
    const int lo = level == 0 ? node_key[i] : node_key[i] - half;
    const int hi = level == 0 ? node_key[i] : node_key[i] + half - 1;
    if (hi < min_key[i] || lo > max_key[i]) return;
  }
  if (!nodeHasChildren(node)) {
    if (level == 0 || !expand(static_cast<const SemanticOcTreeNode&>(*node))) {
      fn(*node, node_key, depth);
      return;
    }
    expandNode(node);
  }
  const int child_half = half >> 1;
  for (unsigned c = 0; c < 8; ++c) {
    if (!nodeChildExists(node, c)) continue;
    octomap::OcTreeKey child_key;
    octomap::computeChildKey(c, static_cast<octomap::key_type>(child_half), node_key, child_key);
    BoxRecursMutable(getNodeChild(node, c), depth + 1, child_key, min_key, max_key, expand, fn);
  }
}

}  // namespace octree
}  // namespace terrain
