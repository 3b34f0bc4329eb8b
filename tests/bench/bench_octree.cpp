// bench_octree: our frame integration vs OctoMap's own insertion into a plain OcTree at
// 1.5 cm, side by side on the same synthetic Kinect v2 frames (512 x 424, 217k pixels).
//
// Scene (rendered once before timing): a bumpy ground z = h(x, y) and a wall at x = 4 m, seen
// by a camera 0.6 m above the ground looking along +x, pitched 25 deg down, moving 10 cm along
// y per frame with a little yaw; 48 frames, integrated cyclically into one growing map (the
// ray-casting variants integrate the first 8 frames only: ~2-4 s per frame each).
//
// Compared (each includes the depth -> map-frame point conversion, per frame):
//   Ours/NoRaycast          SemanticMap::IntegrateFrame, statistics kept (the target)
//   Ours/Raycast            same with free-space ray casting (insertPointCloud semantics)
//   Ours/FreeSpaceProjection  endpoints plus free space by projection (FreeSpaceOptions
//                           PROJECTION: every occupied voxel in view tested against the depth
//                           image; the target: >= 30 frames/s, >= 50x InsertPointCloud)
//   Ours/NoRaycastGeometric  Ours/NoRaycast with per-frame colour normalisation
//                           (colour_normalisation GEOMETRIC: per-point histograms, gains, the
//                           gains applied to the voxel sums); counter colour_ms/frame is the
//                           gain estimate and application alone (not the histogram increments)
//   OctoMap/EndpointKeySet  plain OcTree: KeySet of the endpoint keys, updateNode(key, true)
//                           once per voxel per frame (insertPointCloud without the rays)
//   OctoMap/UpdateNodePerPoint  plain OcTree: updateNode(point, true) for every point
//   OctoMap/InsertPointCloud    plain OcTree: insertPointCloud(cloud, origin) (maxrange -1)
// Counters: frames/s and points/s (rates), bytes per leaf (memoryUsage / leaf count).
// After the run a table gives each method's frames/s (thread CPU time, i.e. one core) and the
// ratio ours / OctoMap.
//
// Publication/every:N/threads:T (terrain-octree's extraction, issue 22; T = the map's
// extraction_threads): frames integrated with free
// space by projection, and every N frames what the node publishes - the features of the
// changed regions (ExtractChangedRegions) and the voxel columns of the changed column regions
// - extracted twice on the same map in the same run: incremental (ExtractColumns, per-block
// cache) and full (ExtractColumnsFull with the cached colour statistics: the extraction before
// the per-block cache). Counters per publication [ms, thread CPU]: features_ms, columns_ms
// (incremental), columns_full_ms, and the ratio full / incremental of the publication cost
// (features + columns); features_wall_ms and columns_wall_ms are the elapsed times (what T
// threads save shows there, not in the thread CPU); the table repeats them. After each publication every published block
// gets a label from its mean colour (the classifier's answer; labels_ms), so the label
// refinement has classes to decide between. N = 1 is the LATENCY policy, N = 10 BATCHED's
// default. Republication: columns republished without a new frame (a ground-plane change, a
// relabelling), incremental against full. GroundPlane: EstimateGroundPlane on the map of all
// 48 frames [ms]. BENCH_OCTREE_EXTENDED=1 turns extended_features on for Publication.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <octomap/OcTree.h>

#include "terrain/octree/semantic_map.h"

