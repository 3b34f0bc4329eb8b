// Snapshots: DIR/octree.ot (the SemanticOcTree, OctoMap's own .ot format) and
// DIR/map_state.pb (MapSnapshotState: version, ground plane, ground-truth votes, counters).
//
// The two files must always be a pair of the same save. SaveSnapshot (AtomicFile, core):
//   1. FinishInterruptedSave: a map_state.pb.tmp without an octree.ot.tmp is the state of the
//      octree.ot in place (a save stopped between steps 3 and 4): renamed to map_state.pb.
//      Otherwise stale temporaries of a killed save are removed, map_state.pb.tmp first.
//   2. octree.ot.tmp, then map_state.pb.tmp, are written completely: every write checked,
//      fdatasync, close. Any failure (ENOSPC, EIO) removes both (map_state.pb.tmp first) and
//      throws naming the file and the OS error; the previous pair is untouched.
//   3. rename octree.ot.tmp -> octree.ot: the commit point; fsync DIR (so that on the device,
//      too, this rename precedes the next one).
//   4. rename map_state.pb.tmp -> map_state.pb; fsync DIR.
// "map_state.pb.tmp exists, octree.ot.tmp does not" holds exactly between 3 and 4, so readers
// (SnapshotStatePath: RestoreSnapshot, map_io's RestoreMapDirectory) take that file as the state
// of octree.ot and never combine an old octree.ot with a new map_state.pb or the reverse. A
// SIGKILL at any moment leaves the previous pair (before 3) or the new one (from 3 on). The
// file formats are unchanged; readers that know nothing of this read octree.ot + map_state.pb
// as before and only miss the pairing during the instant between steps 3 and 4.
// Restore reads both files fully before replacing anything.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <fstream>
#include <stdexcept>

#include <octomap/AbstractOcTree.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include "services/octree/lib/map_snapshot.pb.h"
#include "terrain/core/atomic_file.h"
#include "terrain/core/logging.h"
#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace octree {

namespace {

constexpr uint32_t kFormatVersion = 1;
constexpr const char* kOtName = "octree.ot";
constexpr const char* kStateName = "map_state.pb";

// A plain OctoMap tree (OcTree, ColorOcTree) filled node by node from a SemanticOcTree: the
// same structure and log-odds; `fill(source, node)` sets what else a node holds.
template <class Tree>
class PlainCopy : public Tree {
 public:
  using Node = typename Tree::NodeType;
  template <class Fill>
  PlainCopy(const SemanticOcTree& from, Fill fill) : Tree(from.getResolution()) {
    this->setProbHit(from.getProbHit());
    this->setProbMiss(from.getProbMiss());
    this->setClampingThresMin(from.getClampingThresMin());
    this->setClampingThresMax(from.getClampingThresMax());
    this->setOccupancyThres(from.getOccupancyThres());
    const SemanticOcTreeNode* src = from.getRoot();
    if (src == nullptr) return;
    this->root = new Node();  // owned by the tree (OctoMap's model)
    this->tree_size = 1;
    Copy(from, src, this->root, fill);
  }

 private:
  template <class Fill>
  void Copy(const SemanticOcTree& from, const SemanticOcTreeNode* src, Node* dst, Fill& fill) {
    dst->setLogOdds(src->getLogOdds());
    fill(*src, dst);
    for (unsigned c = 0; c < 8; ++c) {
      if (!from.nodeChildExists(src, c)) continue;
      Node* child = this->createNodeChild(dst, c);
      Copy(from, from.getNodeChild(src, c), child, fill);
    }
  }
};

uint8_t ColourChannel(float mean) { return static_cast<uint8_t>(std::clamp(std::lround(mean), 0L, 255L)); }

// Step 1 above.
void FinishInterruptedSave(const std::filesystem::path& base) {
  const std::string ot_tmp = TempPathFor((base / kOtName).string());
  const std::string state = (base / kStateName).string();
  const std::string state_tmp = TempPathFor(state);
  std::error_code ec;
  if (std::filesystem::exists(state_tmp) && !std::filesystem::exists(ot_tmp)) {
    std::filesystem::rename(state_tmp, state, ec);
    if (ec) throw std::runtime_error("cannot rename " + state_tmp + " to " + state + ": " + ec.message());
    SyncDirectory(base.string());
    log::Warn("octree") << "completed the interrupted snapshot in " << base.string() << " (" << state_tmp
                        << " renamed to " << kStateName << ")";
    return;
  }
  std::filesystem::remove(state_tmp, ec);  // first: a lone map_state.pb.tmp means "committed"
  std::filesystem::remove(ot_tmp, ec);
}

}  // namespace

