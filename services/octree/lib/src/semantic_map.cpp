#include "terrain/octree/semantic_map.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <octomap/OcTreeKey.h>

#include "colour_normalisation.h"
#include "frame_accumulator.h"
#include "label_refinement.h"
#include "terrain/core/hash.h"
#include "terrain/core/logging.h"
#include "terrain/core/parallel.h"

namespace terrain {
namespace octree {

namespace {

constexpr const char* kLog = "octree";
constexpr int kKeyOffset = 32768;  // OctoMap's tree_max_val for 16 levels

using map_types::FloorDiv;

}  // namespace

// Voxel column helpers and the per-block cache (used by ExtractColumns, section below).
namespace {

// A voxel with points in a gathered box.
struct ColumnEntry {
  uint32_t column;  // (y - y0) * size_x + (x - x0) in the box's own column numbering
  int32_t z;        // fine voxel index
  const SemanticOcTreeNode* node;  // its leaf (count, mean elevation and colour, label)
};

// The column rule's parameters (OctreeOptions column_*).
struct ColumnRule {
  uint32_t min_points = 0;
  double min_fraction = 0.0;
  int32_t window = 0;  // [voxels]
  int32_t band = 0;    // [voxels]
};

// Every voxel with points (occupied or, with ray casting, cleared again: its points are
// measurements of the surface band all the same) in the box [lo, hi], pruned leaves expanded
// and clipped to the box, sorted by (column, z). Columns are numbered from (x0, y0) with
// size_x columns per row.
void CollectColumnEntries(const SemanticOcTree& t, const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi,
                          int x0, int y0, uint32_t size_x, std::vector<ColumnEntry>* entries) {
  std::vector<ColumnEntry> found;  // in the tree's order
  found.reserve(entries->capacity());
  t.ForEachLeafInBox(lo, hi, [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key, unsigned depth) {
    if (node.count() == 0) return;
    const int level = static_cast<int>(t.getTreeDepth()) - static_cast<int>(depth);
    const int half = level == 0 ? 0 : (1 << (level - 1));
    int a[3], b[3];
    for (int i = 0; i < 3; ++i) {
      a[i] = std::max<int>(lo[i], key[i] - half);
      b[i] = std::min<int>(hi[i], level == 0 ? key[i] : key[i] + half - 1);
    }
    for (int x = a[0]; x <= b[0]; ++x)
      for (int y = a[1]; y <= b[1]; ++y)
        for (int z = a[2]; z <= b[2]; ++z) {
          const uint32_t cx = static_cast<uint32_t>(x - x0);
          const uint32_t cy = static_cast<uint32_t>(y - y0);
          found.push_back(ColumnEntry{cy * size_x + cx, z - kKeyOffset, &node});
        }
  });
  // Sorted by (column, z): a counting sort by column (the box's columns are few, the entries
  // many), then each column's few entries by z. A voxel comes once, so the order is unique.
  uint32_t columns = 0;
  for (const ColumnEntry& e : found) columns = std::max(columns, e.column + 1);
  std::vector<uint32_t> start(static_cast<size_t>(columns) + 1, 0);
  for (const ColumnEntry& e : found) ++start[e.column + 1];
  for (uint32_t c = 0; c < columns; ++c) start[c + 1] += start[c];
  entries->resize(found.size());
  std::vector<uint32_t> next(start.begin(), start.end() - 1);
  for (const ColumnEntry& e : found) (*entries)[next[e.column]++] = e;
  for (uint32_t c = 0; c < columns; ++c) {
    const auto first = entries->begin() + start[c], last = entries->begin() + start[c + 1];
    if (last - first > 1) {
      std::sort(first, last, [](const ColumnEntry& p, const ColumnEntry& q) { return p.z < q.z; });
    }
  }
}

// The column rule over sorted entries: calls emit(entry, elevation) for every published voxel
// (z in [z_lo, z_hi], occupied, at least min_points points and min_fraction of the densest
// voxel within `window`; elevation = point-weighted mean elevation within `band`), in (column,
// z) order. Columns are short (a few voxels to a few tens), so window and band are scanned
// directly.
template <typename Emit>
void ForEachPublishedVoxel(const SemanticOcTree& t, const std::vector<ColumnEntry>& entries, int32_t z_lo,
                           int32_t z_hi, const ColumnRule& rule, Emit&& emit) {
  const int32_t reach = std::max(rule.window, rule.band);
  for (size_t begin = 0; begin < entries.size();) {
    size_t end = begin;
    while (end < entries.size() && entries[end].column == entries[begin].column) ++end;
    for (size_t k = begin; k < end; ++k) {
      const ColumnEntry& e = entries[k];
      const SemanticOcTreeNode& node = *e.node;
      if (e.z < z_lo || e.z > z_hi || node.count() < rule.min_points || !t.isNodeOccupied(node)) continue;
      uint32_t densest = 0;
      double points = 0.0, sum_z = 0.0;
      const auto visit = [&](const ColumnEntry& o) {
        const uint32_t c = o.node->count();
        if (std::abs(o.z - e.z) <= rule.window) densest = std::max(densest, c);
        if (std::abs(o.z - e.z) <= rule.band) {
          points += c;
          sum_z += static_cast<double>(c) * o.node->mean_elevation();
        }
      };
      for (size_t j = k; j-- > begin && entries[j].z >= e.z - reach;) visit(entries[j]);
      for (size_t j = k; j < end && entries[j].z <= e.z + reach; ++j) visit(entries[j]);
      if (static_cast<double>(node.count()) < rule.min_fraction * densest) continue;
      emit(e, static_cast<float>(sum_z / points));
    }
    begin = end;
  }
}

}  // namespace

// The published voxels of one block's columns, in the VoxelColumns layout of the block alone
// (column c = (y - y0) * block_size_voxels + (x - x0)).
struct ColumnSegment {
  std::vector<uint32_t> start;  // block_size_voxels^2 + 1 offsets
  std::vector<int32_t> z_index;
  std::vector<uint8_t> labels;
  std::vector<float> elevations;
};

struct ColumnCache {
  std::unordered_map<BlockKey, ColumnSegment, KeyHash> segments;
};

const char* FrameStatusName(FrameStatus status) {
  switch (status) {
    case FrameStatus::kIntegrated: return "integrated";
    case FrameStatus::kUntracked: return "untracked";
    case FrameStatus::kBadPose: return "bad_pose";
    case FrameStatus::kBadDepth: return "bad_depth";
    case FrameStatus::kBadColour: return "bad_colour";
    case FrameStatus::kBadLabels: return "bad_labels";
    case FrameStatus::kBadCamera: return "bad_camera";
    case FrameStatus::kBadCloud: return "bad_cloud";
    case FrameStatus::kCount: break;
  }
  return "unknown";
}

SemanticMap::SemanticMap(const OctreeOptions& options)
    : options_(options),
      acc_(std::make_unique<FrameAccumulator>()),
      colour_normaliser_(std::make_unique<ColourNormaliser>(options.colour_normalisation())),
      colour_cache_(std::make_unique<ColourCache>()),
      column_cache_(std::make_unique<ColumnCache>()) {
  if (!(options_.resolution() > 0)) throw std::invalid_argument("octree: resolution must be > 0");
  if (options_.block_size_voxels() < 1 || options_.region_size_blocks() < 1) {
    throw std::invalid_argument("octree: block_size_voxels and region_size_blocks must be >= 1");
  }
  if (!(options_.clamping_min() < options_.occupancy_threshold() &&
        options_.occupancy_threshold() < options_.clamping_max())) {
    throw std::invalid_argument(
        "octree: need clamping_min < occupancy_threshold < clamping_max");
  }
  if (!(options_.prob_miss() < options_.occupancy_threshold() &&
        options_.prob_hit() > options_.occupancy_threshold())) {
    throw std::invalid_argument("octree: need prob_miss < occupancy_threshold < prob_hit");
  }
  if (!(options_.free_space().prob_miss() > 0 && options_.free_space().prob_miss() < options_.occupancy_threshold())) {
    throw std::invalid_argument("octree: need 0 < free_space.prob_miss < occupancy_threshold");
  }
  if (options_.column_window_voxels() > options_.block_size_voxels() ||
      options_.column_band_voxels() > options_.block_size_voxels()) {
    throw std::invalid_argument(
        "octree: column_window_voxels and column_band_voxels must not exceed block_size_voxels (" +
        std::to_string(options_.block_size_voxels()) + ")");
  }
  if (!(options_.column_min_fraction() >= 0.0 && options_.column_min_fraction() <= 1.0)) {
    throw std::invalid_argument("octree: column_min_fraction must be in [0, 1]");
  }
  if (options_.extraction_threads() < 1 || options_.extraction_threads() > 64) {
    throw std::invalid_argument("octree: extraction_threads must be in [1, 64], got " +
                                std::to_string(options_.extraction_threads()));
  }
  const double key_span = kKeyOffset * options_.resolution();  // [m] half extent of the keys
  if (options_.max_pose_distance() >= key_span) {
    const double bound = 0.95 * key_span;
    log::Warn(kLog) << "max_pose_distance " << options_.max_pose_distance()
                    << " m is beyond the key range +-" << key_span << " m at resolution "
                    << options_.resolution() << " m; using " << bound << " m";
    options_.set_max_pose_distance(bound);
  }
  tree_ = std::make_unique<SemanticOcTree>(options_.resolution());
  ConfigureTree(tree_.get());
}

SemanticMap::~SemanticMap() = default;

void SemanticMap::ConfigureTree(SemanticOcTree* tree) const {
  tree->setProbHit(options_.prob_hit());
  tree->setProbMiss(options_.prob_miss());
  tree->setClampingThresMin(options_.clamping_min());
  tree->setClampingThresMax(options_.clamping_max());
  tree->setOccupancyThres(options_.occupancy_threshold());
}

double SemanticMap::block_size() const {
  return options_.resolution() * options_.block_size_voxels();
}

FrameStatus SemanticMap::Reject(FrameStatus status, const std::string& detail) {
  const uint64_t n = ++stats_.frames_rejected[static_cast<size_t>(status)];
  const uint64_t every = static_cast<uint64_t>(options_.log_every_n_rejections());
  if (n <= every || n % every == 0) {
    log::Warn(kLog) << "frame rejected (" << FrameStatusName(status) << ", #" << n
                    << "): " << detail;
  }
  return status;
}

bool SemanticMap::PoseValid(const Eigen::Isometry3d& pose, std::string* why) const {
  const Eigen::Matrix4d& m = pose.matrix();
  if (!m.allFinite()) {
    *why = "pose contains NaN or inf";
    return false;
  }
  const Eigen::Matrix3d r = pose.linear();
  const double ortho = (r.transpose() * r - Eigen::Matrix3d::Identity()).norm();
  if (ortho > 1e-3 || r.determinant() < 0) {
    *why = "pose rotation is not orthonormal (|R^T R - I| = " + std::to_string(ortho) + ")";
    return false;
  }
  const double dist = pose.translation().norm();
  if (dist > options_.max_pose_distance()) {
    *why = "camera " + std::to_string(dist) + " m from the map origin, beyond max_pose_distance " +
           std::to_string(options_.max_pose_distance()) + " m";
    return false;
  }
  return true;
}

FrameStatus SemanticMap::IntegrateFrame(const RgbdFrame& frame) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!frame.tracked) return Reject(FrameStatus::kUntracked, "tracking state is not 'tracked'");
  std::string why;
  if (!PoseValid(frame.camera_to_map, &why)) return Reject(FrameStatus::kBadPose, why);
  const CameraModel& cam = frame.camera;
  if (!(std::isfinite(cam.fx) && std::isfinite(cam.fy) && std::isfinite(cam.cx) &&
        std::isfinite(cam.cy) && cam.fx > 0 && cam.fy > 0 && std::isfinite(cam.depth_scale) &&
        cam.depth_scale > 0 && std::isfinite(cam.min_depth) && std::isfinite(cam.max_depth) &&
        cam.min_depth >= 0 && cam.min_depth < cam.max_depth)) {
    return Reject(FrameStatus::kBadCamera, "intrinsics / depth range not finite and positive");
  }
  if (frame.depth.empty() || frame.depth.type() != CV_16UC1) {
    return Reject(FrameStatus::kBadDepth, "depth image empty or not 16-bit single channel");
  }
  const int w = frame.depth.cols;
  const int h = frame.depth.rows;
  if ((cam.width > 0 && cam.width != w) || (cam.height > 0 && cam.height != h)) {
    return Reject(FrameStatus::kBadDepth, "depth image is " + std::to_string(w) + "x" +
                                              std::to_string(h) + ", camera model says " +
                                              std::to_string(cam.width) + "x" +
                                              std::to_string(cam.height));
  }
  if (frame.rgb.empty() || frame.rgb.type() != CV_8UC3 || frame.rgb.cols != w ||
      frame.rgb.rows != h) {
    return Reject(FrameStatus::kBadColour, "colour image missing, not 8-bit RGB, or not " +
                                               std::to_string(w) + "x" + std::to_string(h));
  }
  const bool with_labels = !frame.labels.empty();
  if (with_labels &&
      (frame.labels.type() != CV_8UC1 || frame.labels.cols != w || frame.labels.rows != h)) {
    return Reject(FrameStatus::kBadLabels, "label image not 8-bit single channel of the depth size");
  }