namespace {

using terrain::octree::CameraModel;
using terrain::octree::FrameStatus;
using terrain::octree::OctreeOptions;
using terrain::octree::RgbdFrame;
using terrain::octree::SemanticMap;

constexpr int kWidth = 512;
constexpr int kHeight = 424;
constexpr int kFrames = 48;
constexpr double kResolution = 0.015;  // [m]
constexpr double kWallX = 4.0;         // [m]

double GroundHeight(double x, double y) {  // [m]
  return 0.04 * std::sin(1.7 * x) * std::cos(1.3 * y) + 0.015 * std::sin(6.0 * x + 2.0 * y) +
         (std::fmod(std::abs(std::floor(x * 2.0) + std::floor(y * 2.0)), 3.0) == 0 ? 0.02 : 0.0);
}

CameraModel Kinect2() {
  CameraModel c;
  c.fx = 365.0;
  c.fy = 365.0;
  c.cx = 255.5;
  c.cy = 211.5;
  c.depth_scale = 1000.0;  // mm
  c.min_depth = 0.3;
  c.max_depth = 8.0;
  c.width = kWidth;
  c.height = kHeight;
  return c;
}

std::vector<RgbdFrame> RenderFrames() {
  std::vector<RgbdFrame> frames;
  const CameraModel cam = Kinect2();
  for (int f = 0; f < kFrames; ++f) {
    RgbdFrame fr;
    fr.camera = cam;
    fr.tracked = true;
    // Camera optical frame (x right, y down, z forward) -> map (x forward, y left, z up).
    Eigen::Matrix3d optical_to_body;
    optical_to_body << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    const double pitch = 25.0 * M_PI / 180.0, yaw = 0.05 * std::sin(0.4 * f);
    const Eigen::Matrix3d body = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()))
                                     .toRotationMatrix();
    fr.camera_to_map.linear() = body * optical_to_body;
    fr.camera_to_map.translation() = Eigen::Vector3d(0.0, 0.1 * f, 0.6);
    fr.depth = cv::Mat(kHeight, kWidth, CV_16UC1, cv::Scalar(0));
    fr.rgb = cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar(0, 0, 0));
    const Eigen::Vector3d o = fr.camera_to_map.translation();
    for (int v = 0; v < kHeight; ++v)
      for (int u = 0; u < kWidth; ++u) {
        const Eigen::Vector3d ray_c((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
        const Eigen::Vector3d d = fr.camera_to_map.linear() * ray_c;  // z-component of ray_c is 1
        double t = std::numeric_limits<double>::infinity();
        bool wall = false;
        if (d.z() < -1e-6) {
          double tg = -o.z() / d.z();
          for (int it = 0; it < 12; ++it) {  // fixed point on the height field
            const Eigen::Vector3d p = o + tg * d;
            tg = (GroundHeight(p.x(), p.y()) - o.z()) / d.z();
          }
          if (tg > 0) t = tg;
        }
        if (d.x() > 1e-6) {
          const double tw = (kWallX - o.x()) / d.x();
          if (tw > 0 && tw < t && (o + tw * d).z() > GroundHeight(kWallX, (o + tw * d).y())) {
            t = tw;
            wall = true;
          }
        }
        if (!std::isfinite(t)) continue;
        const double depth = t;  // ray_c has z = 1: t is the optical-axis depth [m]
        if (depth >= cam.max_depth || depth < cam.min_depth) continue;
        fr.depth.at<uint16_t>(v, u) = static_cast<uint16_t>(std::lround(depth * 1000.0));
        const Eigen::Vector3d p = o + t * d;
        const int checker = (static_cast<int>(std::floor(p.x() * 5)) + static_cast<int>(std::floor(p.y() * 5))) & 1;
        fr.rgb.at<cv::Vec3b>(v, u) =
            wall ? cv::Vec3b(180, 170, 160)
                 : cv::Vec3b(static_cast<uint8_t>(60 + 40 * checker),
                             static_cast<uint8_t>(120 + 60 * std::sin(p.x() * 3)),
                             static_cast<uint8_t>(50 + 30 * checker));
      }
    frames.push_back(fr);
  }
  return frames;
}

const std::vector<RgbdFrame>& Frames() {
  static const std::vector<RgbdFrame> frames = RenderFrames();
  return frames;
}

// The map-frame points of a frame exactly as SemanticMap computes them.
void ToCloud(const RgbdFrame& f, octomap::Pointcloud* cloud) {
  cloud->clear();
  const CameraModel& c = f.camera;
  const Eigen::Matrix3d r = f.camera_to_map.linear();
  const Eigen::Vector3d t = f.camera_to_map.translation();
  for (int v = 0; v < f.depth.rows; ++v) {
    const uint16_t* row = f.depth.ptr<uint16_t>(v);
    const double ry = (v - c.cy) / c.fy;
    for (int u = 0; u < f.depth.cols; ++u) {
      if (row[u] == 0) continue;
      const double z = row[u] / c.depth_scale;
      if (z < c.min_depth || z >= c.max_depth) continue;
      const Eigen::Vector3d p = r * Eigen::Vector3d((u - c.cx) / c.fx * z, ry * z, z) + t;
      cloud->push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    }
  }
}

size_t ValidPoints(const RgbdFrame& f) {
  size_t n = 0;
  for (int v = 0; v < f.depth.rows; ++v)
    for (int u = 0; u < f.depth.cols; ++u) n += f.depth.at<uint16_t>(v, u) != 0;
  return n;
}