void SemanticMap::WriteOt(const std::string& path) const {
  if (!tree_->write(path)) throw std::runtime_error("cannot write octree " + path);
}

void SemanticMap::SaveSnapshot(const std::string& dir) const {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create snapshot directory " + dir + ": " + ec.message());
  const std::filesystem::path base(dir);
  FinishInterruptedSave(base);

  MapSnapshotState state;
  state.set_format_version(kFormatVersion);
  state.set_map_version(version_);
  state.set_resolution(resolution());
  state.set_block_size_voxels(options_.block_size_voxels());
  state.set_region_size_blocks(options_.region_size_blocks());
  state.set_octree_file(kOtName);
  state.set_frames_integrated(stats_.frames_integrated);
  state.set_points_integrated(stats_.points_integrated);
  state.set_last_frame_stamp_ns(stats_.last_frame_stamp_ns);
  if (last_camera_to_map_) {
    CameraPoseState* pose = state.mutable_last_camera_to_map();
    for (int i = 0; i < 3; ++i) pose->add_translation(last_camera_to_map_->translation()(i));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) pose->add_rotation(last_camera_to_map_->linear()(r, c));
  }
  if (ground_plane_) {
    PlaneState* p = state.mutable_ground_plane();
    p->set_nx(ground_plane_->normal.x());
    p->set_ny(ground_plane_->normal.y());
    p->set_nz(ground_plane_->normal.z());
    p->set_offset(ground_plane_->offset);
  }
  std::vector<BlockKey> keys;
  for (const auto& kv : votes_) keys.push_back(kv.first);
  std::sort(keys.begin(), keys.end());
  for (const BlockKey& b : keys) {
    BlockVotesState* v = state.add_votes();
    v->set_x(b.x);
    v->set_y(b.y);
    v->set_z(b.z);
    for (const auto& c : votes_.at(b).counts) {
      v->add_labels(c.first);
      v->add_counts(c.second);
    }
  }
  // Steps 2-4 above. Declaration order matters: on a failure the state file's destructor
  // removes map_state.pb.tmp before the octree's removes octree.ot.tmp.
  AtomicFile ot((base / kOtName).string());
  tree_->write(ot.stream());
  ot.Finish();
  AtomicFile state_file((base / kStateName).string());
  if (!state.SerializeToOstream(&state_file.stream())) state_file.stream().setstate(std::ios::failbit);
  state_file.Finish();
  ot.Rename();        // the commit point
  state_file.Keep();  // from here on map_state.pb.tmp is the state of the new octree.ot
  try {
    SyncDirectory(dir);
    state_file.Rename();
  } catch (const FileError& e) {
    throw std::runtime_error(std::string(e.what()) + "; the new snapshot is complete (" +
                             state_file.temp_path() + " is read as its map state until the next snapshot)");
  }
  try {
    SyncDirectory(dir);
  } catch (const FileError& e) {
    throw std::runtime_error(std::string(e.what()) + "; the new snapshot is in place, maybe not yet on the device");
  }
  log::Info("octree") << "snapshot written to " << dir << " (version " << version_ << ", "
                      << tree_->size() << " nodes)";
}

std::string SnapshotStatePath(const std::string& dir) {
  const std::filesystem::path base(dir);
  const std::string state_tmp = TempPathFor((base / kStateName).string());
  if (std::filesystem::exists(state_tmp) && !std::filesystem::exists(TempPathFor((base / kOtName).string()))) {
    return state_tmp;  // a save stopped between its two renames: the state of octree.ot
  }
  return (base / kStateName).string();
}

