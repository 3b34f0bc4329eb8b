#pragma once
// The octree node tests' inputs and checks (shared by the in-process and the multi-process
// test): a small simulator dataset, its frames and TRACKING poses as wire messages, the
// service's integration schedule for an offline reference map, and the comparison of received
// map state with that reference.
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_sensor.h>
#include <terrain_idl/terrain_slam.h>

#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace testing {

// `terrain sim` campus / seed 3, 20 frames of a 10 m x 10 m world into TempDir()/name, camera
// width x height [px] (focal length scaled from the Kinect v2 default 365 px at 512 px).
std::string MakeSimDataset(const std::string& name, int width, int height);

// `t` (camera to map) as a CameraPose message of frame `index`, stamped `stamp` [ns].
void ToPoseMessage(const Eigen::Isometry3d& t, uint64_t index, int64_t stamp,
                   msg::slam::TrackingState state, msg::slam::CameraPose* m);

// Integrates one (frame, pose) pair the way terrain-octree does: the same converters, then
// the service's ground plane schedule (every frame while there is no plane, then every
// `ground_plane_every_n` integrated frames). The pose's state is ignored.
void IntegrateLikeTheService(octree::SemanticMap& map, const msg::sensor::RgbdFrame& fm,
                             const msg::slam::CameraPose& pm, int ground_plane_every_n);

// The first `count` frames of a dataset with TRACKING poses, as published.
std::vector<std::pair<msg::sensor::RgbdFrame, msg::slam::CameraPose>> TrackedMessages(
    const std::string& dir, int count);

// Received map state: the latest sample per region key.
struct MapState {
  std::mutex mutex;
  std::map<octree::RegionKey, msg::blocks::BlockFeatureBatch> features;
  std::map<octree::RegionKey, msg::blocks::VoxelColumns> columns;
};

std::string Describe(const octree::RegionKey& r);

// Empty when `state` equals the reference exactly, else the first difference.
std::string CompareMapState(MapState& state,
                            const std::map<octree::RegionKey, octree::RegionBlocks>& ref_blocks,
                            const std::map<octree::RegionKey, octree::VoxelColumns>& ref_columns);

}  // namespace testing
}  // namespace terrain
