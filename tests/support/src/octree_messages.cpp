#include "terrain/testing/octree_messages.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include <Eigen/Geometry>

#include "terrain/dataset/reader.h"
#include "terrain/ingest/conversions.h"
#include "terrain/map_types/shard.h"
#include "terrain/octree_node/conversions.h"
#include "terrain/testing/process.h"

namespace terrain {
namespace testing {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// `terrain sim` campus / seed 3, 20 frames of a 10 m x 10 m world, camera width x height [px]
// (focal length scaled from the Kinect v2 default 365 px at 512 px).
std::string MakeSimDataset(const std::string& name, int width, int height) {
  const std::string d = ::testing::TempDir() + "/" + name;
  fs::remove_all(d);
  const std::string config = d + ".pbtxt";
  const double f = 365.0 * width / 512.0;
  std::ofstream(config) << "camera { width: " << width << " height: " << height << " fx: " << f
                        << " fy: " << f << " }\n";
  std::string out, err;
  const int code =
      RunCommand({BinDir() + "/terrain", "sim", "--scene", "campus", "--seed", "3", "--frames",
                  "20", "--size-x", "10", "--size-y", "10", "--config", config, "--out", d},
                 &out, &err, 300s);
  EXPECT_EQ(code, 0) << err;
  size_t depth_frames = 0;  // the dataset is complete
  std::ifstream index(d + "/depth.txt");
  for (std::string line; std::getline(index, line);)
    depth_frames += !line.empty() && line[0] != '#';
  EXPECT_EQ(depth_frames, 20u) << err;
  return d;
}

void ToPoseMessage(const Eigen::Isometry3d& t, uint64_t index, int64_t stamp,
                   msg::slam::TrackingState state, msg::slam::CameraPose* m) {
  m->header().stamp_ns(stamp);
  m->header().frame_id("map");
  m->frame_index(index);
  m->state(state);
  const Eigen::Quaterniond q(t.rotation());
  m->camera_to_map().position().x(t.translation().x());
  m->camera_to_map().position().y(t.translation().y());
  m->camera_to_map().position().z(t.translation().z());
  m->camera_to_map().orientation().x(q.x());
  m->camera_to_map().orientation().y(q.y());
  m->camera_to_map().orientation().z(q.z());
  m->camera_to_map().orientation().w(q.w());
  m->source("test");
}

// Integrates one (frame, pose) pair the way terrain-octree does: the same converters, then
// the service's ground plane schedule (a function of the frame sequence only). The pose's
// state is ignored (the caller decides what is integrated).
void IntegrateLikeTheService(octree::SemanticMap& map, const msg::sensor::RgbdFrame& fm,
                             const msg::slam::CameraPose& pm, int ground_plane_every_n) {
  octree::RgbdFrame f;
  Eigen::Isometry3d t;
  std::string why;
  msg::slam::CameraPose tracking = pm;
  tracking.state(msg::slam::TRACKING);
  ASSERT_EQ(octree::DecodeFrame(fm, &f, &why), octree::FrameStatus::kIntegrated) << why;
  ASSERT_EQ(octree::FromMessage(tracking, &t, &why), octree::FrameStatus::kIntegrated) << why;
  f.camera_to_map = t;
  f.tracked = true;
  ASSERT_EQ(map.IntegrateFrame(f), octree::FrameStatus::kIntegrated);
  // Every frame while there is no plane, then whenever the integrated-frame count is a
  // multiple of ground_plane_every_n.
  if (!map.ground_plane() ||
      map.stats().frames_integrated % static_cast<uint64_t>(ground_plane_every_n) == 0) {
    map.EstimateGroundPlane();
  }
}

// The frames of a dataset with TRACKING poses, as published.
std::vector<std::pair<msg::sensor::RgbdFrame, msg::slam::CameraPose>> TrackedMessages(
    const std::string& dir, int count) {
  dataset::DatasetReader reader(dir, dataset::DatasetOptions());
  std::vector<std::pair<msg::sensor::RgbdFrame, msg::slam::CameraPose>> out;
  EXPECT_GE(reader.size(), static_cast<size_t>(count));
  for (int i = 0; i < count && static_cast<size_t>(i) < reader.size(); ++i) {
    const dataset::Frame f = reader.Read(static_cast<size_t>(i));
    EXPECT_TRUE(f.camera_to_world.has_value());
    msg::sensor::RgbdFrame fm;
    msg::slam::CameraPose pm;
    ingest::ToMessage(f, reader.camera(), static_cast<uint64_t>(i), static_cast<uint64_t>(i),
                      "sim:campus:3", &fm);
    ToPoseMessage(*f.camera_to_world, static_cast<uint64_t>(i), f.stamp_ns, msg::slam::TRACKING,
                  &pm);
    out.emplace_back(std::move(fm), std::move(pm));
  }
  return out;
}

std::string Describe(const octree::RegionKey& r) {
  return "region (" + std::to_string(r.x) + ", " + std::to_string(r.y) + ", " +
         std::to_string(r.z) + ")";
}

// Empty when `state` equals the reference exactly, else the first difference.
std::string CompareMapState(MapState& state,
                            const std::map<octree::RegionKey, octree::RegionBlocks>& ref_blocks,
                            const std::map<octree::RegionKey, octree::VoxelColumns>& ref_columns) {
  std::lock_guard<std::mutex> lock(state.mutex);
  if (state.features.size() != ref_blocks.size()) {
    return std::to_string(state.features.size()) + " feature regions received, expected " +
           std::to_string(ref_blocks.size());
  }
  if (state.columns.size() != ref_columns.size()) {
    return std::to_string(state.columns.size()) + " column regions received, expected " +
           std::to_string(ref_columns.size());
  }
  for (const auto& [key, ref] : ref_blocks) {
    auto it = state.features.find(key);
    if (it == state.features.end()) return Describe(key) + ": no features";
    const octree::RegionBlocks got = octree::FromMessage(it->second);
    if (it->second.shard() != map_types::ShardOf(key)) return Describe(key) + ": wrong shard";
    if (got.ground_plane.normal != ref.ground_plane.normal ||
        got.ground_plane.offset != ref.ground_plane.offset) {
      return Describe(key) + ": ground plane differs";
    }
    if (got.block_size != ref.block_size) return Describe(key) + ": block size differs";
    if (got.blocks.size() != ref.blocks.size()) {
      return Describe(key) + ": " + std::to_string(got.blocks.size()) + " blocks, expected " +
             std::to_string(ref.blocks.size());
    }
    for (size_t i = 0; i < ref.blocks.size(); ++i) {
      const auto& a = got.blocks[i];
      const auto& b = ref.blocks[i];
      if (a.key != b.key || a.point_count != b.point_count || a.voxel_count != b.voxel_count ||
          a.mean_rgb != b.mean_rgb || a.median_height != b.median_height ||
          a.mean_hue != b.mean_hue || a.mean_saturation != b.mean_saturation ||
          a.hue_histogram != b.hue_histogram || a.saturation_histogram != b.saturation_histogram ||
          a.extended != b.extended) {
        return Describe(key) + ": block " + std::to_string(i) + " differs";
      }
    }
  }
  for (const auto& [key, ref] : ref_columns) {
    auto it = state.columns.find(key);
    if (it == state.columns.end()) return Describe(key) + ": no voxel columns";
    const octree::VoxelColumns got = octree::FromMessage(it->second);
    if (got.column_start != ref.column_start || got.z_index != ref.z_index ||
        got.labels != ref.labels || got.origin_key_x != ref.origin_key_x ||
        got.origin_key_y != ref.origin_key_y || got.size_x != ref.size_x ||
        got.resolution != ref.resolution || got.ground_plane.normal != ref.ground_plane.normal) {
      return Describe(key) + ": voxel columns differ";
    }
  }
  return "";
}

}  // namespace testing
}  // namespace terrain
