#pragma once
// SemanticMap: the semantic octree - frame integration (eqs. 1-3), ground plane
// (Algorithm 1), classification blocks with their features, labels, voxel columns, and
// snapshots. Not thread-safe: one thread integrates and extracts (the DDS node serialises).
//
// Integration of one frame:
//   1. validate (tracked, pose, sizes, intrinsics); a rejected frame is counted per reason,
//      logged (rate limited), and leaves the map untouched;
//   2. back-project every valid depth pixel with the intrinsics and transform it with
//      camera_to_map (eq. 1); points are rounded to float as OctoMap's point3d is;
//   3. aggregate the points per voxel key (open-addressing hash map): count, colour sums,
//      elevation sum; with ray casting also the free cells of every ray (OctoMap's
//      computeRayKeys; free cells that hold an endpoint are dropped, as insertPointCloud does);
//   4. sort the voxels in tree (Morton) order and apply them in one pass: one occupancy update
//      per voxel per frame and mean_new = (n * mean + sum) / (n + k) (exact eqs. 2-3);
//   4a. with free_space.mode PROJECTION (before step 4): every occupied voxel in view that the
//      frame sees through gets a free-space update (src/free_space.cpp); a voxel that becomes
//      free loses its statistics;
//   5. mark the touched blocks dirty (features) and their regions changed (columns).
#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>

#include "services/octree/lib/octree_options.pb.h"
#include "terrain/octree/ground_plane.h"
#include "terrain/octree/semantic_octree.h"
#include "terrain/octree/types.h"

namespace terrain {
namespace octree {

struct BlockColourStats;
class FrameAccumulator;  // per-frame scratch (hash maps), reused between frames
class ColourNormaliser;  // per-frame white balance / exposure (colour_normalisation)
struct ColourCache;      // per-block colour statistics for the label refinement
struct ColumnCache;      // per-block published column voxels (ExtractColumns' cache)

class SemanticMap {
 public:
  // Throws std::invalid_argument if the options are inconsistent (e.g. clamping_min >= prob).
  explicit SemanticMap(const OctreeOptions& options);
  ~SemanticMap();
  SemanticMap(const SemanticMap&) = delete;
  SemanticMap& operator=(const SemanticMap&) = delete;

  // --- Integration ------------------------------------------------------------------------
  FrameStatus IntegrateFrame(const RgbdFrame& frame);
  // Points already in the map frame; non-finite points are dropped and counted.
  FrameStatus IntegratePointCloud(const PointCloud& cloud);

  const IntegrationStats& stats() const { return stats_; }
  const OctreeOptions& options() const { return options_; }
  const SemanticOcTree& tree() const { return *tree_; }
  // Increases with every change of voxels, labels or ground plane.
  uint64_t version() const { return version_; }
  // Raises version() to at least `minimum` (a restarted service continues above every version
  // it may have published before it died; see OctreeNode).
  void AdvanceVersion(uint64_t minimum) { version_ = std::max(version_, minimum); }
  double resolution() const { return tree_->getResolution(); }  // [m]
  double block_size() const;  // [m]

  // Bytes of the tree as OctoMap counts them (memoryUsage) and its leaves.
  size_t MemoryUsage() const { return tree_->memoryUsage(); }
  size_t LeafCount() const { return tree_->getNumLeafNodes(); }  // walks the whole tree
  size_t NodeCount() const { return tree_->size(); }             // inner and leaf nodes, O(1)
  // FNV-1a 64 of the content: the resolution, every leaf in tree order (key, depth, occupancy
  // log-odds, point count, mean colour and elevation by bit pattern, label) and the ground
  // plane. Not version() or the integration counters: they count updates, whose batching
  // depends on timing, so a replayed run and the live run that built the same map have equal
  // digests.
  uint64_t ContentDigest() const;