  FrameAccumulator& acc = *acc_;
  acc.Clear();
  ColourNormaliser& norm = *colour_normaliser_;
  const bool normalise = norm.enabled();
  norm.Clear();
  const Eigen::Matrix3d rot = frame.camera_to_map.linear();
  const Eigen::Vector3d trans = frame.camera_to_map.translation();
  const double inv_scale = 1.0 / cam.depth_scale;  // [m per depth unit]
  std::vector<double> rx(static_cast<size_t>(w));
  for (int u = 0; u < w; ++u) rx[static_cast<size_t>(u)] = (u - cam.cx) / cam.fx;
  const bool raycast = options_.raycast();
  const double max_range = options_.max_range();
  const octomap::point3d origin(static_cast<float>(trans.x()), static_cast<float>(trans.y()),
                                static_cast<float>(trans.z()));
  octomap::KeyRay ray;
  uint64_t invalid = 0, outside = 0, beyond = 0, used = 0;
  const double key_range = tree_->getResolution() * 32768.0;  // [m] 16-bit keys around 0

  for (int v = 0; v < h; ++v) {
    const uint16_t* drow = frame.depth.ptr<uint16_t>(v);
    const cv::Vec3b* crow = frame.rgb.ptr<cv::Vec3b>(v);
    const uint8_t* lrow = with_labels ? frame.labels.ptr<uint8_t>(v) : nullptr;
    const double ry = (v - cam.cy) / cam.fy;
    for (int u = 0; u < w; ++u) {
      const uint16_t d = drow[u];
      const double z = d * inv_scale;  // [m]
      if (d == 0 || z < cam.min_depth || z >= cam.max_depth) {
        ++invalid;
        continue;
      }
      const Eigen::Vector3d pc(rx[static_cast<size_t>(u)] * z, ry * z, z);
      const Eigen::Vector3d pm = rot * pc + trans;  // eq. 1
      // Outside the octree's key range, or not finite (a tiny focal length or depth scale from
      // the wire gives inf / 1e300): outside the map. Checked in double, before the float
      // conversion, which is undefined beyond float's range (found by dds_sensor_fuzzer).
      if (!(std::abs(pm.x()) < key_range && std::abs(pm.y()) < key_range && std::abs(pm.z()) < key_range)) {
        ++outside;
        continue;
      }
      const octomap::point3d pf(static_cast<float>(pm.x()), static_cast<float>(pm.y()),
                                static_cast<float>(pm.z()));
      if (raycast && max_range > 0 && (pf - origin).norm() > max_range) {
        const octomap::point3d end = origin + (pf - origin).normalized() * max_range;
        if (tree_->computeRayKeys(origin, end, ray)) {
          for (const auto& k : ray) acc.AddFree(PackKey(k));
        }
        ++beyond;
        continue;
      }
      octomap::OcTreeKey key;
      if (!tree_->coordToKeyChecked(pf, key)) {
        ++outside;
        continue;
      }
      if (raycast && tree_->computeRayKeys(origin, pf, ray)) {
        for (const auto& k : ray) acc.AddFree(PackKey(k));
      }
      const cv::Vec3b& c = crow[u];
      acc.AddPoint(PackKey(key), c[0], c[1], c[2], static_cast<double>(pf.z()));
      if (normalise) norm.Add(c[0], c[1], c[2]);
      ++used;
      // A labelled frame votes for every point: its class, or 255 where the label image says
      // "no class" (GroundTruthLabel counts those apart).
      if (lrow != nullptr) acc.AddLabel(BlockOfKey(key), lrow[u]);
    }
  }
  stats_.points_invalid_depth += invalid;
  stats_.points_outside_map += outside;
  stats_.points_beyond_max_range += beyond;
  stats_.points_integrated += used;
  if (normalise) NormaliseFrameColours();
  if (options_.free_space().mode() == FreeSpaceOptions::PROJECTION) {
    const auto c0 = std::chrono::steady_clock::now();
    if (PoseJumped(frame.camera_to_map)) {
      ++stats_.frames_clearing_skipped;
    } else {
      stats_.voxels_seen_through += AddSeenThroughVoxels(frame);
    }
    stats_.clear_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  }
  last_camera_to_map_ = frame.camera_to_map;
  CommitFrame();
  ++stats_.frames_integrated;
  stats_.last_frame_stamp_ns = std::max(stats_.last_frame_stamp_ns, frame.stamp_ns);
  stats_.integrate_seconds +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return FrameStatus::kIntegrated;
}

