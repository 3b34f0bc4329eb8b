#include "terrain/testing/random_samples.h"

#include <string>

namespace terrain {
namespace testing {
namespace {

double Real(Rng& rng, double lo = -100.0, double hi = 100.0) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
float RealF(Rng& rng) { return static_cast<float>(Real(rng)); }
int32_t Int(Rng& rng, int32_t lo = -1000, int32_t hi = 1000) {
  return std::uniform_int_distribution<int32_t>(lo, hi)(rng);
}
uint64_t U64(Rng& rng) { return rng(); }
uint8_t Byte(Rng& rng) { return static_cast<uint8_t>(rng() & 0xff); }
std::string Text(Rng& rng, size_t max_len = 24) {
  const size_t n = 1 + rng() % max_len;
  std::string s(n, 'a');
  for (auto& c : s) c = static_cast<char>('a' + rng() % 26);
  return s;
}
msg::common::Vector3 Vec(Rng& rng) {
  msg::common::Vector3 v;
  v.x(Real(rng));
  v.y(Real(rng));
  v.z(Real(rng));
  return v;
}
msg::common::Plane PlaneOf(Rng& rng) {
  msg::common::Plane p;
  p.normal(Vec(rng));
  p.offset(Real(rng));
  return p;
}
template <typename Key>
Key Key3(Rng& rng) {
  Key k;
  k.x(Int(rng));
  k.y(Int(rng));
  k.z(Int(rng));
  return k;
}
std::string ShortId(Rng& rng) { return Text(rng, 11); }

}  // namespace

void Fill(msg::common::Header* v, Rng& rng) {
  v->stamp_ns(static_cast<int64_t>(U64(rng) >> 2));
  v->frame_id(Text(rng));
  v->sequence_number(U64(rng));
}

void Fill(msg::common::Pose3* v, Rng& rng) {
  v->position(Vec(rng));
  msg::common::Quaternion q;
  q.x(Real(rng, -1, 1));
  q.y(Real(rng, -1, 1));
  q.z(Real(rng, -1, 1));
  q.w(Real(rng, -1, 1));
  v->orientation(q);
}

void Fill(msg::sensor::RgbdFrame* v, Rng& rng, uint32_t width, uint32_t height) {
  Fill(&v->header(), rng);
  v->frame_index(U64(rng));
  msg::sensor::CameraIntrinsics k;
  k.fx(Real(rng, 100, 1000));
  k.fy(Real(rng, 100, 1000));
  k.cx(Real(rng, 0, width));
  k.cy(Real(rng, 0, height));
  k.width(width);
  k.height(height);
  k.depth_scale(5000.0);
  k.min_depth(0.5);
  k.max_depth(4.5);
  v->intrinsics(k);
  v->depth().resize(static_cast<size_t>(width) * height);
  for (auto& d : v->depth()) d = static_cast<uint16_t>(rng() & 0xffff);
  v->rgb().resize(static_cast<size_t>(width) * height * 3);
  for (auto& c : v->rgb()) c = Byte(rng);
  v->source(Text(rng));
}

void Fill(msg::slam::CameraPose* v, Rng& rng) {
  Fill(&v->header(), rng);
  v->frame_index(U64(rng));
  v->state(static_cast<msg::slam::TrackingState>(rng() % 4));
  Fill(&v->camera_to_map(), rng);
  v->source(Text(rng));
}

void Fill(msg::blocks::BlockFeatureBatch* v, Rng& rng, size_t count) {
  Fill(&v->header(), rng);
  v->region(Key3<msg::blocks::RegionKey>(rng));
  v->shard(static_cast<uint32_t>(rng() % msg::blocks::SHARD_COUNT));
  v->map_version(U64(rng));
  v->block_size(0.18);
  v->ground_plane(PlaneOf(rng));
  v->blocks().resize(count);
  for (auto& b : v->blocks()) {
    b.key(Key3<msg::blocks::BlockKey>(rng));
    b.point_count(static_cast<uint32_t>(rng()));
    b.voxel_count(static_cast<uint32_t>(rng()));
    for (auto& c : b.mean_rgb()) c = RealF(rng);
    b.median_height(RealF(rng));
    b.mean_hue(RealF(rng));
    b.mean_saturation(RealF(rng));
    for (auto& h : b.hue_histogram()) h = RealF(rng);
    for (auto& s : b.saturation_histogram()) s = RealF(rng);
    b.extended().resize(rng() % 2 == 0 ? 0 : msg::blocks::EXTENDED_FEATURES);
    for (auto& e : b.extended()) e = RealF(rng);
  }
}

void Fill(msg::blocks::BlockLabelBatch* v, Rng& rng, size_t count) {
  Fill(&v->header(), rng);
  v->region(Key3<msg::blocks::RegionKey>(rng));
  v->shard(static_cast<uint32_t>(rng() % msg::blocks::SHARD_COUNT));
  v->map_version(U64(rng));
  v->method(static_cast<msg::blocks::ClassifierMethod>(rng() % 3));
  v->catalogue(Text(rng));
  v->model_id(Text(rng));
  v->labels().resize(count);
  for (auto& l : v->labels()) {
    l.key(Key3<msg::blocks::BlockKey>(rng));
    l.label(Byte(rng));
    l.probabilities().resize(8);
    for (auto& p : l.probabilities()) p = RealF(rng);
  }
}

void Fill(msg::blocks::VoxelColumns* v, Rng& rng) {
  Fill(&v->header(), rng);
  v->region(Key3<msg::blocks::RegionKey>(rng));
  v->map_version(U64(rng));
  v->resolution(0.015);
  v->origin_key_x(Int(rng));
  v->origin_key_y(Int(rng));
  v->size_x(4);
  v->size_y(3);
  v->column_start().clear();
  uint32_t offset = 0;
  for (int i = 0; i < 12; ++i) {
    v->column_start().push_back(offset);
    offset += static_cast<uint32_t>(rng() % 4);
  }
  v->column_start().push_back(offset);
  v->z_index().resize(offset);
  for (auto& z : v->z_index()) z = Int(rng);
  v->labels().resize(offset);
  for (auto& l : v->labels()) l = Byte(rng);
  v->elevations().resize(offset);
  for (auto& e : v->elevations()) e = RealF(rng);
  v->ground_plane(PlaneOf(rng));
}

void Fill(msg::grid::GridTile* v, Rng& rng, uint32_t size) {
  Fill(&v->header(), rng);
  msg::grid::TileKey key;
  key.x(Int(rng));
  key.y(Int(rng));
  v->key(key);
  v->version(U64(rng));
  v->resolution(0.015);
  v->origin_x(Real(rng));
  v->origin_y(Real(rng));
  v->size_x(size);
  v->size_y(size);
  v->heights().resize(static_cast<size_t>(size) * size);
  for (auto& h : v->heights()) h = RealF(rng);
  v->labels().resize(static_cast<size_t>(size) * size);
  for (auto& l : v->labels()) l = Byte(rng);
  v->catalogue(Text(rng));
}

void Fill(msg::grid::GridQueryRequest* v, Rng& rng) {
  v->request_id(U64(rng));
  v->client_id(Text(rng));
  v->level(static_cast<msg::grid::GridLevel>(rng() % 2));
  v->min_x(Real(rng));
  v->min_y(Real(rng));
  v->max_x(Real(rng));
  v->max_y(Real(rng));
}

void Fill(msg::grid::GridQueryReply* v, Rng& rng) {
  Fill(&v->header(), rng);
  v->request_id(U64(rng));
  v->client_id(Text(rng));
  v->status(static_cast<msg::grid::GridQueryStatus>(rng() % 3));
  v->message(Text(rng));
  v->level(static_cast<msg::grid::GridLevel>(rng() % 2));
  v->resolution(0.09);
  v->origin_x(Real(rng));
  v->origin_y(Real(rng));
  v->size_x(3);
  v->size_y(2);
  v->heights().resize(6);
  for (auto& h : v->heights()) h = RealF(rng);
  v->labels().resize(6);
  for (auto& l : v->labels()) l = Byte(rng);
  v->class_count(8);
  v->class_probabilities().resize(48);
  for (auto& p : v->class_probabilities()) p = RealF(rng);
}

void Fill(msg::plan::PlanRequest* v, Rng& rng) {
  Fill(&v->header(), rng);
  v->request_id(ShortId(rng));
  msg::common::Pose2 a, b;
  a.x(Real(rng)); a.y(Real(rng)); a.yaw(Real(rng, -3, 3));
  b.x(Real(rng)); b.y(Real(rng)); b.yaw(Real(rng, -3, 3));
  v->start(a);
  v->goal(b);
  v->class_weights().resize(3);
  for (auto& w : v->class_weights()) {
    w.class_id(Byte(rng));
    w.weight(Real(rng, 0, 10));
  }
  msg::plan::PlanOptions o;
  o.geometric_only(rng() % 2 == 0);
  o.full_plan(rng() % 2 == 0);
  o.time_limit_s(Real(rng, 0, 60));
  o.gait(static_cast<msg::plan::Gait>(rng() % 3));
  v->options(o);
}

void Fill(msg::plan::PlanCancel* v, Rng& rng) {
  Fill(&v->header(), rng);
  v->request_id(ShortId(rng));
}

void Fill(msg::plan::PlanResult* v, Rng& rng, size_t states) {
  Fill(&v->header(), rng);
  v->request_id(ShortId(rng));
  v->status(static_cast<msg::plan::PlanStatus>(rng() % 6));
  v->message(Text(rng));
  v->coarse_path().resize(7);
  for (auto& p : v->coarse_path()) {
    p.x(Real(rng));
    p.y(Real(rng));
  }
  v->states().resize(states);
  for (auto& s : v->states()) {
    for (auto& b : s.body()) b = Real(rng);
    for (auto& f : s.feet()) f = Vec(rng);
    for (auto& sup : s.support()) sup = (rng() % 2) == 0;
  }
  v->transitions().resize(states > 0 ? states - 1 : 0);
  for (auto& t : v->transitions()) {
    t.phases().resize(2);
    for (auto& phase : t.phases()) {
      for (auto& b : phase.body_start()) b = Real(rng);
      for (auto& b : phase.body_end()) b = Real(rng);
      for (auto& f : phase.feet_start()) f = Vec(rng);
      for (auto& s : phase.support()) s = (rng() % 2) == 0;
      phase.swings().resize(2);
      for (auto& sw : phase.swings()) {
        sw.leg(static_cast<uint8_t>(rng() % 6));
        sw.points().resize(5);
        for (auto& p : sw.points()) p = Vec(rng);
      }
    }
  }
  msg::plan::PlanStatistics st;
  st.length_m(Real(rng, 0, 20));
  st.planning_time_s(Real(rng, 0, 20));
  st.mean_spherical_variance(Real(rng, 0, 1));
  st.class_probability().resize(3);
  for (auto& cp : st.class_probability()) {
    cp.class_id(Byte(rng));
    cp.probability(Real(rng, 0, 1));
  }
  st.rrt_iterations(static_cast<uint32_t>(rng()));
  st.replans(static_cast<uint32_t>(rng() % 100));
  v->statistics(st);
}

void Fill(msg::plan::PlanProgress* v, Rng& rng) {
  Fill(&v->header(), rng);
  v->request_id(ShortId(rng));
  v->status(msg::plan::PLAN_IN_PROGRESS);
  v->iterations(static_cast<uint32_t>(rng()));
  v->distance_covered_m(Real(rng, 0, 10));
  v->distance_total_m(Real(rng, 10, 20));
}

void Fill(msg::system::Heartbeat* v, Rng& rng) {
  Fill(&v->header(), rng);
  v->instance_id(U64(rng));
  v->service(Text(rng));
  v->host(Text(rng));
  v->pid(static_cast<uint32_t>(rng()));
  v->state(static_cast<msg::system::ServiceState>(rng() % 5));
  v->rate_hz(Real(rng, 0, 100));
  v->queue_depth(static_cast<uint32_t>(rng() % 1000));
  v->last_error(Text(rng));
  v->uptime_s(Real(rng, 0, 1e5));
  v->counters().resize(3);
  for (auto& c : v->counters()) {
    c.name(Text(rng));
    c.value(U64(rng));
  }
}

}  // namespace testing
}  // namespace terrain