  // --- Ground plane -----------------------------------------------------------------------
  // Algorithm 1 over the occupied voxel centres; stores the plane when it succeeds. A plane
  // that moved beyond the change tolerances marks every block dirty.
  GroundPlaneResult EstimateGroundPlane();
  // What EstimateGroundPlane does with its result (stores and logs a successful plane), for an
  // estimate computed elsewhere from OccupiedVoxelCentres() (terrain-octree's background
  // estimate).
  void ApplyGroundPlaneEstimate(const GroundPlaneResult& g);
  std::optional<Plane> ground_plane() const { return ground_plane_; }
  void SetGroundPlane(const Plane& plane);
  // Centres [m] of the occupied leaves (one per fine voxel; pruned occupied leaves expanded).
  std::vector<Eigen::Vector3d> OccupiedVoxelCentres() const;

  // --- Blocks and regions -----------------------------------------------------------------
  BlockKey BlockOfKey(const octomap::OcTreeKey& key) const;
  BlockKey BlockOfPoint(const Eigen::Vector3d& p) const;
  RegionKey RegionOf(const BlockKey& block) const;
  // Inclusive OctoMap key range of a block / region.
  void BlockKeyRange(const BlockKey& b, octomap::OcTreeKey* min_key, octomap::OcTreeKey* max_key) const;
  void RegionKeyRange(const RegionKey& r, octomap::OcTreeKey* min_key, octomap::OcTreeKey* max_key) const;

  // Regions holding blocks changed since their features were last extracted.
  std::vector<RegionKey> ChangedRegions() const;
  // Every region that has (or had) blocks.
  std::vector<RegionKey> AllRegions() const;
  // All blocks of region r, complete; recomputes only its dirty blocks and clears them.
  // Without a ground plane one is estimated first (if that fails, z = 0 is used).
  RegionBlocks ExtractRegion(const RegionKey& r);
  // ExtractRegion of each of `regions` (distinct), in that order; the blocks to recompute are
  // shared out over OctreeOptions.extraction_threads threads (same result on any number).
  std::vector<RegionBlocks> ExtractRegions(const std::vector<RegionKey>& regions);
  // ExtractRegion of every changed region.
  std::vector<RegionBlocks> ExtractChangedRegions();
  // Features of one block computed now from the voxels (no cache).
  std::optional<BlockFeatures> ComputeBlockFeatures(const BlockKey& b) const;
  // ExtractRegion without the feature cache: every block's features computed now (the
  // reference the incremental extraction must equal; tests and bench_octree). Uses the current
  // ground plane (z = 0 without one) and estimates none; leaves the dirty blocks as they are.
  RegionBlocks ExtractRegionFull(const RegionKey& r) const;
  size_t DirtyBlockCount() const { return dirty_blocks_.size(); }

  // Stores a classifier label in every occupied voxel of the block; returns how many. Only a
  // voxel whose label changed counts as a change (version, changed column regions, caches):
  // the same label again changes nothing.
  size_t SetBlockLabel(const BlockKey& b, uint8_t label);
  // Ground truth: the majority label of the labelled points integrated into block b
  // (kUnknownLabel without class votes). Votes come from RgbdFrame::labels / PointCloud::labels:
  // every point of a frame with labels votes, for its class or, where the label is 255, for
  // "no class" (counted in no_class_votes, never a majority).
  uint8_t GroundTruthLabel(const BlockKey& b, uint64_t* votes = nullptr,
                           uint64_t* no_class_votes = nullptr) const;
  // Writes every block's ground-truth majority label into its voxels; returns blocks labelled.
  size_t ApplyGroundTruthLabels();