void SemanticMap::RestoreSnapshot(const std::string& dir) {
  const std::filesystem::path base(dir);
  const std::string state_path = SnapshotStatePath(dir);
  MapSnapshotState state;
  {
    std::ifstream in(state_path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot open " + state_path);
    if (!state.ParseFromIstream(&in)) {
      throw std::runtime_error("cannot parse " + state_path);
    }
  }
  if (state.format_version() != kFormatVersion) {
    throw std::runtime_error("snapshot format " + std::to_string(state.format_version()) +
                             " is not supported (expected " + std::to_string(kFormatVersion) + ")");
  }
  if (state.resolution() != options_.resolution() ||
      state.block_size_voxels() != options_.block_size_voxels() ||
      state.region_size_blocks() != options_.region_size_blocks()) {
    throw std::runtime_error("snapshot geometry (resolution " + std::to_string(state.resolution()) +
                             " m, block " + std::to_string(state.block_size_voxels()) +
                             ", region " + std::to_string(state.region_size_blocks()) +
                             ") differs from the options");
  }
  const std::string ot = (base / (state.octree_file().empty() ? kOtName : state.octree_file())).string();
  std::unique_ptr<octomap::AbstractOcTree> abstract(octomap::AbstractOcTree::read(ot));
  if (!abstract) throw std::runtime_error("cannot read octree " + ot);
  auto* semantic = dynamic_cast<SemanticOcTree*>(abstract.get());
  if (semantic == nullptr) {
    throw std::runtime_error(ot + " holds a " + abstract->getTreeType() +
                             ", not a SemanticOcTree");
  }
  std::unique_ptr<SemanticOcTree> tree(semantic);
  abstract.release();  // ownership moved to `tree`
  if (tree->getResolution() != options_.resolution()) {
    throw std::runtime_error(ot + " has resolution " + std::to_string(tree->getResolution()));
  }
  ConfigureTree(tree.get());

  std::unordered_map<BlockKey, BlockVotes, KeyHash> votes;
  for (const BlockVotesState& v : state.votes()) {
    if (v.labels_size() != v.counts_size()) throw std::runtime_error("corrupt label votes");
    BlockVotes& bv = votes[BlockKey{v.x(), v.y(), v.z()}];
    for (int i = 0; i < v.labels_size(); ++i) {
      bv.Add(static_cast<uint8_t>(v.labels(i)), v.counts(i));
    }
  }
  std::optional<Eigen::Isometry3d> last_camera_to_map;
  if (state.has_last_camera_to_map()) {
    const CameraPoseState& pose = state.last_camera_to_map();
    if (pose.translation_size() != 3 || pose.rotation_size() != 9) {
      throw std::runtime_error("corrupt last camera pose in " + state_path);
    }
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 3; ++i) t.translation()(i) = pose.translation(i);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) t.linear()(r, c) = pose.rotation(3 * r + c);
    if (!t.matrix().allFinite()) throw std::runtime_error("corrupt last camera pose in " + state_path);
    last_camera_to_map = t;
  }
  // Everything read: replace the map.
  tree_ = std::move(tree);
  version_ = state.map_version();
  ground_plane_.reset();
  if (state.has_ground_plane()) {
    Plane p;
    p.normal = Eigen::Vector3d(state.ground_plane().nx(), state.ground_plane().ny(),
                               state.ground_plane().nz());
    p.offset = state.ground_plane().offset();
    ground_plane_ = p;
  }
  votes_ = std::move(votes);
  stats_ = IntegrationStats{};
  stats_.frames_integrated = state.frames_integrated();
  stats_.points_integrated = state.points_integrated();
  stats_.last_frame_stamp_ns = state.last_frame_stamp_ns();
  last_camera_to_map_ = last_camera_to_map;
  RebuildBlockIndex();
  log::Info("octree") << "snapshot restored from " << dir << " (version " << version_ << ", "
                      << tree_->size() << " nodes)";
}

void SemanticMap::ExportOccupancyBt(const std::string& path) const {
  PlainCopy<octomap::OcTree> copy(*tree_, [](const SemanticOcTreeNode&, octomap::OcTreeNode*) {});
  if (!copy.writeBinary(path)) throw std::runtime_error("cannot write " + path);
}

void SemanticMap::ExportColourOt(const std::string& path) const {
  // Each voxel's mean colour; inner nodes the average of their children (updateInnerOccupancy).
  PlainCopy<octomap::ColorOcTree> copy(*tree_, [](const SemanticOcTreeNode& from, octomap::ColorOcTreeNode* node) {
    node->setColor(ColourChannel(from.mean_r()), ColourChannel(from.mean_g()), ColourChannel(from.mean_b()));
  });
  if (copy.getRoot() != nullptr) copy.updateInnerOccupancy();  // OctoMap's recursion needs a root
  if (!copy.write(path)) throw std::runtime_error("cannot write " + path);
}

}  // namespace octree
}  // namespace terrain
