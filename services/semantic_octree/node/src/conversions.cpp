#include "terrain/octree_node/conversions.h"

#include "terrain/map_types/shard.h"

#include <cmath>
#include <cstring>
#include <utility>

namespace terrain {
namespace octree {

void ToMessage(const Plane& plane, msg::common::Plane* message) {
  message->normal().x(plane.normal.x());
  message->normal().y(plane.normal.y());
  message->normal().z(plane.normal.z());
  message->offset(plane.offset);
}

Plane FromMessage(const msg::common::Plane& message) {
  Plane p;
  p.normal = Eigen::Vector3d(message.normal().x(), message.normal().y(), message.normal().z());
  p.offset = message.offset();
  return p;
}

void ToMessage(const BlockKey& key, msg::blocks::BlockKey* message) {
  message->x(key.x);
  message->y(key.y);
  message->z(key.z);
}

BlockKey FromMessage(const msg::blocks::BlockKey& message) {
  return BlockKey{message.x(), message.y(), message.z()};
}

void ToMessage(const RegionKey& key, msg::blocks::RegionKey* message) {
  message->x(key.x);
  message->y(key.y);
  message->z(key.z);
}

RegionKey FromMessage(const msg::blocks::RegionKey& message) {
  return RegionKey{message.x(), message.y(), message.z()};
}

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
  return f;
}

void ToMessage(const RegionBlocks& r, int64_t stamp_ns, uint64_t sequence,
               msg::blocks::BlockFeatureBatch* m) {
  m->header().stamp_ns(stamp_ns);
  m->header().frame_id("map");
  m->header().sequence_number(sequence);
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

void ToMessage(const VoxelColumns& c, int64_t stamp_ns, uint64_t sequence, msg::blocks::VoxelColumns* m) {
  m->header().stamp_ns(stamp_ns);
  m->header().frame_id("map");
  m->header().sequence_number(sequence);
  ToMessage(c.region, &m->region());
  m->map_version(c.map_version);
  m->resolution(c.resolution);
  m->origin_key_x(c.origin_key_x);
  m->origin_key_y(c.origin_key_y);
  m->size_x(c.size_x);
  m->size_y(c.size_y);
  m->column_start(c.column_start);
  m->z_index(c.z_index);
  m->labels(c.labels);
  m->elevations(c.elevations);
  ToMessage(c.ground_plane, &m->ground_plane());
}

VoxelColumns FromMessage(const msg::blocks::VoxelColumns& m) {
  VoxelColumns c;
  c.region = FromMessage(m.region());
  c.map_version = m.map_version();
  c.resolution = m.resolution();
  c.origin_key_x = m.origin_key_x();
  c.origin_key_y = m.origin_key_y();
  c.size_x = m.size_x();
  c.size_y = m.size_y();
  c.column_start = m.column_start();
  c.z_index = m.z_index();
  c.labels = m.labels();
  c.elevations = m.elevations();
  c.ground_plane = FromMessage(m.ground_plane());
  return c;
}

FrameStatus FromMessage(const msg::sensor::RgbdFrame& m, RgbdFrame* frame, std::string* why) {
  const msg::sensor::CameraIntrinsics& k = m.intrinsics();
  const std::string name = "frame " + std::to_string(m.frame_index());
  if (k.width() == 0 || k.height() == 0 || k.width() > 16384 || k.height() > 16384) {
    *why = name + ": image size " + std::to_string(k.width()) + "x" + std::to_string(k.height()) +
           " is empty or too large";
    return FrameStatus::kBadCamera;
  }
  const size_t pixels = static_cast<size_t>(k.width()) * k.height();
  if (m.depth().size() != pixels) {
    *why = name + ": depth has " + std::to_string(m.depth().size()) + " values, expected " +
           std::to_string(pixels) + " (" + std::to_string(k.width()) + "x" + std::to_string(k.height()) + ")";
    return FrameStatus::kBadDepth;
  }
  if (m.rgb().size() != 3 * pixels) {
    *why = name + ": rgb has " + std::to_string(m.rgb().size()) + " bytes, expected " + std::to_string(3 * pixels);
    return FrameStatus::kBadColour;
  }
  const int w = static_cast<int>(k.width());
  const int h = static_cast<int>(k.height());
  frame->stamp_ns = m.header().stamp_ns();
  frame->depth.create(h, w, CV_16UC1);
  std::memcpy(frame->depth.data, m.depth().data(), pixels * sizeof(uint16_t));
  frame->rgb.create(h, w, CV_8UC3);
  std::memcpy(frame->rgb.data, m.rgb().data(), 3 * pixels);
  frame->labels.release();
  CameraModel& cam = frame->camera;
  cam.fx = k.fx();
  cam.fy = k.fy();
  cam.cx = k.cx();
  cam.cy = k.cy();
  cam.depth_scale = k.depth_scale();
  cam.min_depth = k.min_depth();
  cam.max_depth = k.max_depth();
  cam.width = w;
  cam.height = h;
  // The library checks the intrinsics themselves (kBadCamera) when the frame is integrated.
  return FrameStatus::kIntegrated;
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
