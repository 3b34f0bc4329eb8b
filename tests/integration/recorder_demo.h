#pragma once
// A short synthetic run of the pipeline's outputs, published by `terrain-recorder-peer demo`
// for the recorder's Foxglove tests (tests/integration/recorder_foxglove_test.cpp), which
// regenerate the samples here to know what the derived channels must hold. Round i: an RGB-D
// frame (32 x 24, seeded), the camera pose (walking along x; every 5th round LOST), the grid
// tile (i, 0) of 64 x 64 cells at 1.5 cm ("outdoor" classes, a gentle slope, every 11th cell
// unknown) and a heartbeat of a grid service that turns DEGRADED with an error at round 10;
// after the last round two plans across the tiles.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "terrain/testing/random_samples.h"

namespace terrain {
namespace testing {

constexpr uint32_t kDemoTileCells = 64;    // cells per tile side
constexpr double kDemoResolution = 0.015;  // [m]
constexpr uint64_t kDemoInstance = 4242;   // heartbeat instance id
constexpr uint64_t kDemoDegradedRound = 10;
inline const char* kDemoError = "demo: tile queue full";

inline int64_t DemoStamp(uint64_t i) {
  return 1700000000000000000ll + static_cast<int64_t>(i) * 50000000ll;
}

// Cell (cx, cy) of tile (i, 0): NaN (unknown) for every 11th cell.
inline float DemoHeight(uint64_t i, uint32_t cx, uint32_t cy) {
  const uint32_t n = cy * kDemoTileCells + cx;
  if (n % 11 == 0) return std::numeric_limits<float>::quiet_NaN();
  return static_cast<float>(0.001 * static_cast<double>(i * kDemoTileCells + cx) + 0.0005 * cy);
}
inline uint8_t DemoLabel(uint64_t i, uint32_t cx, uint32_t cy) {
  const uint32_t n = cy * kDemoTileCells + cx;
  if (n % 11 == 0) return 255;
  return static_cast<uint8_t>((i + cx / 8 + cy / 16) % 8);
}

inline msg::grid::GridTile DemoTile(uint64_t i) {
  msg::grid::GridTile t;
  t.header().frame_id("map");
  t.header().stamp_ns(DemoStamp(i));
  t.header().sequence_number(i);
  t.key().x(static_cast<int32_t>(i));
  t.key().y(0);
  t.version(1);
  t.resolution(kDemoResolution);
  t.size_x(kDemoTileCells);
  t.size_y(kDemoTileCells);
  t.origin_x(static_cast<double>(i) * kDemoTileCells * kDemoResolution);
  t.origin_y(0.0);
  t.catalogue("outdoor");
  for (uint32_t cy = 0; cy < kDemoTileCells; ++cy) {
    for (uint32_t cx = 0; cx < kDemoTileCells; ++cx) {
      t.heights().push_back(DemoHeight(i, cx, cy));
      t.labels().push_back(DemoLabel(i, cx, cy));
    }
  }
  return t;
}

inline bool DemoTracking(uint64_t i) { return i % 5 != 4; }

inline msg::slam::CameraPose DemoPose(uint64_t i) {
  msg::slam::CameraPose p;
  p.header().frame_id("map");
  p.header().stamp_ns(DemoStamp(i));
  p.header().sequence_number(i);
  p.frame_index(i);
  p.state(DemoTracking(i) ? msg::slam::TRACKING : msg::slam::LOST);
  p.camera_to_map().position().x(0.1 * static_cast<double>(i));
  p.camera_to_map().position().y(0.5);
  p.camera_to_map().position().z(0.4);
  // Optical axis (z) along the map's x: rotation about y by +90 deg, then about x by -90 deg.
  p.camera_to_map().orientation().w(0.5);
  p.camera_to_map().orientation().x(-0.5);
  p.camera_to_map().orientation().y(0.5);
  p.camera_to_map().orientation().z(-0.5);
  p.source("demo");
  return p;
}

inline msg::sensor::RgbdFrame DemoFrame(Rng& rng, uint64_t i) {
  msg::sensor::RgbdFrame f;
  Fill(&f, rng, 32, 24);
  f.header().stamp_ns(DemoStamp(i));
  f.header().sequence_number(i);
  f.frame_index(i);
  return f;
}

inline msg::system::Heartbeat DemoHeartbeat(uint64_t i) {
  msg::system::Heartbeat h;
  h.header().stamp_ns(DemoStamp(i));
  h.instance_id(kDemoInstance);
  h.service("terrain-grid");
  h.host("demo-host");
  h.pid(4242);
  const bool degraded = i >= kDemoDegradedRound;
  h.state(degraded ? msg::system::SERVICE_DEGRADED : msg::system::SERVICE_RUNNING);
  if (degraded) h.last_error(kDemoError);
  h.uptime_s(0.05 * static_cast<double>(i));
  return h;
}

// Plan `n` (1, 2): "demo-<n>", a coarse path of 5 points along the tiles and 3 body states.
inline msg::plan::PlanResult DemoPlan(uint64_t n, int64_t stamp_ns) {
  msg::plan::PlanResult r;
  r.header().frame_id("map");
  r.header().stamp_ns(stamp_ns);
  r.request_id("demo-" + std::to_string(n));
  r.status(msg::plan::PLAN_OK);
  for (int k = 0; k < 5; ++k) {
    msg::common::Point2 p;
    p.x(0.2 + 0.3 * k);
    p.y(0.3 + 0.1 * static_cast<double>(n));
    r.coarse_path().push_back(p);
  }
  for (int s = 0; s < 3; ++s) {
    msg::plan::RobotState st;
    st.body() = {0.2 + 0.6 * s, 0.3 + 0.1 * static_cast<double>(n), 0.12, 0, 0, 0};
    for (int leg = 0; leg < 6; ++leg) {
      st.feet()[leg].x(st.body()[0] + (leg % 3 - 1) * 0.12);
      st.feet()[leg].y(st.body()[1] + (leg < 3 ? 0.15 : -0.15));
      st.feet()[leg].z(0.0);
      st.support()[leg] = (leg + s) % 2 == 0;
    }
    r.states().push_back(st);
  }
  r.statistics().length_m(1.2);
  return r;
}

}  // namespace testing
}  // namespace terrain