// Per-thread CPU time [s]: the figures are "one core" figures even on a loaded machine.
double ThreadSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::map<std::string, double>& FramesPerSecond() {
  static std::map<std::string, double> fps;
  return fps;
}

template <typename Tree>
void Finish(benchmark::State& state, const std::string& name, size_t frames, size_t points,
            double seconds, const Tree& tree) {
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["points/s"] = benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
  const size_t leafs = tree.getNumLeafNodes();
  state.counters["bytes/leaf"] = leafs ? static_cast<double>(tree.memoryUsage()) / leafs : 0.0;
  state.counters["leafs"] = static_cast<double>(leafs);
  state.counters["node_bytes"] = static_cast<double>(tree.memoryUsageNode());
  FramesPerSecond()[name] = seconds > 0 ? frames / seconds : 0.0;
}

enum class OursMode { kEndpoints, kRaycast, kProjection, kGeometric };

void BM_Ours(benchmark::State& state, OursMode mode) {
  const auto& frames = Frames();
  OctreeOptions opt;
  opt.set_resolution(kResolution);
  opt.set_raycast(mode == OursMode::kRaycast);
  if (mode == OursMode::kProjection) {
    opt.mutable_free_space()->set_mode(terrain::octree::FreeSpaceOptions::PROJECTION);
  }
  if (mode == OursMode::kGeometric) {
    opt.mutable_colour_normalisation()->set_mode(terrain::octree::ColourNormalisationOptions::GEOMETRIC);
  }
  SemanticMap map(opt);
  size_t i = 0, points = 0;
  double seconds = 0;
  for (auto _ : state) {
    const RgbdFrame& f = frames[i++ % frames.size()];
    const double t0 = ThreadSeconds();
    const FrameStatus s = map.IntegrateFrame(f);
    seconds += ThreadSeconds() - t0;
    if (s != FrameStatus::kIntegrated) state.SkipWithError("frame rejected");
    points += ValidPoints(f);
  }
  const char* names[] = {"Ours/NoRaycast", "Ours/Raycast", "Ours/FreeSpaceProjection", "Ours/NoRaycastGeometric"};
  if (mode == OursMode::kGeometric) {
    state.counters["colour_ms/frame"] = 1e3 * map.stats().colour_seconds / static_cast<double>(std::max<size_t>(i, 1));
  }
  if (mode == OursMode::kProjection) {
    state.counters["seen_through"] = static_cast<double>(map.stats().voxels_seen_through);
    state.counters["freed"] = static_cast<double>(map.stats().voxels_freed);
    state.counters["clear_ms/frame"] = 1e3 * map.stats().clear_seconds / static_cast<double>(std::max<size_t>(i, 1));
  }
  Finish(state, names[static_cast<int>(mode)], i, points, seconds, map.tree());
}

std::map<std::string, std::string>& PublicationLines() {
  static std::map<std::string, std::string> lines;
  return lines;
}

// BENCH_OCTREE_EXTENDED=1: Publication with OctreeOptions.extended_features on (the
// descriptors of the classifier's layout "extended", context group included).
bool ExtendedFeaturesFromEnvironment() {
  const char* e = std::getenv("BENCH_OCTREE_EXTENDED");
  return e != nullptr && std::string(e) == "1";
}

