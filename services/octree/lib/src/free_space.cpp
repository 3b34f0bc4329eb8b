// Free space by projection (FreeSpaceOptions, services/octree/README.md "Free space").
//
// For one frame: every registered block near the camera is bounded in the image by projecting
// its corners; a block whose pixels all measure no farther than its nearest corner plus the
// smallest margin cannot hold a voxel the camera sees through and is skipped (a max-depth
// image of 8 x 8 pixel tiles answers that). In the other blocks every occupied voxel is
// projected; it is seen through when every depth pixel of the (2 window_px + 1)^2 window around
// its projection is valid and farther than the voxel's depth plus the margin
//   margin(z) = margin + noise_sigmas * (sigma_base + sigma_quadratic z^2)
//               + (resolution / 2) / max(|ray_z|, min_grazing_sine),
// where ray_z is the map-frame z component of the unit ray to the voxel (the grazing rule for
// ground seen at a flat angle). The cost grows with the occupied voxels in view.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "frame_accumulator.h"
#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace octree {
namespace {

constexpr int kTile = 8;  // [px] edge of the max-depth tiles used to skip blocks

// Largest valid depth [m] per tile of kTile x kTile pixels (0: no valid pixel).
struct MaxDepthTiles {
  int tiles_x = 0, tiles_y = 0;
  std::vector<float> max_depth;

  MaxDepthTiles(const cv::Mat& depth, const CameraModel& cam) {
    tiles_x = (depth.cols + kTile - 1) / kTile;
    tiles_y = (depth.rows + kTile - 1) / kTile;
    max_depth.assign(static_cast<size_t>(tiles_x) * static_cast<size_t>(tiles_y), 0.f);
    const double inv_scale = 1.0 / cam.depth_scale;
    for (int v = 0; v < depth.rows; ++v) {
      const uint16_t* row = depth.ptr<uint16_t>(v);
      float* tile_row = &max_depth[static_cast<size_t>(v / kTile) * static_cast<size_t>(tiles_x)];
      for (int u = 0; u < depth.cols; ++u) {
        if (row[u] == 0) continue;
        const double z = row[u] * inv_scale;
        if (z < cam.min_depth || z >= cam.max_depth) continue;
        float& m = tile_row[u / kTile];
        m = std::max(m, static_cast<float>(z));
      }
    }
  }

  // Largest valid depth over the pixel rectangle [u0, u1] x [v0, v1] (inclusive, in the image).
  float Max(int u0, int v0, int u1, int v1) const {
    float m = 0.f;
    for (int ty = v0 / kTile; ty <= v1 / kTile; ++ty) {
      for (int tx = u0 / kTile; tx <= u1 / kTile; ++tx) {
        m = std::max(m, max_depth[static_cast<size_t>(ty) * static_cast<size_t>(tiles_x) +
                                  static_cast<size_t>(tx)]);
      }
    }
    return m;
  }
};

// The frame's camera, for projecting map points.
struct Projector {
  const CameraModel& cam;
  Eigen::Matrix3d map_to_camera;  // rotation
  Eigen::Vector3d origin;         // camera centre in the map [m]

  Projector(const CameraModel& camera, const Eigen::Isometry3d& camera_to_map)
      : cam(camera),
        map_to_camera(camera_to_map.linear().transpose()),
        origin(camera_to_map.translation()) {}

  Eigen::Vector3d ToCamera(const Eigen::Vector3d& p_map) const {
    return map_to_camera * (p_map - origin);
  }
  double U(const Eigen::Vector3d& pc) const { return cam.fx * pc.x() / pc.z() + cam.cx; }
  double V(const Eigen::Vector3d& pc) const { return cam.fy * pc.y() / pc.z() + cam.cy; }
};

// Where a box of the map lies in the image: `skip` when no voxel in it can be seen through.
struct BoxView {
  bool skip = true;
  bool straddles = false;  // a corner lies behind the image plane: no pixel bound, test all
  int u0 = 0, v0 = 0, u1 = 0, v1 = 0;
  double z_min = 0.0;  // nearest corner depth [m]
};

BoxView ViewOfBox(const Projector& proj, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                  int width, int height, double max_range) {
  BoxView view;
  double z_min = std::numeric_limits<double>::infinity(), z_max = -z_min;
  double u_min = z_min, u_max = -z_min, v_min = z_min, v_max = -z_min;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                                 (c & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d pc = proj.ToCamera(corner);
    z_min = std::min(z_min, pc.z());
    z_max = std::max(z_max, pc.z());
    if (pc.z() <= proj.cam.min_depth) {
      view.straddles = true;
      continue;
    }
    const double u = proj.U(pc), v = proj.V(pc);
    u_min = std::min(u_min, u);
    u_max = std::max(u_max, u);
    v_min = std::min(v_min, v);
    v_max = std::max(v_max, v);
  }
  if (z_max <= proj.cam.min_depth || z_min > max_range) return view;  // behind or too far
  view.z_min = z_min;
  if (view.straddles) {
    view.skip = false;
    view.u0 = 0;
    view.v0 = 0;
    view.u1 = width - 1;
    view.v1 = height - 1;
    return view;
  }
  // Clamped in double first: a corner just in front of the image plane projects far outside,
  // beyond int's range.
  auto clamp_u = [&](double u) { return std::clamp(u, -1.0, static_cast<double>(width)); };
  auto clamp_v = [&](double v) { return std::clamp(v, -1.0, static_cast<double>(height)); };
  view.u0 = std::max(0, static_cast<int>(std::floor(clamp_u(u_min))));
  view.v0 = std::max(0, static_cast<int>(std::floor(clamp_v(v_min))));
  view.u1 = std::min(width - 1, static_cast<int>(std::ceil(clamp_u(u_max))));
  view.v1 = std::min(height - 1, static_cast<int>(std::ceil(clamp_v(v_max))));
  view.skip = view.u0 > view.u1 || view.v0 > view.v1;  // outside the image
  return view;
}

}  // namespace