FrameStatus SemanticMap::IntegratePointCloud(const PointCloud& cloud) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!cloud.tracked) return Reject(FrameStatus::kUntracked, "tracking state is not 'tracked'");
  if (!cloud.origin.allFinite() || cloud.origin.norm() > options_.max_pose_distance()) {
    return Reject(FrameStatus::kBadPose, "sensor origin not finite or beyond max_pose_distance");
  }
  if (cloud.colours.size() != cloud.points.size() ||
      (!cloud.labels.empty() && cloud.labels.size() != cloud.points.size())) {
    return Reject(FrameStatus::kBadCloud, "colour / label arrays do not match the " +
                                              std::to_string(cloud.points.size()) + " points");
  }
  FrameAccumulator& acc = *acc_;
  acc.Clear();
  ColourNormaliser& norm = *colour_normaliser_;
  const bool normalise = norm.enabled();
  norm.Clear();
  const bool raycast = options_.raycast();
  const double max_range = options_.max_range();
  const octomap::point3d origin(static_cast<float>(cloud.origin.x()),
                                static_cast<float>(cloud.origin.y()),
                                static_cast<float>(cloud.origin.z()));
  octomap::KeyRay ray;
  uint64_t non_finite = 0, outside = 0, beyond = 0, used = 0;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!p.allFinite()) {
      ++non_finite;
      continue;
    }
    const octomap::point3d pf(p.x(), p.y(), p.z());
    if (raycast && max_range > 0 && (pf - origin).norm() > max_range) {
      const octomap::point3d end = origin + (pf - origin).normalized() * max_range;
      if (tree_->computeRayKeys(origin, end, ray)) {
        for (const auto& k : ray) acc.AddFree(PackKey(k));
      }
      ++beyond;
      continue;
    }
    octomap::OcTreeKey key;
    if (!tree_->coordToKeyChecked(pf, key)) {
      ++outside;
      continue;
    }
    if (raycast && tree_->computeRayKeys(origin, pf, ray)) {
      for (const auto& k : ray) acc.AddFree(PackKey(k));
    }
    const auto& c = cloud.colours[i];
    acc.AddPoint(PackKey(key), c[0], c[1], c[2], static_cast<double>(pf.z()));
    if (normalise) norm.Add(c[0], c[1], c[2]);
    ++used;
    if (!cloud.labels.empty()) acc.AddLabel(BlockOfKey(key), cloud.labels[i]);
  }
  if (non_finite > 0) {
    log::Warn(kLog) << "dropped " << non_finite << " NaN/inf points of a cloud of "
                    << cloud.points.size();
  }
  stats_.points_non_finite += non_finite;
  stats_.points_outside_map += outside;
  stats_.points_beyond_max_range += beyond;
  stats_.points_integrated += used;
  if (normalise) NormaliseFrameColours();
  CommitFrame();
  ++stats_.frames_integrated;
  stats_.integrate_seconds +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return FrameStatus::kIntegrated;
}