void BM_Publication(benchmark::State& state) {
  const auto& frames = Frames();
  const int every = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  OctreeOptions opt;
  opt.set_resolution(kResolution);
  opt.mutable_free_space()->set_mode(terrain::octree::FreeSpaceOptions::PROJECTION);
  opt.set_extraction_threads(threads);
  opt.set_extended_features(ExtendedFeaturesFromEnvironment());
  SemanticMap map(opt);
  size_t i = 0, publications = 0, regions = 0, column_regions = 0, recomputed = 0, kept = 0;
  double features_s = 0, columns_s = 0, full_s = 0, labels_s = 0;
  double features_wall_s = 0, columns_wall_s = 0;  // elapsed (the extraction's threads together)
  const auto wall = [] { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); };
  bool mismatch = false;
  for (auto _ : state) {
    const RgbdFrame& f = frames[i++ % frames.size()];
    if (map.IntegrateFrame(f) != FrameStatus::kIntegrated) state.SkipWithError("frame rejected");
    if (i % static_cast<size_t>(every) != 0) continue;
    ++publications;
    double t0 = ThreadSeconds();
    double w0 = wall();
    const std::vector<terrain::octree::RegionBlocks> features = map.ExtractChangedRegions();
    features_s += ThreadSeconds() - t0;
    features_wall_s += wall() - w0;
    regions += features.size();
    const std::vector<terrain::octree::RegionKey> changed = map.TakeChangedColumnRegions();
    column_regions += changed.size();
    std::vector<terrain::octree::VoxelColumns> inc, full;
    const size_t cached = map.CachedColumnBlockCount();
    t0 = ThreadSeconds();
    w0 = wall();
    inc = map.ExtractColumns(changed);  // as terrain-octree does: the changed regions together
    columns_s += ThreadSeconds() - t0;
    columns_wall_s += wall() - w0;
    recomputed += map.CachedColumnBlockCount() - cached;  // extraction only adds blocks
    kept += cached;
    t0 = ThreadSeconds();
    for (const auto& r : changed) full.push_back(map.ExtractColumnsFull(r, false));
    full_s += ThreadSeconds() - t0;
    // The classifier's answer to the features, applied before the next publication: a label
    // per block from its mean colour (wall, light or dark checker square).
    t0 = ThreadSeconds();
    for (const auto& region : features)
      for (const auto& b : region.blocks)
        map.SetBlockLabel(b.key, b.mean_rgb[0] > 130.f ? 2 : (b.mean_rgb[0] > 80.f ? 1 : 0));
    labels_s += ThreadSeconds() - t0;
    for (size_t k = 0; k < inc.size(); ++k) {
      mismatch = mismatch || inc[k].z_index != full[k].z_index || inc[k].labels != full[k].labels ||
                 inc[k].elevations != full[k].elevations || inc[k].column_start != full[k].column_start;
    }
  }
  if (mismatch) state.SkipWithError("incremental and full columns differ");
  const double n = static_cast<double>(std::max<size_t>(publications, 1));
  state.counters["features_ms"] = 1e3 * features_s / n;
  state.counters["columns_ms"] = 1e3 * columns_s / n;
  state.counters["columns_full_ms"] = 1e3 * full_s / n;
  state.counters["labels_ms"] = 1e3 * labels_s / n;
  state.counters["features_wall_ms"] = 1e3 * features_wall_s / n;
  state.counters["columns_wall_ms"] = 1e3 * columns_wall_s / n;
  state.counters["blocks_recomputed"] = static_cast<double>(recomputed) / n;
  state.counters["blocks_kept"] = static_cast<double>(kept) / n;
  state.counters["regions"] = static_cast<double>(column_regions) / n;
  const double ratio = (features_s + columns_s) > 0 ? (features_s + full_s) / (features_s + columns_s) : 0.0;
  state.counters["full/incremental"] = ratio;
  char line[420];
  std::snprintf(line, sizeof line,
                "publication every %2d frames, %d extraction thread(s): %5.1f feature + %5.1f column regions; "
                "features %6.1f ms (elapsed %6.1f), columns incremental %6.1f ms (elapsed %6.1f; %.0f blocks "
                "recomputed, %.0f cached), full %6.1f ms; publication full / incremental = %.2f",
                every, threads, static_cast<double>(regions) / n, static_cast<double>(column_regions) / n,
                1e3 * features_s / n, 1e3 * features_wall_s / n, 1e3 * columns_s / n, 1e3 * columns_wall_s / n,
                static_cast<double>(recomputed) / n, static_cast<double>(kept) / n, 1e3 * full_s / n, ratio);
  PublicationLines()["every " + std::to_string(100 + every) + " threads " + std::to_string(100 + threads)] = line;
}

