#include "terrain/msg_conversions/map_types_conversions.h"

#include <cstring>

namespace terrain {
namespace map_types {

void FillHeader(int64_t stamp_ns, uint64_t sequence, const std::string& frame_id,
                msg::common::Header* header) {
  header->stamp_ns(stamp_ns);
  header->frame_id(frame_id);
  header->sequence_number(sequence);
}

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

void ToMessage(const VoxelColumns& c, int64_t stamp_ns, uint64_t sequence,
               msg::blocks::VoxelColumns* m) {
  FillHeader(stamp_ns, sequence, "map", &m->header());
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

void ToMessage(const CameraModel& camera, msg::sensor::CameraIntrinsics* k) {
  k->fx(camera.fx);
  k->fy(camera.fy);
  k->cx(camera.cx);
  k->cy(camera.cy);
  k->width(static_cast<uint32_t>(camera.width));
  k->height(static_cast<uint32_t>(camera.height));
  k->depth_scale(camera.depth_scale);
  k->min_depth(camera.min_depth);
  k->max_depth(camera.max_depth);
}

CameraModel FromMessage(const msg::sensor::CameraIntrinsics& k) {
  CameraModel camera;
  camera.fx = k.fx();
  camera.fy = k.fy();
  camera.cx = k.cx();
  camera.cy = k.cy();
  camera.width = static_cast<int>(k.width());
  camera.height = static_cast<int>(k.height());
  camera.depth_scale = k.depth_scale();
  camera.min_depth = k.min_depth();
  camera.max_depth = k.max_depth();
  return camera;
}

FrameDecodeStatus FromMessage(const msg::sensor::RgbdFrame& m, RgbdFrame* frame, std::string* why) {
  const msg::sensor::CameraIntrinsics& k = m.intrinsics();
  const std::string name = "frame " + std::to_string(m.frame_index());
  if (k.width() == 0 || k.height() == 0 || k.width() > 16384 || k.height() > 16384) {
    *why = name + ": image size " + std::to_string(k.width()) + "x" + std::to_string(k.height()) +
           " is empty or too large";
    return FrameDecodeStatus::kBadSize;
  }
  const size_t pixels = static_cast<size_t>(k.width()) * k.height();
  if (m.depth().size() != pixels) {
    *why = name + ": depth has " + std::to_string(m.depth().size()) + " values, expected " +
           std::to_string(pixels) + " (" + std::to_string(k.width()) + "x" +
           std::to_string(k.height()) + ")";
    return FrameDecodeStatus::kBadDepth;
  }
  if (m.rgb().size() != 3 * pixels) {
    *why = name + ": rgb has " + std::to_string(m.rgb().size()) + " bytes, expected " +
           std::to_string(3 * pixels);
    return FrameDecodeStatus::kBadColour;
  }
  const int w = static_cast<int>(k.width());
  const int h = static_cast<int>(k.height());
  frame->stamp_ns = m.header().stamp_ns();
  frame->depth.create(h, w, CV_16UC1);
  std::memcpy(frame->depth.data, m.depth().data(), pixels * sizeof(uint16_t));
  frame->rgb.create(h, w, CV_8UC3);
  std::memcpy(frame->rgb.data, m.rgb().data(), 3 * pixels);
  frame->labels.release();
  frame->camera = FromMessage(k);
  return FrameDecodeStatus::kOk;
}

}  // namespace map_types
}  // namespace terrain