void SemanticMap::NormaliseFrameColours() {
  const auto t0 = std::chrono::steady_clock::now();
  const std::array<double, 3> gains = colour_normaliser_->Gains();
  ColourNormaliser::Apply(gains, &acc_->voxels);
  stats_.last_colour_gains = gains;
  stats_.colour_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void SemanticMap::CommitFrame() {
  FrameAccumulator& acc = *acc_;
  const float hit = tree_->getProbHitLog();
  const float miss = tree_->getProbMissLog();
  const float seen_through_miss = static_cast<float>(octomap::logodds(options_.free_space().prob_miss()));
  std::vector<VoxelUpdate> updates;
  updates.reserve(acc.voxels.size() + acc.free_keys.size());
  for (const VoxelSums& s : acc.voxels) {
    VoxelUpdate u;
    u.key = UnpackKey(s.key);
    u.morton = MortonCode(u.key);
    u.log_odds = hit;
    u.count = s.count;
    u.sum_r = s.sum_r;
    u.sum_g = s.sum_g;
    u.sum_b = s.sum_b;
    u.sum_z = s.sum_z;
    updates.push_back(u);
  }
  size_t free_count = 0;
  for (size_t i = 0; i < acc.free_keys.size(); ++i) {
    const uint64_t k = acc.free_keys[i];
    if (acc.occupied_index.Contains(k)) continue;  // endpoints win (insertPointCloud)
    VoxelUpdate u;
    u.key = UnpackKey(k);
    u.morton = MortonCode(u.key);
    u.log_odds = acc.free_seen_through[i] != 0 ? seen_through_miss : miss;
    updates.push_back(u);
    ++free_count;
  }
  if (updates.empty()) return;
  std::sort(updates.begin(), updates.end(),
            [](const VoxelUpdate& a, const VoxelUpdate& b) { return a.morton < b.morton; });
  stats_.voxels_freed += tree_->ApplySortedUpdates(updates);
  stats_.voxels_hit += acc.voxels.size();
  stats_.voxels_free += free_count;

  // Dirty blocks (features) and changed regions (columns). The updates are in Morton order,
  // in which a 12-voxel block comes in several runs: the cached columns around each changed
  // block are dropped once, after the loop.
  std::vector<BlockKey> changed;
  bool have_last = false;
  BlockKey last{};
  bool last_registered = false;
  for (const VoxelUpdate& u : updates) {
    const BlockKey b = BlockOfKey(u.key);
    if (!have_last || b != last) {
      last = b;
      have_last = true;
      const RegionKey r = RegionOf(b);
      if (u.count > 0) {
        region_blocks_[r].insert(b);
        last_registered = true;
      } else {
        auto it = region_blocks_.find(r);
        last_registered = it != region_blocks_.end() && it->second.count(b) > 0;
      }
      if (last_registered) {
        dirty_blocks_.insert(b);
        changed.push_back(b);
        MarkColumnsChanged(r, b);
      }
    } else if (!last_registered && u.count > 0) {
      const RegionKey r = RegionOf(b);
      region_blocks_[r].insert(b);
      dirty_blocks_.insert(b);
      changed.push_back(b);
      MarkColumnsChanged(r, b);
      last_registered = true;
    }
  }
  std::sort(changed.begin(), changed.end());
  changed.erase(std::unique(changed.begin(), changed.end()), changed.end());
  for (const BlockKey& b : changed) DropCachedColumns(b);
  if (options_.extended_features()) MarkContextDirty(changed);
  AddVotesFromAccumulator();
  ++version_;
}

void SemanticMap::AddVotesFromAccumulator() {
  for (const LabelRun& run : acc_->label_runs) votes_[run.block].Add(run.label, run.count);
}

void SemanticMap::BlockVotes::Add(uint8_t label, uint64_t n) {
  for (auto& c : counts) {
    if (c.first == label) {
      c.second += n;
      return;
    }
  }
  counts.emplace_back(label, n);
}

uint8_t SemanticMap::BlockVotes::Majority(uint64_t* total) const {
  uint8_t best = kUnknownLabel;
  uint64_t best_n = 0, sum = 0;
  for (const auto& c : counts) {
    if (c.first == kUnknownLabel) continue;  // "no class" votes are not a class
    sum += c.second;
    // Ties go to the smaller class id (deterministic).
    if (c.second > best_n || (c.second == best_n && c.first < best)) {
      best = c.first;
      best_n = c.second;
    }
  }
  if (total != nullptr) *total = sum;
  return best;
}

uint64_t SemanticMap::BlockVotes::NoClass() const {
  for (const auto& c : counts) {
    if (c.first == kUnknownLabel) return c.second;
  }
  return 0;
}

// --- Blocks / regions --------------------------------------------------------------------

BlockKey SemanticMap::BlockOfKey(const octomap::OcTreeKey& key) const {
  const int32_t bs = options_.block_size_voxels();
  return BlockKey{FloorDiv(static_cast<int32_t>(key[0]) - kKeyOffset, bs),
                  FloorDiv(static_cast<int32_t>(key[1]) - kKeyOffset, bs),
                  FloorDiv(static_cast<int32_t>(key[2]) - kKeyOffset, bs)};
}

BlockKey SemanticMap::BlockOfPoint(const Eigen::Vector3d& p) const {
  const double s = block_size();
  return BlockKey{static_cast<int32_t>(std::floor(p.x() / s)),
                  static_cast<int32_t>(std::floor(p.y() / s)),
                  static_cast<int32_t>(std::floor(p.z() / s))};
}

RegionKey SemanticMap::RegionOf(const BlockKey& b) const {
  return map_types::RegionOfBlock(b, options_.region_size_blocks());
}

namespace {
octomap::key_type ClampKey(int64_t k) {
  return static_cast<octomap::key_type>(std::min<int64_t>(65535, std::max<int64_t>(0, k)));
}
}  // namespace

void SemanticMap::BlockKeyRange(const BlockKey& b, octomap::OcTreeKey* min_key,
                                octomap::OcTreeKey* max_key) const {
  const int64_t bs = options_.block_size_voxels();
  const int64_t idx[3] = {b.x, b.y, b.z};
  for (int i = 0; i < 3; ++i) {
    (*min_key)[i] = ClampKey(idx[i] * bs + kKeyOffset);
    (*max_key)[i] = ClampKey(idx[i] * bs + bs - 1 + kKeyOffset);
  }
}

void SemanticMap::RegionKeyRange(const RegionKey& r, octomap::OcTreeKey* min_key,
                                 octomap::OcTreeKey* max_key) const {
  const int64_t n = static_cast<int64_t>(options_.block_size_voxels()) * options_.region_size_blocks();
  const int64_t idx[3] = {r.x, r.y, r.z};
  for (int i = 0; i < 3; ++i) {
    (*min_key)[i] = ClampKey(idx[i] * n + kKeyOffset);
    (*max_key)[i] = ClampKey(idx[i] * n + n - 1 + kKeyOffset);
  }
}

std::vector<RegionKey> SemanticMap::ChangedRegions() const {
  std::unordered_set<RegionKey, KeyHash> set;
  for (const BlockKey& b : dirty_blocks_) set.insert(RegionOf(b));
  std::vector<RegionKey> out(set.begin(), set.end());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<RegionKey> SemanticMap::AllRegions() const {
  std::vector<RegionKey> out;
  out.reserve(region_blocks_.size());
  for (const auto& kv : region_blocks_) out.push_back(kv.first);
  std::sort(out.begin(), out.end());
  return out;
}

RegionBlocks SemanticMap::ExtractRegion(const RegionKey& r) {
  return std::move(ExtractRegions(std::vector<RegionKey>{r}).front());
}

std::vector<RegionBlocks> SemanticMap::ExtractRegions(const std::vector<RegionKey>& regions) {
  if (!ground_plane_) {
    const GroundPlaneResult g = EstimateGroundPlane();
    if (!g.ok) {
      log::Warn(kLog) << "no ground plane (" << g.message << "); heights measured from z = 0";
    }
  }
  std::vector<RegionBlocks> out(regions.size());
  std::vector<std::vector<BlockKey>> keys(regions.size());
  // The blocks to compute now: dirty, or never computed.
  std::vector<BlockKey> todo;
  for (size_t i = 0; i < regions.size(); ++i) {
    keys[i] = BeginRegion(regions[i], &out[i]);
    for (const BlockKey& b : keys[i]) {
      if (dirty_blocks_.count(b) > 0 || feature_cache_.count(b) == 0) todo.push_back(b);
    }
  }
  std::vector<std::optional<BlockFeatures>> computed(todo.size());
  ParallelFor(todo.size(), options_.extraction_threads(),
              [&](size_t i) { computed[i] = ComputeBlockFeatures(todo[i]); });
  for (size_t i = 0; i < todo.size(); ++i) {
    dirty_blocks_.erase(todo[i]);
    if (computed[i]) {
      feature_cache_.insert_or_assign(todo[i], std::move(*computed[i]));
    } else {
      feature_cache_.erase(todo[i]);
    }
  }
  for (size_t i = 0; i < regions.size(); ++i) {
    out[i].blocks.reserve(keys[i].size());
    for (const BlockKey& b : keys[i]) {
      const auto cached = feature_cache_.find(b);
      if (cached != feature_cache_.end()) out[i].blocks.push_back(cached->second);
    }
  }
  return out;
}

RegionBlocks SemanticMap::ExtractRegionFull(const RegionKey& r) const {
  RegionBlocks out;
  for (const BlockKey& b : BeginRegion(r, &out)) {
    std::optional<BlockFeatures> f = ComputeBlockFeatures(b);
    if (f) out.blocks.push_back(std::move(*f));
  }
  return out;
}

std::vector<BlockKey> SemanticMap::BeginRegion(const RegionKey& r, RegionBlocks* out) const {
  out->region = r;
  out->map_version = version_;
  out->block_size = block_size();
  out->ground_plane = ground_plane_.value_or(Plane{});
  auto it = region_blocks_.find(r);
  if (it == region_blocks_.end()) return {};
  std::vector<BlockKey> keys(it->second.begin(), it->second.end());
  std::sort(keys.begin(), keys.end());
  return keys;
}

std::vector<RegionBlocks> SemanticMap::ExtractChangedRegions() { return ExtractRegions(ChangedRegions()); }

void SemanticMap::MarkColumnsChanged(const RegionKey& r, const BlockKey& b) {
  changed_column_regions_.insert(r);
  // The columns of the regions whose window / band (one block layer in z at most) or label
  // window (label_window_blocks in x, y; one layer in z) reach block b.
  const int32_t xy = options_.label_refinement() == OctreeOptions::COLOUR ? options_.label_window_blocks() : 0;
  const int32_t z = (xy > 0 || options_.label_refinement() == OctreeOptions::COLOUR ||
                     options_.column_window_voxels() > 0 || options_.column_band_voxels() > 0)
                        ? 1
                        : 0;
  if (xy == 0 && z == 0) return;
  const RegionKey lo = RegionOf(BlockKey{b.x - xy, b.y - xy, b.z - z});
  const RegionKey hi = RegionOf(BlockKey{b.x + xy, b.y + xy, b.z + z});
  if (lo == r && hi == r) return;
  for (int32_t x = lo.x; x <= hi.x; ++x)
    for (int32_t y = lo.y; y <= hi.y; ++y)
      for (int32_t zz = lo.z; zz <= hi.z; ++zz) {
        const RegionKey n{x, y, zz};
        if (n != r && region_blocks_.count(n) > 0) changed_column_regions_.insert(n);
      }
}

void SemanticMap::MarkAllBlocksDirty() {
  for (const auto& kv : region_blocks_) {
    for (const BlockKey& b : kv.second) dirty_blocks_.insert(b);
  }
}

void SemanticMap::MarkContextDirty(const std::vector<BlockKey>& changed) {
  // Block c reads block b when b is one of its 8 same-layer neighbours or in the 3 x 3 columns
  // up to kContextBlocksAbove layers above it (the context group), or in its own column up to
  // kGroundBlocksBelow layers below it (kHeightAboveLocalGround): c = b - offset.
  for (const BlockKey& b : changed) {
    for (int32_t dz = -kContextBlocksAbove; dz <= kGroundBlocksBelow; ++dz) {
      const int32_t reach = dz <= 0 ? 1 : 0;
      for (int32_t dx = -reach; dx <= reach; ++dx)
        for (int32_t dy = -reach; dy <= reach; ++dy) {
          const BlockKey c{b.x + dx, b.y + dy, b.z + dz};
          if (c != b && BlockRegistered(c)) dirty_blocks_.insert(c);
        }
    }
  }
}

bool SemanticMap::BlockRegistered(const BlockKey& b) const {
  const auto it = region_blocks_.find(RegionOf(b));
  return it != region_blocks_.end() && it->second.count(b) > 0;
}

void SemanticMap::ComputeBlockColours(const BlockKey& b, BlockColourStats* stats) const {
  octomap::OcTreeKey lo, hi;
  BlockKeyRange(b, &lo, &hi);
  const SemanticOcTree& t = *tree_;
  const uint32_t min_points = static_cast<uint32_t>(options_.column_min_points());
  t.ForEachLeafInBox(lo, hi, [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key,
                                 unsigned depth) {
    if (!t.isNodeOccupied(node) || node.count() < min_points) return;
    // A pruned leaf counts once per fine voxel of it inside the block.
    const int level = static_cast<int>(t.getTreeDepth()) - static_cast<int>(depth);
    const int half = level == 0 ? 0 : (1 << (level - 1));
    int64_t voxels = 1;
    for (int i = 0; i < 3; ++i) {
      const int a = std::max<int>(lo[i], key[i] - half);
      const int e = std::min<int>(hi[i], level == 0 ? key[i] : key[i] + half - 1);
      voxels *= e - a + 1;
    }
    const ColourFeature f = ColourFeatureOf(node.mean_r(), node.mean_g(), node.mean_b());
    for (int64_t v = 0; v < voxels; ++v) stats->Add(f, node.label());
  });
}

void SemanticMap::RebuildBlockIndex() {
  colour_cache_->blocks.clear();
  column_cache_->segments.clear();
  region_blocks_.clear();
  feature_cache_.clear();
  dirty_blocks_.clear();
  changed_column_regions_.clear();
  octomap::OcTreeKey lo(0, 0, 0), hi(65535, 65535, 65535);
  tree_->ForEachLeafInBox(lo, hi, [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key,
                                      unsigned depth) {
    if (node.count() == 0) return;
    // A pruned leaf with statistics registers every block it covers.
    const int level = static_cast<int>(tree_->getTreeDepth()) - static_cast<int>(depth);
    const int half = level == 0 ? 0 : (1 << (level - 1));
    const auto k = [](int v) { return static_cast<octomap::key_type>(v); };
    const BlockKey b0 = BlockOfKey(octomap::OcTreeKey(k(key[0] - half), k(key[1] - half), k(key[2] - half)));
    const BlockKey b1 = level == 0 ? b0
                                   : BlockOfKey(octomap::OcTreeKey(k(key[0] + half - 1),
                                                                   k(key[1] + half - 1),
                                                                   k(key[2] + half - 1)));
    for (int32_t x = b0.x; x <= b1.x; ++x)
      for (int32_t y = b0.y; y <= b1.y; ++y)
        for (int32_t z = b0.z; z <= b1.z; ++z) {
          const BlockKey b{x, y, z};
          region_blocks_[RegionOf(b)].insert(b);
        }
  });
  MarkAllBlocksDirty();
  for (const auto& kv : region_blocks_) changed_column_regions_.insert(kv.first);
}

uint64_t SemanticMap::ContentDigest() const {
  Fnv1a64Hasher h;
  h.Add(tree_->getResolution());
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey key = it.getKey();
    h.Add(key[0]);
    h.Add(key[1]);
    h.Add(key[2]);
    h.Add(it.getDepth());
    const SemanticOcTreeNode& node = *it;
    h.Add(node.getLogOdds());
    h.Add(node.count());
    h.Add(node.mean_r());
    h.Add(node.mean_g());
    h.Add(node.mean_b());
    h.Add(node.mean_elevation());
    h.Add(node.label());
  }
  h.Add(ground_plane_.has_value());
  if (ground_plane_) {
    h.Add(ground_plane_->normal.x());
    h.Add(ground_plane_->normal.y());
    h.Add(ground_plane_->normal.z());
    h.Add(ground_plane_->offset);
  }
  return h.value();
}

size_t SemanticMap::SetBlockLabel(const BlockKey& b, uint8_t label) {
  octomap::OcTreeKey lo, hi;
  BlockKeyRange(b, &lo, &hi);
  size_t n = 0, changed = 0;
  const SemanticOcTree& t = *tree_;
  tree_->ForEachLeafInBoxMutable(
      lo, hi,
      [&](const SemanticOcTreeNode& node) { return t.isNodeOccupied(node) && node.count() > 0; },
      [&](SemanticOcTreeNode& node, const octomap::OcTreeKey&, unsigned depth) {
        if (depth != t.getTreeDepth() || !t.isNodeOccupied(node) || node.count() == 0) return;
        changed += node.label() != label ? 1 : 0;
        node.set_label(label);
        ++n;
      });
  // The same label again (the classifier answers every block of every batch) changes nothing:
  // no new version, nothing to republish or recompute.
  if (changed > 0) {
    ++version_;
    DropCachedColumns(b);
    MarkColumnsChanged(RegionOf(b), b);
  }
  return n;
}

uint8_t SemanticMap::GroundTruthLabel(const BlockKey& b, uint64_t* votes,
                                      uint64_t* no_class_votes) const {
  auto it = votes_.find(b);
  if (it == votes_.end()) {
    if (votes != nullptr) *votes = 0;
    if (no_class_votes != nullptr) *no_class_votes = 0;
    return kUnknownLabel;
  }
  if (no_class_votes != nullptr) *no_class_votes = it->second.NoClass();
  return it->second.Majority(votes);
}

size_t SemanticMap::ApplyGroundTruthLabels() {
  size_t blocks = 0;
  for (const auto& kv : votes_) {
    const uint8_t label = kv.second.Majority(nullptr);
    if (label == kUnknownLabel) continue;
    if (SetBlockLabel(kv.first, label) > 0) ++blocks;
  }
  return blocks;
}

std::vector<RegionKey> SemanticMap::TakeChangedColumnRegions() {
  std::vector<RegionKey> out(changed_column_regions_.begin(), changed_column_regions_.end());
  changed_column_regions_.clear();
  std::sort(out.begin(), out.end());
  return out;
}

// --- Voxel columns -----------------------------------------------------------------------
//
// Two ways to the same VoxelColumns: ExtractColumnsFull walks the whole region (plus the
// window / band reach above and below) in one pass, the reference; ExtractColumns assembles
// the region from per-block results (ColumnSegment) cached between calls and recomputes only
// the blocks DropCachedColumns dropped. Both apply the one column rule of
// ForEachPublishedVoxel to entries gathered by CollectColumnEntries.

size_t SemanticMap::CachedColumnBlockCount() const { return column_cache_->segments.size(); }

void SemanticMap::DropCachedColumns(const BlockKey& b) {
  colour_cache_->blocks.erase(b);
  auto& segments = column_cache_->segments;
  if (segments.empty()) return;
  // A block's result reads the voxels of the blocks above and below it (window and band, at
  // most one block) and, with the refinement, the colour statistics of the blocks within
  // label_window_blocks (x, y) and one layer (z): b is in the window of exactly those blocks.
  const int32_t w = options_.label_refinement() == OctreeOptions::COLOUR ? options_.label_window_blocks() : 0;
  for (int32_t dz = -1; dz <= 1; ++dz)
    for (int32_t dy = -w; dy <= w; ++dy)
      for (int32_t dx = -w; dx <= w; ++dx) segments.erase(BlockKey{b.x + dx, b.y + dy, b.z + dz});
}

void SemanticMap::FillWindowColours(const BlockKey& lo, const BlockKey& hi,
                                    std::unordered_map<BlockKey, BlockColourStats, KeyHash>* stats) const {
  std::vector<BlockKey> keys;
  ListMissingWindowColours(lo, hi, *stats, &keys);
  ComputeColours(&keys, stats);
}

void SemanticMap::ListMissingWindowColours(const BlockKey& lo, const BlockKey& hi,
                                           const std::unordered_map<BlockKey, BlockColourStats, KeyHash>& stats,
                                           std::vector<BlockKey>* keys) const {
  const int32_t w = options_.label_window_blocks();
  for (int32_t bz = lo.z - 1; bz <= hi.z + 1; ++bz)
    for (int32_t by = lo.y - w; by <= hi.y + w; ++by)
      for (int32_t bx = lo.x - w; bx <= hi.x + w; ++bx) {
        const BlockKey k{bx, by, bz};
        if (stats.count(k) == 0 && BlockRegistered(k)) keys->push_back(k);
      }
}

void SemanticMap::ComputeColours(std::vector<BlockKey>* keys,
                                 std::unordered_map<BlockKey, BlockColourStats, KeyHash>* stats) const {
  std::sort(keys->begin(), keys->end());
  keys->erase(std::unique(keys->begin(), keys->end()), keys->end());
  std::vector<BlockColourStats> computed(keys->size());
  ParallelFor(keys->size(), options_.extraction_threads(),
              [&](size_t i) { ComputeBlockColours((*keys)[i], &computed[i]); });
  for (size_t i = 0; i < keys->size(); ++i) stats->insert_or_assign((*keys)[i], std::move(computed[i]));
}

namespace {

VoxelColumns ColumnsHeader(const RegionKey& r, uint64_t version, double resolution, int32_t n,
                           const std::optional<Plane>& plane) {
  VoxelColumns out;
  out.region = r;
  out.map_version = version;
  out.resolution = resolution;
  out.origin_key_x = r.x * n;
  out.origin_key_y = r.y * n;
  out.size_x = static_cast<uint32_t>(n);
  out.size_y = static_cast<uint32_t>(n);
  out.ground_plane = plane.value_or(Plane{});
  return out;
}

}  // namespace

VoxelColumns SemanticMap::ExtractColumnsFull(const RegionKey& r, bool fresh_colours) const {
  const int32_t bs = options_.block_size_voxels();
  const int32_t n = bs * options_.region_size_blocks();
  VoxelColumns out = ColumnsHeader(r, version_, resolution(), n, ground_plane_);
  octomap::OcTreeKey lo, hi;
  RegionKeyRange(r, &lo, &hi);
  const ColumnRule rule{static_cast<uint32_t>(options_.column_min_points()), options_.column_min_fraction(),
                        options_.column_window_voxels(), options_.column_band_voxels()};
  // Window and band reach this many voxels into the regions above and below.
  const int32_t reach = std::max(rule.window, rule.band);
  octomap::OcTreeKey box_lo = lo, box_hi = hi;
  box_lo[2] = static_cast<octomap::key_type>(std::max<int32_t>(0, lo[2] - reach));
  box_hi[2] = static_cast<octomap::key_type>(std::min<int32_t>(65535, hi[2] + reach));
  const bool refine = options_.label_refinement() == OctreeOptions::COLOUR;
  std::unordered_map<BlockKey, BlockColourStats, KeyHash> fresh;
  auto* stats = fresh_colours ? &fresh : &colour_cache_->blocks;
  if (refine) {
    // Colour statistics of every block within the refinement window of the region's blocks.
    const int32_t rs = options_.region_size_blocks();
    FillWindowColours(BlockKey{r.x * rs, r.y * rs, r.z * rs},
                      BlockKey{r.x * rs + rs - 1, r.y * rs + rs - 1, r.z * rs + rs - 1}, stats);
  }
  std::vector<ColumnEntry> entries;
  const SemanticOcTree& t = *tree_;
  CollectColumnEntries(t, box_lo, box_hi, lo[0], lo[1], out.size_x, &entries);
  LabelRefiner refiner(*stats, options_.label_window_blocks(), block_size(), options_.label_prior_distance(),
                       static_cast<uint32_t>(bs * bs));
  const size_t columns = static_cast<size_t>(out.size_x) * out.size_y;
  out.column_start.assign(columns + 1, 0);
  out.z_index.reserve(entries.size());
  out.labels.reserve(entries.size());
  out.elevations.reserve(entries.size());
  const int32_t z_lo = static_cast<int32_t>(lo[2]) - kKeyOffset;
  const int32_t z_hi = static_cast<int32_t>(hi[2]) - kKeyOffset;
  ForEachPublishedVoxel(t, entries, z_lo, z_hi, rule, [&](const ColumnEntry& e, float elevation) {
    const SemanticOcTreeNode& node = *e.node;
    ++out.column_start[e.column + 1];
    out.z_index.push_back(e.z);
    if (refine) {
      const uint32_t cx = e.column % out.size_x, cy = e.column / out.size_x;
      const int32_t ix = out.origin_key_x + static_cast<int32_t>(cx);
      const int32_t iy = out.origin_key_y + static_cast<int32_t>(cy);
      const BlockKey block{FloorDiv(ix, bs), FloorDiv(iy, bs), FloorDiv(e.z, bs)};
      const float rgb[3] = {node.mean_r(), node.mean_g(), node.mean_b()};
      const uint32_t column = static_cast<uint32_t>((iy - block.y * bs) * bs + (ix - block.x * bs));
      out.labels.push_back(refiner.Refine(block, column, (ix + 0.5) * resolution(), (iy + 0.5) * resolution(),
                                          rgb, node.label()));
    } else {
      out.labels.push_back(node.label());
    }
    out.elevations.push_back(elevation);
  });
  for (size_t c = 0; c < columns; ++c) out.column_start[c + 1] += out.column_start[c];
  return out;
}

VoxelColumns SemanticMap::ExtractColumns(const RegionKey& r) const {
  return std::move(ExtractColumns(std::vector<RegionKey>{r}).front());
}

std::vector<VoxelColumns> SemanticMap::ExtractColumns(const std::vector<RegionKey>& regions) const {
  const int32_t bs = options_.block_size_voxels();
  const int32_t rs = options_.region_size_blocks();
  const int32_t n = bs * rs;
  const int threads = options_.extraction_threads();
  const bool refine = options_.label_refinement() == OctreeOptions::COLOUR;
  ColumnCache& cache = *column_cache_;

  // The regions' blocks whose results were dropped (or never computed), region by region, and
  // the colour statistics their refinement windows need.
  std::vector<BlockKey> missing;
  std::vector<BlockKey> colours_needed;
  for (const RegionKey& r : regions) {
    const auto region = region_blocks_.find(r);
    if (region == region_blocks_.end()) continue;
    const size_t first = missing.size();
    for (const BlockKey& b : region->second) {
      if (cache.segments.count(b) == 0) missing.push_back(b);
    }
    if (missing.size() == first) continue;
    std::sort(missing.begin() + static_cast<long>(first), missing.end());
    if (refine) {
      // Block by block for a few blocks, else the box that holds every missing block's window
      // once (at most the region's window box, as ExtractColumnsFull reads it): 75 lookups per
      // block for a region recomputed whole were a tenth of the publication.
      const int32_t w = options_.label_window_blocks();
      BlockKey lo = missing[first], hi = missing[first];
      for (size_t i = first; i < missing.size(); ++i) {
        const BlockKey& b = missing[i];
        lo = BlockKey{std::min(lo.x, b.x), std::min(lo.y, b.y), std::min(lo.z, b.z)};
        hi = BlockKey{std::max(hi.x, b.x), std::max(hi.y, b.y), std::max(hi.z, b.z)};
      }
      const int64_t box = int64_t{hi.x - lo.x + 1 + 2 * w} * (hi.y - lo.y + 1 + 2 * w) * (hi.z - lo.z + 3);
      const int64_t per_block = int64_t{2 * w + 1} * (2 * w + 1) * 3 * static_cast<int64_t>(missing.size() - first);
      if (per_block <= box) {
        for (size_t i = first; i < missing.size(); ++i) {
          ListMissingWindowColours(missing[i], missing[i], colour_cache_->blocks, &colours_needed);
        }
      } else {
        ListMissingWindowColours(lo, hi, colour_cache_->blocks, &colours_needed);
      }
    }
  }
  if (refine) ComputeColours(&colours_needed, &colour_cache_->blocks);

  // Runs of missing blocks stacked in z (same x, y, consecutive z, one region): one pass over
  // the tree per run (block by block, the window / band reach would be read again for every
  // block). Runs are independent: each computes its blocks' segments on some thread, from the
  // tree and the colour statistics, which nothing writes meanwhile.
  std::vector<std::pair<size_t, size_t>> runs;  // [begin, end) in `missing`
  for (size_t i = 0; i < missing.size();) {
    size_t j = i + 1;
    while (j < missing.size() && missing[j].x == missing[i].x && missing[j].y == missing[i].y &&
           missing[j].z == missing[j - 1].z + 1 && RegionOf(missing[j]) == RegionOf(missing[i])) {
      ++j;
    }
    runs.emplace_back(i, j);
    i = j;
  }
  std::vector<ColumnSegment> computed(missing.size());
  const ColumnRule rule{static_cast<uint32_t>(options_.column_min_points()), options_.column_min_fraction(),
                        options_.column_window_voxels(), options_.column_band_voxels()};
  const int32_t reach = std::max(rule.window, rule.band);
  const SemanticOcTree& t = *tree_;
  const size_t block_columns = static_cast<size_t>(bs) * static_cast<size_t>(bs);
  ParallelFor(runs.size(), threads, [&](size_t run) {
    const size_t i = runs[run].first, j = runs[run].second;
    LabelRefiner refiner(colour_cache_->blocks, options_.label_window_blocks(), block_size(),
                         options_.label_prior_distance(), static_cast<uint32_t>(bs * bs));
    const BlockKey first = missing[i];
    octomap::OcTreeKey lo, hi, last_lo, last_hi;
    BlockKeyRange(first, &lo, &hi);
    BlockKeyRange(missing[j - 1], &last_lo, &last_hi);
    octomap::OcTreeKey box_lo = lo, box_hi = last_hi;
    box_lo[2] = static_cast<octomap::key_type>(std::max<int32_t>(0, lo[2] - reach));
    box_hi[2] = static_cast<octomap::key_type>(std::min<int32_t>(65535, last_hi[2] + reach));
    std::vector<ColumnEntry> entries;
    CollectColumnEntries(t, box_lo, box_hi, lo[0], lo[1], static_cast<uint32_t>(bs), &entries);
    for (size_t k = i; k < j; ++k) computed[k].start.assign(block_columns + 1, 0);
    const int32_t x0 = static_cast<int32_t>(lo[0]) - kKeyOffset;
    const int32_t y0 = static_cast<int32_t>(lo[1]) - kKeyOffset;
    ForEachPublishedVoxel(
        t, entries, static_cast<int32_t>(lo[2]) - kKeyOffset, static_cast<int32_t>(last_hi[2]) - kKeyOffset, rule,
        [&](const ColumnEntry& e, float elevation) {
          const BlockKey b{first.x, first.y, FloorDiv(e.z, bs)};
          ColumnSegment& seg = computed[i + static_cast<size_t>(b.z - first.z)];
          const SemanticOcTreeNode& node = *e.node;
          ++seg.start[e.column + 1];
          seg.z_index.push_back(e.z);
          if (refine) {
            const int32_t ix = x0 + static_cast<int32_t>(e.column % static_cast<uint32_t>(bs));
            const int32_t iy = y0 + static_cast<int32_t>(e.column / static_cast<uint32_t>(bs));
            const float rgb[3] = {node.mean_r(), node.mean_g(), node.mean_b()};
            seg.labels.push_back(
                refiner.Refine(b, e.column, (ix + 0.5) * resolution(), (iy + 0.5) * resolution(), rgb, node.label()));
          } else {
            seg.labels.push_back(node.label());
          }
          seg.elevations.push_back(elevation);
        });
    for (size_t k = i; k < j; ++k) {
      for (size_t c = 0; c < block_columns; ++c) computed[k].start[c + 1] += computed[k].start[c];
    }
  });
  for (size_t k = 0; k < missing.size(); ++k) cache.segments.insert_or_assign(missing[k], std::move(computed[k]));

  // Assemble each region from the cache (read only now): column by column in the region's
  // order, each column from the blocks of its (x, y) stack in ascending z.
  std::vector<VoxelColumns> out(regions.size());
  ParallelFor(regions.size(), threads, [&](size_t index) {
    const RegionKey& r = regions[index];
    VoxelColumns& o = out[index];
    o = ColumnsHeader(r, version_, resolution(), n, ground_plane_);
    const size_t columns = static_cast<size_t>(n) * static_cast<size_t>(n);
    o.column_start.assign(columns + 1, 0);
    const auto region = region_blocks_.find(r);
    if (region == region_blocks_.end()) return;
    std::vector<const ColumnSegment*> stack(static_cast<size_t>(rs) * rs * rs, nullptr);  // [(by * rs + bx) * rs + bz]
    size_t voxels = 0;
    for (const BlockKey& b : region->second) {
      const ColumnSegment& seg = cache.segments.at(b);
      const int32_t bx = b.x - r.x * rs, by = b.y - r.y * rs, bz = b.z - r.z * rs;
      stack[(static_cast<size_t>(by) * rs + bx) * rs + bz] = &seg;
      voxels += seg.z_index.size();
    }
    o.z_index.reserve(voxels);
    o.labels.reserve(voxels);
    o.elevations.reserve(voxels);
    for (int32_t cy = 0; cy < n; ++cy) {
      const int32_t by = cy / bs, ly = cy % bs;
      for (int32_t cx = 0; cx < n; ++cx) {
        const int32_t bx = cx / bs, lx = cx % bs;
        const size_t lc = static_cast<size_t>(ly) * bs + lx;
        const ColumnSegment* const* blocks = &stack[(static_cast<size_t>(by) * rs + bx) * rs];
        for (int32_t bz = 0; bz < rs; ++bz) {
          const ColumnSegment* seg = blocks[bz];
          if (seg == nullptr) continue;
          const size_t a = seg->start[lc], e = seg->start[lc + 1];
          if (a == e) continue;
          o.z_index.insert(o.z_index.end(), seg->z_index.begin() + static_cast<long>(a),
                           seg->z_index.begin() + static_cast<long>(e));
          o.labels.insert(o.labels.end(), seg->labels.begin() + static_cast<long>(a),
                          seg->labels.begin() + static_cast<long>(e));
          o.elevations.insert(o.elevations.end(), seg->elevations.begin() + static_cast<long>(a),
                              seg->elevations.begin() + static_cast<long>(e));
        }
        o.column_start[static_cast<size_t>(cy) * n + cx + 1] = static_cast<uint32_t>(o.z_index.size());
      }
    }
  });
  return out;
}

// --- Ground plane ------------------------------------------------------------------------

std::vector<Eigen::Vector3d> SemanticMap::OccupiedVoxelCentres() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(tree_->size());  // nodes (a counter), more than the leaves: no reallocation
  const SemanticOcTree& t = *tree_;
  octomap::OcTreeKey lo(0, 0, 0), hi(65535, 65535, 65535);
  t.ForEachLeafInBox(lo, hi, [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key,
                                 unsigned depth) {
    if (!t.isNodeOccupied(node)) return;
    const int level = static_cast<int>(t.getTreeDepth()) - static_cast<int>(depth);
    if (level == 0) {
      out.emplace_back(t.keyToCoord(key[0]), t.keyToCoord(key[1]), t.keyToCoord(key[2]));
      return;
    }
    const int half = 1 << (level - 1);
    for (int x = key[0] - half; x < key[0] + half; ++x)
      for (int y = key[1] - half; y < key[1] + half; ++y)
        for (int z = key[2] - half; z < key[2] + half; ++z)
          out.emplace_back(t.keyToCoord(static_cast<octomap::key_type>(x)),
                           t.keyToCoord(static_cast<octomap::key_type>(y)),
                           t.keyToCoord(static_cast<octomap::key_type>(z)));
  });
  return out;
}