// Republications without a new frame, on the map of all 48 frames with every block labelled:
// a ground-plane change (every region goes out again; the columns do not depend on the plane)
// and the classifier relabelling every block of one region (that region and the neighbours its
// refinement window reaches). Columns of those regions [ms], incremental against full.
void BM_Republication(benchmark::State& state) {
  const auto& frames = Frames();
  OctreeOptions opt;
  opt.set_resolution(kResolution);
  opt.mutable_free_space()->set_mode(terrain::octree::FreeSpaceOptions::PROJECTION);
  SemanticMap map(opt);
  for (const RgbdFrame& f : frames) map.IntegrateFrame(f);
  std::vector<terrain::octree::BlockKey> blocks;
  for (const auto& region : map.ExtractChangedRegions())
    for (const auto& b : region.blocks) {
      map.SetBlockLabel(b.key, b.mean_rgb[0] > 130.f ? 2 : (b.mean_rgb[0] > 80.f ? 1 : 0));
      blocks.push_back(b.key);
    }
  for (const auto& r : map.TakeChangedColumnRegions()) map.ExtractColumns(r);  // warm cache
  double inc_s[2] = {0, 0}, full_s[2] = {0, 0};
  size_t regions[2] = {0, 0};
  int round = 0;
  for (auto _ : state) {
    const int kind = round % 2;  // 0: ground plane, 1: relabelling
    if (kind == 0) {
      terrain::octree::Plane p;
      p.normal = Eigen::Vector3d(0.0, 0.02 * ((round / 2) % 2 == 0 ? 1 : -1), 1.0).normalized();
      p.offset = 0.01 * (round % 5);
      map.SetGroundPlane(p);
      map.ExtractChangedRegions();  // the features (all dirty): not compared here
    } else {
      const auto region = map.RegionOf(blocks[(static_cast<size_t>(round) * 97) % blocks.size()]);
      for (const auto& b : blocks)
        if (map.RegionOf(b) == region) map.SetBlockLabel(b, static_cast<uint8_t>(3 + (round / 2) % 2));
    }
    const auto changed = map.TakeChangedColumnRegions();
    regions[kind] += changed.size();
    double t0 = ThreadSeconds();
    for (const auto& r : changed) benchmark::DoNotOptimize(map.ExtractColumns(r));
    inc_s[kind] += ThreadSeconds() - t0;
    t0 = ThreadSeconds();
    for (const auto& r : changed) benchmark::DoNotOptimize(map.ExtractColumnsFull(r, false));
    full_s[kind] += ThreadSeconds() - t0;
    ++round;
  }
  const double n = std::max(1, round / 2);
  const char* names[2] = {"ground-plane change", "relabelled region"};
  for (int k = 0; k < 2; ++k) {
    char line[240];
    std::snprintf(line, sizeof line,
                  "republication after a %s: %.0f column regions, incremental %.1f ms, full %.1f ms, full / "
                  "incremental = %.1f",
                  names[k], regions[k] / n, 1e3 * inc_s[k] / n, 1e3 * full_s[k] / n,
                  inc_s[k] > 0 ? full_s[k] / inc_s[k] : 0.0);
    PublicationLines()[std::string("republication ") + std::to_string(k)] = line;
  }
  state.counters["plane_columns_ms"] = 1e3 * inc_s[0] / n;
  state.counters["plane_columns_full_ms"] = 1e3 * full_s[0] / n;
  state.counters["relabel_columns_ms"] = 1e3 * inc_s[1] / n;
  state.counters["relabel_columns_full_ms"] = 1e3 * full_s[1] / n;
}

void BM_GroundPlane(benchmark::State& state) {
  OctreeOptions opt;
  opt.set_resolution(kResolution);
  opt.mutable_free_space()->set_mode(terrain::octree::FreeSpaceOptions::PROJECTION);
  SemanticMap map(opt);
  // BENCH_OCTREE_MAP=DIR: a map directory (`terrain map` output, a snapshot) instead of the
  // bench walk, e.g. the campus walk of bench_pipeline_latency.sh's --work DIR.
  const char* dir = std::getenv("BENCH_OCTREE_MAP");
  if (dir != nullptr && *dir != '\0') {
    map.RestoreSnapshot(dir);
  } else {
    for (const RgbdFrame& f : Frames()) map.IntegrateFrame(f);
  }
  double seconds = 0;
  size_t n = 0;
  for (auto _ : state) {
    const double t0 = ThreadSeconds();
    const bool ok = map.EstimateGroundPlane().ok;
    seconds += ThreadSeconds() - t0;
    ++n;
    if (!ok) state.SkipWithError("no ground plane");
  }
  state.counters["estimate_ms"] = 1e3 * seconds / static_cast<double>(std::max<size_t>(n, 1));
  state.counters["leafs"] = static_cast<double>(map.LeafCount());
  char line[240];
  std::snprintf(line, sizeof line, "ground plane estimate on %s (%zu leaves): %.1f ms",
                dir != nullptr && *dir != '\0' ? dir : "the 48-frame map", map.LeafCount(),
                1e3 * seconds / static_cast<double>(std::max<size_t>(n, 1)));
  PublicationLines()["ground plane"] = line;
}

enum class OctoMode { kEndpointKeySet, kUpdateNodePerPoint, kInsertPointCloud };

