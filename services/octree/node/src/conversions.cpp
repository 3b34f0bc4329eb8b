#include "terrain/octree_node/conversions.h"

#include "terrain/map_types/shard.h"

#include <cmath>
#include <cstring>
#include <utility>

namespace terrain {
namespace octree {

void ToMessage(const BlockFeatures& f, msg::blocks::BlockFeatures* m) {
  ToMessage(f.key, &m->key());
  m->point_count(f.point_count);
  m->voxel_count(f.voxel_count);
  m->mean_rgb(f.mean_rgb);
  m->median_height(f.median_height);
  m->mean_hue(f.mean_hue);
  m->mean_saturation(f.mean_saturation);
  static_assert(kHistogramBins == msg::blocks::HISTOGRAM_BINS, "histogram bins differ from the IDL");
  m->hue_histogram(f.hue_histogram);
  m->saturation_histogram(f.saturation_histogram);
  static_assert(kExtendedFeatureCount == msg::blocks::EXTENDED_FEATURES, "extended features differ from the IDL");
  m->extended(f.extended);
}

BlockFeatures FromMessage(const msg::blocks::BlockFeatures& m) {
  BlockFeatures f;
  f.key = FromMessage(m.key());
  f.point_count = m.point_count();
  f.voxel_count = m.voxel_count();
  f.mean_rgb = m.mean_rgb();
  f.median_height = m.median_height();
  f.mean_hue = m.mean_hue();
  f.mean_saturation = m.mean_saturation();
  f.hue_histogram = m.hue_histogram();
  f.saturation_histogram = m.saturation_histogram();
  f.extended = m.extended();
  return f;
}

void ToMessage(const RegionBlocks& r, int64_t stamp_ns, uint64_t sequence,
               msg::blocks::BlockFeatureBatch* m) {
  map_types::FillHeader(stamp_ns, sequence, "map", &m->header());
  ToMessage(r.region, &m->region());
  m->shard(map_types::ShardOf(r.region));
  m->map_version(r.map_version);
  m->block_size(r.block_size);
  ToMessage(r.ground_plane, &m->ground_plane());
  m->blocks().resize(r.blocks.size());
  for (size_t i = 0; i < r.blocks.size(); ++i) ToMessage(r.blocks[i], &m->blocks()[i]);
}

RegionBlocks FromMessage(const msg::blocks::BlockFeatureBatch& m) {
  RegionBlocks r;
  r.region = FromMessage(m.region());
  r.map_version = m.map_version();
  r.block_size = m.block_size();
  r.ground_plane = FromMessage(m.ground_plane());
  r.blocks.reserve(m.blocks().size());
  for (const auto& b : m.blocks()) r.blocks.push_back(FromMessage(b));
  return r;
}

FrameStatus DecodeFrame(const msg::sensor::RgbdFrame& m, RgbdFrame* frame, std::string* why) {
  switch (map_types::FromMessage(m, frame, why)) {
    case map_types::FrameDecodeStatus::kOk: return FrameStatus::kIntegrated;
    case map_types::FrameDecodeStatus::kBadSize: return FrameStatus::kBadCamera;
    case map_types::FrameDecodeStatus::kBadDepth: return FrameStatus::kBadDepth;
    case map_types::FrameDecodeStatus::kBadColour: return FrameStatus::kBadColour;
  }
  return FrameStatus::kBadCamera;
}

const char* TrackingStateName(msg::slam::TrackingState state) {
  switch (state) {
    case msg::slam::TRACKING: return "TRACKING";
    case msg::slam::LOST: return "LOST";
    case msg::slam::NOT_INITIALIZED: return "NOT_INITIALIZED";
    case msg::slam::UNASSOCIATED: return "UNASSOCIATED";
  }
  return "UNKNOWN_STATE";
}

FrameStatus FromMessage(const msg::slam::CameraPose& m, Eigen::Isometry3d* camera_to_map, std::string* why) {
  if (m.state() != msg::slam::TRACKING) {
    *why = "frame " + std::to_string(m.frame_index()) + ": tracking state " + TrackingStateName(m.state());
    return FrameStatus::kUntracked;
  }
  const auto& p = m.camera_to_map();
  const Eigen::Vector3d t(p.position().x(), p.position().y(), p.position().z());
  Eigen::Quaterniond q(p.orientation().w(), p.orientation().x(), p.orientation().y(), p.orientation().z());
  if (!t.allFinite() || !q.coeffs().allFinite()) {
    *why = "frame " + std::to_string(m.frame_index()) + ": pose contains NaN or inf";
    return FrameStatus::kBadPose;
  }
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-3) {
    *why = "frame " + std::to_string(m.frame_index()) + ": quaternion norm " + std::to_string(norm) + " is not 1";
    return FrameStatus::kBadPose;
  }
  q.normalize();
  *camera_to_map = Eigen::Isometry3d::Identity();
  camera_to_map->linear() = q.toRotationMatrix();
  camera_to_map->translation() = t;
  return FrameStatus::kIntegrated;
}

}  // namespace octree
}  // namespace terrain