  // Occupied voxels of region r per (x, y) column, for the grid stage: those measured by at
  // least column_min_points points and by at least column_min_fraction of the points of the
  // densest voxel within column_window_voxels in their column, each with its surface elevation
  // (the point-weighted mean elevation of the voxels within column_band_voxels). Window and
  // band reach into the regions above and below, so a surface at a region border is treated as
  // one inside a region. Const for the map, but it fills the label refinement's colour cache:
  // not safe to call from two threads at once, like every other method.
  //
  // Incremental: the published voxels of each block (their elevations and refined labels)
  // are cached, and only the blocks whose result can have changed since are recomputed - a
  // block whose voxels changed, the blocks above and below it (window and band), and with
  // label_refinement COLOUR every block whose refinement window (label_window_blocks in x, y,
  // one layer in z) holds a block whose voxels or labels changed. The region is assembled
  // from the cache; the result equals ExtractColumnsFull(r) field by field
  // (octree_incremental_test). Snapshot restore drops the whole cache.
  VoxelColumns ExtractColumns(const RegionKey& r) const;
  // ExtractColumns of each of `regions` (distinct), in that order: the blocks to recompute
  // (their colour statistics, then their columns) and the assembly of the regions are shared
  // out over OctreeOptions.extraction_threads threads. Same result on any number of threads
  // (octree_incremental_test); the caller's thread is one of them.
  std::vector<VoxelColumns> ExtractColumns(const std::vector<RegionKey>& regions) const;
  // The reference extraction: every voxel of region r from the tree in one pass over the
  // region (the algorithm before the per-block cache). `fresh_colours`: the refinement's colour
  // statistics computed now as well (nothing cached is read); otherwise they come from, and
  // fill, the colour cache as ExtractColumns does. Tests and bench_octree.
  VoxelColumns ExtractColumnsFull(const RegionKey& r, bool fresh_colours = true) const;
  // Blocks whose cached column voxels are up to date (ExtractColumns' cache).
  size_t CachedColumnBlockCount() const;
  // Regions whose columns (occupancy or labels) changed since the last call; clears the set.
  std::vector<RegionKey> TakeChangedColumnRegions();

  // --- Snapshots --------------------------------------------------------------------------
  // Writes DIR/octree.ot (this tree, readable by octomap::AbstractOcTree::read) and
  // DIR/map_state.pb (version, ground plane, label votes, counters) through temporary files
  // and renames, as one pair: a failure (ENOSPC, EIO) or a crash at any moment leaves the
  // previous snapshot readable (or, from the commit point on, the new one) and never mixes
  // the two (protocol: src/snapshot.cpp). Throws std::runtime_error naming the file and the
  // OS error, e.g. "DIR/octree.ot not written (DIR/octree.ot.tmp: write failed at byte 40960:
  // No space left on device); the previous file, if any, is kept"; no temporary file remains.
  void SaveSnapshot(const std::string& dir) const;
  // Replaces the map with a snapshot; on any error throws std::runtime_error and the current
  // map is left as it was. Every block is dirty afterwards (all regions get republished).
  void RestoreSnapshot(const std::string& dir);
  // Occupancy only, as a plain octomap::OcTree binary file (.bt, for octovis).
  void ExportOccupancyBt(const std::string& path) const;
  // Occupancy and mean colour per voxel as a plain octomap::ColorOcTree (.ot, tree id
  // "ColorOcTree"): what octovis and any program linking only OctoMap read in colour (our own
  // .ot carries the tree id "SemanticOcTree", which only programs linking this library read).
  void ExportColourOt(const std::string& path) const;
  // Full map as .ot at an arbitrary path.
  void WriteOt(const std::string& path) const;

 private:
  struct BlockVotes {
    std::vector<std::pair<uint8_t, uint64_t>> counts;  // label (255: "no class") -> points
    void Add(uint8_t label, uint64_t n);
    uint8_t Majority(uint64_t* total) const;  // of the class votes; total = their sum
    uint64_t NoClass() const;                 // "no class" votes
  };

