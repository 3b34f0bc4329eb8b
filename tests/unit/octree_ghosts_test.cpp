// Ghosts of moving people in the elevation grid, through the library path terrain-octree and
// terrain-grid run (SemanticMap::IntegrateFrame with the service's ground-plane schedule, then
// ExtractColumns -> grid_server::ColumnStore -> ElevationGrid): a simulator walk (campus,
// 8 m x 8 m, noise on) where two people cross the camera's path, stand there for 3 s and
// leave.
//
// Protocol (ground truth chooses what is measured): the "person cells" are the 1.5 cm grid
// cells that a person's footprint covered at some frame time and that the camera saw again
// (the cell's true surface point visible in at least 4 frames, i.e. 2 s at 2 frames/s) after
// the person had left the cell. A ghost cell is a person cell whose grid height stands more
// than 5 cm above the true surface. The static check compares, over the cells no person ever
// covered, the share within 2 cm of the truth with the same walk without people.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <vector>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/column_store.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/sim/simulator.h"

namespace terrain {
namespace {

constexpr int kFrames = 70;
constexpr int kGroundPlaneEveryN = 20;  // terrain-octree's default schedule
constexpr double kGhostHeight = 0.05;   // [m]

sim::SimOptions Walk(int people) {
  sim::SimOptions o;
  o.mutable_world()->set_scene("campus");
  o.mutable_world()->set_seed(3);
  o.mutable_world()->set_size_x(8.0);
  o.mutable_world()->set_size_y(8.0);
  o.mutable_camera()->set_width(256);
  o.mutable_camera()->set_height(212);
  o.mutable_camera()->set_fx(365.0 / 2);
  o.mutable_camera()->set_fy(365.0 / 2);
  o.mutable_trajectory()->set_frames(kFrames);
  o.mutable_moving()->set_people(people);
  o.mutable_moving()->set_cross_distance(1.5);
  o.mutable_moving()->set_stand_s(3.0);  // they stop in front of the camera, then walk on
  o.set_threads(2);
  return o;
}

struct Mapped {
  std::unique_ptr<grid::ElevationGrid> grid;
  octree::IntegrationStats stats;
};

// The walk's frames through the octree and the grid as the services do.
Mapped MapWalk(const sim::Simulator& sim, const std::vector<dataset::Frame>& frames,
               bool clearing) {
  octree::OctreeOptions options;
  options.set_resolution(0.015);
  if (clearing) options.mutable_free_space()->set_mode(octree::FreeSpaceOptions::PROJECTION);
  octree::SemanticMap map(options);
  for (const dataset::Frame& frame : frames) {
    const octree::RgbdFrame f =
        dataset::WrapAsRgbdFrame(frame, sim.camera(), *frame.camera_to_world);
    EXPECT_EQ(map.IntegrateFrame(f), octree::FrameStatus::kIntegrated);
    if (!map.ground_plane() || map.stats().frames_integrated % kGroundPlaneEveryN == 0) {
      map.EstimateGroundPlane();
    }
  }
  grid::ElevationGridOptions go;
  go.set_resolution(0.015);
  go.set_max_robot_height(0.45);
  Mapped out;
  out.grid = std::make_unique<grid::ElevationGrid>(go);
  grid_server::ColumnStore store(0.015);
  for (const octree::RegionKey& r : map.AllRegions())
    store.Apply(r, map.ExtractColumns(r), *out.grid);
  out.stats = map.stats();
  return out;
}

// Whether the true surface point (x, y, z) is seen in `frame` (in the image, measured depth
// within 5 cm of its own).
bool Visible(const sim::Simulator& sim, const dataset::Frame& frame, const Eigen::Vector3d& p) {
  const map_types::CameraModel& cam = sim.camera();
  const Eigen::Vector3d pc = frame.camera_to_world->inverse() * p;
  if (pc.z() <= cam.min_depth) return false;
  const int u = static_cast<int>(std::lround(cam.fx * pc.x() / pc.z() + cam.cx));
  const int v = static_cast<int>(std::lround(cam.fy * pc.y() / pc.z() + cam.cy));
  if (u < 0 || v < 0 || u >= frame.width || v >= frame.height) return false;
  const uint16_t d = frame.depth[static_cast<size_t>(v) * frame.width + u];
  return d != 0 && std::abs(d / frame.depth_scale - pc.z()) < 0.05;
}

TEST(OctreeGhosts, PeopleWhoLeftLeaveNoGhostsWithFreeSpaceAndStaticGroundStays) {
  const sim::Simulator moving(Walk(2)), still(Walk(0));
  ASSERT_EQ(moving.moving_objects().size(), 2u);
  std::vector<dataset::Frame> frames, still_frames;
  for (size_t i = 0; i < moving.size(); ++i) {
    frames.push_back(moving.RenderFrame(i));
    still_frames.push_back(still.RenderFrame(i));
  }
  const raster::RasterGrid truth = moving.GroundTruth();
  const double res = 0.015;

  // Person cells: last time covered, then frames that saw the cell's true surface after.
  std::map<std::pair<int, int>, int64_t> covered_until;  // grid cell -> stamp [ns]
  for (const dataset::Frame& f : frames) {
    for (const sim::MovingObject& o : moving.moving_objects()) {
      if (!o.PresentAt(f.stamp_ns)) continue;
      const Eigen::Vector2d c = o.PositionAt(f.stamp_ns);
      const int r = static_cast<int>(std::ceil(o.footprint_radius / res));
      const int cx = static_cast<int>(std::floor(c.x() / res)),
                cy = static_cast<int>(std::floor(c.y() / res));
      for (int dy = -r; dy <= r; ++dy) {
        for (int dx = -r; dx <= r; ++dx) {
          const double x = (cx + dx + 0.5) * res, y = (cy + dy + 0.5) * res;
          if (!o.Occupies(x, y, f.stamp_ns)) continue;
          int64_t& until = covered_until[{cx + dx, cy + dy}];
          until = std::max(until, f.stamp_ns);
        }
      }
    }
  }
  std::vector<std::pair<int, int>> person_cells;
  for (const auto& [cell, until] : covered_until) {
    const double x = (cell.first + 0.5) * res, y = (cell.second + 0.5) * res;
    const raster::Cell tc = truth.CellAt(x, y);
    if (!truth.Contains(tc) || std::isnan(truth.heights[truth.Index(tc)])) continue;
    const Eigen::Vector3d surface(x, y, truth.heights[truth.Index(tc)]);
    int seen_after = 0;
    for (const dataset::Frame& f : frames) {
      if (f.stamp_ns > until && Visible(moving, f, surface)) ++seen_after;
    }
    if (seen_after >= 4) person_cells.push_back(cell);
  }
  ASSERT_GT(person_cells.size(), 500u) << "the walk must re-observe where the people were";

  auto ghosts = [&](const grid::ElevationGrid& grid, size_t* known) {
    size_t n = 0;
    *known = 0;
    for (const auto& cell : person_cells) {
      const double x = (cell.first + 0.5) * res, y = (cell.second + 0.5) * res;
      const float h = grid.Height(grid.CellOf(x, y));
      if (std::isnan(h)) continue;
      ++*known;
      const raster::Cell tc = truth.CellAt(x, y);
      if (h > truth.heights[truth.Index(tc)] + kGhostHeight) ++n;
    }
    return n;
  };
  // Cells no person ever covered: share within 2 cm of the truth.
  auto static_accuracy = [&](const grid::ElevationGrid& grid) {
    size_t known = 0, within = 0;
    for (int row = 0; row < truth.height; ++row) {
      for (int col = 0; col < truth.width; ++col) {
        const double x = truth.CentreX(col), y = truth.CentreY(row);
        const int gx = static_cast<int>(std::floor(x / res)),
                  gy = static_cast<int>(std::floor(y / res));
        if (covered_until.count({gx, gy})) continue;
        const float t = truth.heights[truth.Index({row, col})];
        const float h = grid.Height(grid.CellOf(x, y));
        if (std::isnan(t) || std::isnan(h)) continue;
        ++known;
        within += std::abs(h - t) <= 0.02 ? 1 : 0;
      }
    }
    return known ? static_cast<double>(within) / static_cast<double>(known) : 0.0;
  };

  const Mapped endpoints = MapWalk(moving, frames, false);
  const Mapped clearing = MapWalk(moving, frames, true);
  const Mapped without_people = MapWalk(still, still_frames, false);
  const Mapped without_people_clearing = MapWalk(still, still_frames, true);
  size_t known_endpoints = 0, known_clearing = 0;
  const size_t ghosts_endpoints = ghosts(*endpoints.grid, &known_endpoints);
  const size_t ghosts_clearing = ghosts(*clearing.grid, &known_clearing);
  const double share_endpoints =
      static_cast<double>(ghosts_endpoints) / std::max<size_t>(known_endpoints, 1);
  const double share_clearing =
      static_cast<double>(ghosts_clearing) / std::max<size_t>(known_clearing, 1);
  const double acc_clearing = static_accuracy(*clearing.grid);
  const double acc_reference = static_accuracy(*without_people.grid);
  const double acc_reference_clearing = static_accuracy(*without_people_clearing.grid);
  std::cout
      << "[ figures ] " << person_cells.size() << " person cells re-observed for >= 2 s; ghosts "
      << "(> 5 cm above the truth): endpoints only " << ghosts_endpoints << " of "
      << known_endpoints << " known (" << 100.0 * share_endpoints
      << " %), free space by projection " << ghosts_clearing << " of " << known_clearing << " ("
      << 100.0 * share_clearing << " %); " << clearing.stats.voxels_freed << " voxels freed\n"
      << "[ figures ] cells no person covered within 2 cm of the truth: with people + clearing "
      << 100.0 * acc_clearing << " %, walk without people (endpoints only) "
      << 100.0 * acc_reference << " %, without people + clearing " << 100.0 * acc_reference_clearing
      << " %\n";
  EXPECT_GT(share_endpoints, 0.02)
      << "without clearing the people must stay as ghosts (issue bound 1 %)";
  EXPECT_GT(share_endpoints, 5 * share_clearing);
  EXPECT_LE(share_clearing, 0.01);
  EXPECT_GE(acc_clearing, acc_reference - 0.005);
}

}  // namespace
}  // namespace terrain