bool SemanticMap::PoseJumped(const Eigen::Isometry3d& camera_to_map) const {
  if (!last_camera_to_map_) return false;
  const FreeSpaceOptions& fs = options_.free_space();
  const double moved = (camera_to_map.translation() - last_camera_to_map_->translation()).norm();
  const double turned =
      Eigen::AngleAxisd(last_camera_to_map_->linear().transpose() * camera_to_map.linear()).angle();
  return moved > fs.max_pose_jump() || turned > fs.max_rotation_jump();
}

size_t SemanticMap::AddSeenThroughVoxels(const RgbdFrame& frame) {
  const FreeSpaceOptions& fs = options_.free_space();
  const CameraModel& cam = frame.camera;
  const cv::Mat& depth = frame.depth;
  const int width = depth.cols, height = depth.rows;
  const int r = fs.window_px();
  const double inv_scale = 1.0 / cam.depth_scale;  // [m per depth unit]
  const double res = tree_->getResolution();
  const double half = 0.5 * res;
  const double max_range = fs.max_range();
  // The smallest margin any voxel can get (the ray straight down or up): bounds the blocks.
  const double min_margin = fs.margin() + fs.noise_sigmas() * fs.sigma_base() + half;
  const MaxDepthTiles tiles(depth, cam);
  const Projector proj(cam, frame.camera_to_map);
  const unsigned leaf_depth = tree_->getTreeDepth();
  FrameAccumulator& acc = *acc_;

  // True when the camera sees through the voxel centred at `centre` (map frame).
  auto seen_through = [&](const Eigen::Vector3d& centre) {
    const Eigen::Vector3d pc = proj.ToCamera(centre);
    const double z = pc.z();
    if (z <= cam.min_depth || z > max_range) return false;
    const double uf = proj.U(pc), vf = proj.V(pc);
    if (!(uf >= r - 0.5 && vf >= r - 0.5 && uf < width - r - 0.5 && vf < height - r - 0.5))
      return false;
    const int u = static_cast<int>(std::lround(uf));
    const int v = static_cast<int>(std::lround(vf));
    if (u - r < 0 || v - r < 0 || u + r >= width || v + r >= height) return false;
    const double ray_z = (centre - proj.origin).normalized().z();
    const double margin = fs.margin() +
                          fs.noise_sigmas() * (fs.sigma_base() + fs.sigma_quadratic() * z * z) +
                          half / std::max(std::abs(ray_z), fs.min_grazing_sine());
    const double needed = z + margin;  // [m] every pixel of the window must measure beyond
    for (int dv = -r; dv <= r; ++dv) {
      const uint16_t* row = depth.ptr<uint16_t>(v + dv);
      for (int du = -r; du <= r; ++du) {
        const uint16_t d = row[u + du];
        if (d == 0) return false;  // not seen: never clear
        const double zm = d * inv_scale;
        if (zm < cam.min_depth || zm >= cam.max_depth || zm <= needed) return false;
      }
    }
    return true;
  };

  size_t seen = 0;
  auto test_box = [&](const octomap::OcTreeKey& min_key, const octomap::OcTreeKey& max_key) {
    tree_->ForEachLeafInBox(
        min_key, max_key,
        [&](const SemanticOcTreeNode& node, const octomap::OcTreeKey& key, unsigned depth) {
          if (depth != leaf_depth || !tree_->isNodeOccupied(node)) return;
          const octomap::point3d c = tree_->keyToCoord(key);
          if (seen_through(Eigen::Vector3d(c.x(), c.y(), c.z()))) {
            acc.AddFree(PackKey(key), /*seen_through=*/true);
            ++seen;
          }
        });
  };
  // The map-frame box of a key range [m].
  auto box_of = [&](const octomap::OcTreeKey& min_key, const octomap::OcTreeKey& max_key,
                    Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
    const octomap::point3d a = tree_->keyToCoord(min_key);
    const octomap::point3d b = tree_->keyToCoord(max_key);
    *lo = Eigen::Vector3d(a.x() - half, a.y() - half, a.z() - half);
    *hi = Eigen::Vector3d(b.x() + half, b.y() + half, b.z() + half);
  };
  // Whether the pixels of `view` can hold a voxel seen through.
  auto may_see_through = [&](const BoxView& view) {
    return !view.skip && (view.straddles ||
                          tiles.Max(view.u0, view.v0, view.u1, view.v1) > view.z_min + min_margin);
  };

  for (const auto& [region, blocks] : region_blocks_) {
    octomap::OcTreeKey min_key, max_key;
    Eigen::Vector3d lo, hi;
    RegionKeyRange(region, &min_key, &max_key);
    box_of(min_key, max_key, &lo, &hi);
    if (!may_see_through(ViewOfBox(proj, lo, hi, width, height, max_range))) continue;
    for (const BlockKey& b : blocks) {
      BlockKeyRange(b, &min_key, &max_key);
      box_of(min_key, max_key, &lo, &hi);
      if (!may_see_through(ViewOfBox(proj, lo, hi, width, height, max_range))) continue;
      test_box(min_key, max_key);
    }
  }
  return seen;
}

}  // namespace octree
}  // namespace terrain