  void ConfigureTree(SemanticOcTree* tree) const;
  FrameStatus Reject(FrameStatus status, const std::string& detail);
  bool PoseValid(const Eigen::Isometry3d& pose, std::string* why) const;
  // Gains of the frame from colour_normaliser_, applied to acc_->voxels (mode != NONE).
  void NormaliseFrameColours();
  // Applies the accumulated frame: sorted updates, dirty marking, counters.
  void CommitFrame();
  // Free space by projection (FreeSpaceOptions): adds a free update to the frame's accumulator
  // for every occupied voxel in view that `frame` sees through. Returns their number.
  size_t AddSeenThroughVoxels(const RgbdFrame& frame);
  // The pose-jump guard of FreeSpaceOptions against the previous integrated frame.
  bool PoseJumped(const Eigen::Isometry3d& camera_to_map) const;
  void MarkAllBlocksDirty();
  // Extended features only: marks dirty every registered block whose extended values read one
  // of the `changed` blocks (its context neighbourhood, the column below it; types.h).
  void MarkContextDirty(const std::vector<BlockKey>& changed);
  // The context group of block b's extended values (types.h kNeighbourFill...) into *e, which
  // holds the block's own values; median: its median height [m].
  void ComputeContextFeatures(const BlockKey& b, double median, std::vector<float>* e) const;
  // The header of region r's batch (version, block size, ground plane) in *out, and the keys of
  // its registered blocks in order (ExtractRegion, ExtractRegionFull).
  std::vector<BlockKey> BeginRegion(const RegionKey& r, RegionBlocks* out) const;
  // Block b's voxels or labels changed: drops its colour statistics and the cached column
  // voxels of every block whose result can depend on it (see ExtractColumns).
  void DropCachedColumns(const BlockKey& b);
  // Ensures the colour statistics of every registered block within the refinement window
  // (label_window_blocks in x, y, one layer in z) of the blocks of the box [lo, hi] are in
  // `stats` (computed for those missing).
  void FillWindowColours(const BlockKey& lo, const BlockKey& hi,
                         std::unordered_map<BlockKey, BlockColourStats, KeyHash>* stats) const;
  // Appends to *keys the registered blocks within the refinement window of the blocks of the
  // box [lo, hi] whose colour statistics are not in `stats` (a key may come more than once).
  void ListMissingWindowColours(const BlockKey& lo, const BlockKey& hi,
                                const std::unordered_map<BlockKey, BlockColourStats, KeyHash>& stats,
                                std::vector<BlockKey>* keys) const;
  // Sorts and dedups *keys, computes their colour statistics (on extraction_threads threads)
  // and inserts them into `stats`.
  void ComputeColours(std::vector<BlockKey>* keys,
                      std::unordered_map<BlockKey, BlockColourStats, KeyHash>* stats) const;
  // Marks the columns of region r changed, and those of the region above / below when block b
  // (of region r) is in its top / bottom layer: their window and band reach into r.
  void MarkColumnsChanged(const RegionKey& r, const BlockKey& b);
  void RebuildBlockIndex();
  bool BlockRegistered(const BlockKey& b) const;
  // Colour statistics of block b's occupied voxels with at least column_min_points points.
  void ComputeBlockColours(const BlockKey& b, BlockColourStats* stats) const;
  void AddVotesFromAccumulator();

  OctreeOptions options_;
  std::unique_ptr<SemanticOcTree> tree_;
  std::unique_ptr<FrameAccumulator> acc_;
  std::unique_ptr<ColourNormaliser> colour_normaliser_;  // OctreeOptions.colour_normalisation
  IntegrationStats stats_;
  uint64_t version_ = 0;
  std::optional<Plane> ground_plane_;
  std::optional<Eigen::Isometry3d> last_camera_to_map_;  // of the previous integrated frame

  std::unordered_set<BlockKey, KeyHash> dirty_blocks_;
  std::unordered_map<RegionKey, std::unordered_set<BlockKey, KeyHash>, KeyHash> region_blocks_;
  std::unordered_map<BlockKey, BlockFeatures, KeyHash> feature_cache_;
  std::unordered_set<RegionKey, KeyHash> changed_column_regions_;
  // Colour statistics of blocks for ExtractColumns' label refinement, filled on demand; an
  // entry is dropped when its block's voxels or label change.
  std::unique_ptr<ColourCache> colour_cache_;
  // Published column voxels per block for ExtractColumns, filled on demand; entries dropped
  // by DropCachedColumns.
  std::unique_ptr<ColumnCache> column_cache_;
  std::unordered_map<BlockKey, BlockVotes, KeyHash> votes_;
};

// The map state file of the snapshot in DIR, the one that belongs to DIR/octree.ot:
// DIR/map_state.pb, or DIR/map_state.pb.tmp when a SaveSnapshot stopped (crash, rename
// error) between its commit point and its last rename (src/snapshot.cpp).
std::string SnapshotStatePath(const std::string& dir);

}  // namespace octree
}  // namespace terrain
