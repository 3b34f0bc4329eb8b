// Snapshots: DIR/octree.ot (the SemanticOcTree, OctoMap's own .ot format) and
// DIR/map_state.pb (MapSnapshotState: version, ground plane, ground-truth votes, counters).
// Both are written to a temporary name and renamed, so a crash mid-write keeps the previous
// snapshot; restore reads both fully before replacing anything.
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include "services/semantic_octree/lib/map_snapshot.pb.h"
#include "terrain/core/logging.h"
#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace octree {

namespace {

constexpr uint32_t kFormatVersion = 1;
constexpr const char* kOtName = "octree.ot";
constexpr const char* kStateName = "map_state.pb";

// A plain OcTree filled node by node from a SemanticOcTree (same structure and log-odds).
class OccupancyCopy : public octomap::OcTree {
 public:
  explicit OccupancyCopy(const SemanticOcTree& from) : octomap::OcTree(from.getResolution()) {
    setProbHit(from.getProbHit());
    setProbMiss(from.getProbMiss());
    setClampingThresMin(from.getClampingThresMin());
    setClampingThresMax(from.getClampingThresMax());
    setOccupancyThres(from.getOccupancyThres());
    const SemanticOcTreeNode* src = from.getRoot();
    if (src == nullptr) return;
    root = new octomap::OcTreeNode();  // owned by the tree (OctoMap's model)
    tree_size = 1;
    Copy(from, src, root);
  }

 private:
  void Copy(const SemanticOcTree& from, const SemanticOcTreeNode* src, octomap::OcTreeNode* dst) {
    dst->setLogOdds(src->getLogOdds());
    for (unsigned c = 0; c < 8; ++c) {
      if (!from.nodeChildExists(src, c)) continue;
      octomap::OcTreeNode* child = createNodeChild(dst, c);
      Copy(from, from.getNodeChild(src, c), child);
    }
  }
};

void WriteAtomically(const std::filesystem::path& path,
                     const std::function<bool(const std::string&)>& write) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  if (!write(tmp.string())) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("cannot write " + tmp.string());
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp.string() + ": " + ec.message());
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
  WriteAtomically(base / kOtName, [&](const std::string& p) { return tree_->write(p); });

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
  WriteAtomically(base / kStateName, [&](const std::string& p) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    return out && state.SerializeToOstream(&out) && out.flush();
  });
  log::Info("octree") << "snapshot written to " << dir << " (version " << version_ << ", "
                      << tree_->size() << " nodes)";
}

void SemanticMap::RestoreSnapshot(const std::string& dir) {
  const std::filesystem::path base(dir);
  MapSnapshotState state;
  {
    std::ifstream in(base / kStateName, std::ios::binary);
    if (!in) throw std::runtime_error("cannot open " + (base / kStateName).string());
    if (!state.ParseFromIstream(&in)) {
      throw std::runtime_error("cannot parse " + (base / kStateName).string());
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
  RebuildBlockIndex();
  log::Info("octree") << "snapshot restored from " << dir << " (version " << version_ << ", "
                      << tree_->size() << " nodes)";
}

void SemanticMap::ExportOccupancyBt(const std::string& path) const {
  OccupancyCopy copy(*tree_);
  if (!copy.writeBinary(path)) throw std::runtime_error("cannot write " + path);
}

}  // namespace octree
}  // namespace terrain