GroundPlaneResult SemanticMap::EstimateGroundPlane() {
  const GroundPlaneResult g = octree::EstimateGroundPlane(OccupiedVoxelCentres(), options_.ground_plane());
  ApplyGroundPlaneEstimate(g);
  return g;
}

void SemanticMap::ApplyGroundPlaneEstimate(const GroundPlaneResult& g) {
  if (g.ok) {
    SetGroundPlane(g.plane);
    log::Info(kLog) << "ground plane n = (" << g.plane.normal.x() << ", " << g.plane.normal.y()
                    << ", " << g.plane.normal.z() << "), d = " << g.plane.offset << " m, "
                    << g.inliers << " inlier voxels, " << g.iterations << " refinements"
                    << (g.gravity_prior_used ? ", gravity prior used" : "");
  }
}

void SemanticMap::SetGroundPlane(const Plane& plane) {
  const bool changed =
      !ground_plane_ ||
      std::atan2(ground_plane_->normal.cross(plane.normal).norm(),
                 ground_plane_->normal.dot(plane.normal)) >
          options_.ground_plane().change_tolerance_angle() ||
      std::abs(ground_plane_->offset - plane.offset) >
          options_.ground_plane().change_tolerance_offset();
  if (!changed) return;
  ground_plane_ = plane;
  ++version_;
  MarkAllBlocksDirty();
  for (const auto& kv : region_blocks_) changed_column_regions_.insert(kv.first);
}

}  // namespace octree
}  // namespace terrain
