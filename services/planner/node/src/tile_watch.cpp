#include "terrain/planner_node/tile_watch.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "terrain/elevation_grid/elevation_grid.h"

namespace terrain {
namespace planner_node {

TileWatch TileWatch::WholeMap(const grid::ElevationGrid& grid) {
  TileWatch w;
  const auto view = grid.Read();
  for (const grid::TileIndex& key : view.TileKeys()) w.versions_[key] = view.TileVersion(key);
  return w;
}

TileWatch TileWatch::AlongPath(const grid::ElevationGrid& grid, const std::vector<Eigen::Vector2d>& path,
                               double margin, const TileWatch* versions_from) {
  if (!(margin >= 0) || !std::isfinite(margin)) {
    throw std::invalid_argument("tile watch: margin must be finite and >= 0, got " + std::to_string(margin));
  }
  for (const Eigen::Vector2d& p : path) {
    if (!p.allFinite()) throw std::invalid_argument("tile watch: the path has a non-finite point");
  }
  if (path.empty()) return versions_from != nullptr ? *versions_from : WholeMap(grid);
  TileWatch w;
  w.whole_map_ = false;
  const double r = grid.resolution();
  const double tile_length = r * grid.tile_size();  // [m]
  auto add_square = [&](const Eigen::Vector2d& p) {
    const grid::TileIndex lo = grid.TileOf(grid.CellOf(p.x() - margin, p.y() - margin));
    const grid::TileIndex hi = grid.TileOf(grid.CellOf(p.x() + margin, p.y() + margin));
    for (int32_t x = lo.x; x <= hi.x; ++x)
      for (int32_t y = lo.y; y <= hi.y; ++y) w.versions_.emplace(grid::TileIndex{x, y}, 0);
  };
  // Samples closer than a tile apart: every tile a segment crosses is reached by some square.
  const double step = 0.5 * tile_length;
  add_square(path.front());
  for (size_t i = 1; i < path.size(); ++i) {
    const Eigen::Vector2d d = path[i] - path[i - 1];
    const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / step)));
    for (int k = 1; k <= n; ++k) add_square(path[i - 1] + d * (static_cast<double>(k) / n));
  }
  if (versions_from != nullptr) {
    for (auto& [key, version] : w.versions_) {
      const auto it = versions_from->versions_.find(key);
      version = it == versions_from->versions_.end() ? 0 : it->second;
    }
    return w;
  }
  const auto view = grid.Read();
  for (auto& [key, version] : w.versions_) version = view.TileVersion(key);
  return w;
}

bool TileWatch::Changed(const grid::ElevationGrid& grid) const {
  const auto view = grid.Read();
  if (!whole_map_) {
    for (const auto& [key, version] : versions_) {
      if (view.TileVersion(key) != version) return true;
    }
    return false;
  }
  const std::vector<grid::TileIndex> keys = view.TileKeys();
  if (keys.size() != versions_.size()) return true;
  for (const grid::TileIndex& key : keys) {
    const auto it = versions_.find(key);
    if (it == versions_.end() || it->second != view.TileVersion(key)) return true;
  }
  return false;
}

}  // namespace planner_node
}  // namespace terrain