void BM_OctoMap(benchmark::State& state, OctoMode mode) {
  const auto& frames = Frames();
  octomap::OcTree tree(kResolution);
  octomap::Pointcloud cloud;
  octomap::KeySet keys;
  size_t i = 0, points = 0;
  double seconds = 0;
  for (auto _ : state) {
    const RgbdFrame& f = frames[i++ % frames.size()];
    const double t0 = ThreadSeconds();
    ToCloud(f, &cloud);
    const Eigen::Vector3d o = f.camera_to_map.translation();
    const octomap::point3d origin(float(o.x()), float(o.y()), float(o.z()));
    switch (mode) {
      case OctoMode::kEndpointKeySet:
        keys.clear();
        for (const auto& p : cloud) {
          octomap::OcTreeKey k;
          if (tree.coordToKeyChecked(p, k)) keys.insert(k);
        }
        for (const auto& k : keys) tree.updateNode(k, true);
        break;
      case OctoMode::kUpdateNodePerPoint:
        for (const auto& p : cloud) tree.updateNode(p, true);
        break;
      case OctoMode::kInsertPointCloud:
        tree.insertPointCloud(cloud, origin);
        break;
    }
    seconds += ThreadSeconds() - t0;
    points += cloud.size();
  }
  const char* names[] = {"OctoMap/EndpointKeySet", "OctoMap/UpdateNodePerPoint", "OctoMap/InsertPointCloud"};
  Finish(state, names[static_cast<int>(mode)], i, points, seconds, tree);
}

BENCHMARK_CAPTURE(BM_Ours, NoRaycast, OursMode::kEndpoints)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_Ours, NoRaycastGeometric, OursMode::kGeometric)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_OctoMap, EndpointKeySet, OctoMode::kEndpointKeySet)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_OctoMap, UpdateNodePerPoint, OctoMode::kUpdateNodePerPoint)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_Ours, FreeSpaceProjection, OursMode::kProjection)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_Ours, Raycast, OursMode::kRaycast)->Unit(benchmark::kMillisecond)->Iterations(8);
BENCHMARK_CAPTURE(BM_OctoMap, InsertPointCloud, OctoMode::kInsertPointCloud)->Unit(benchmark::kMillisecond)->Iterations(8);
BENCHMARK(BM_Publication)->Args({1, 1})->Args({1, 2})->Args({10, 1})->Args({10, 2})->Unit(benchmark::kMillisecond)->Iterations(2 * kFrames);
BENCHMARK(BM_Republication)->Unit(benchmark::kMillisecond)->Iterations(8);
BENCHMARK(BM_GroundPlane)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Frames();  // render before any timing
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  const auto& fps = FramesPerSecond();
  std::printf("\n%-28s %12s %14s\n", "method", "frames/s", "vs OctoMap");
  auto ratio = [&](const std::string& ours, const std::string& base) {
    auto a = fps.find(ours), b = fps.find(base);
    return (a != fps.end() && b != fps.end() && b->second > 0) ? a->second / b->second : 0.0;
  };
  for (const auto& kv : fps) std::printf("%-28s %12.2f\n", kv.first.c_str(), kv.second);
  std::printf("ratio Ours/NoRaycast : OctoMap/EndpointKeySet     = %.2f\n", ratio("Ours/NoRaycast", "OctoMap/EndpointKeySet"));
  std::printf("ratio Ours/NoRaycast : OctoMap/UpdateNodePerPoint = %.2f\n", ratio("Ours/NoRaycast", "OctoMap/UpdateNodePerPoint"));
  std::printf("ratio Ours/Raycast   : OctoMap/InsertPointCloud   = %.2f\n", ratio("Ours/Raycast", "OctoMap/InsertPointCloud"));
  std::printf("ratio Ours/FreeSpaceProjection : OctoMap/InsertPointCloud = %.1f\n",
              ratio("Ours/FreeSpaceProjection", "OctoMap/InsertPointCloud"));
  std::printf("ratio Ours/FreeSpaceProjection : Ours/NoRaycast           = %.2f\n",
              ratio("Ours/FreeSpaceProjection", "Ours/NoRaycast"));
  std::printf("ratio Ours/NoRaycastGeometric : Ours/NoRaycast         = %.3f\n",
              ratio("Ours/NoRaycastGeometric", "Ours/NoRaycast"));
  for (const auto& kv : PublicationLines()) std::printf("%s\n", kv.second.c_str());
  return 0;
}
