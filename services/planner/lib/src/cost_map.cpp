#include "terrain/planner/cost_map.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace terrain {
namespace planner {

void CostMap::CellOf(double x, double y, int* cx, int* cy) const {
  *cx = static_cast<int>(std::floor((x - origin_x_) / resolution_));
  *cy = static_cast<int>(std::floor((y - origin_y_) / resolution_));
}

CostMap CostMap::Build(const grid::ElevationGrid& grid, double min_x, double min_y, double max_x,
                       double max_y, double body_size, const PlannerOptions& options) {
  if (!(std::isfinite(min_x) && std::isfinite(min_y) && std::isfinite(max_x) && std::isfinite(max_y)) ||
      !(max_x > min_x) || !(max_y > min_y)) {
    throw std::invalid_argument("cost map: empty or non-finite planning area");
  }
  CostMap map;
  map.resolution_ = grid.coarse_resolution();
  map.catalogue_ = &classes::Catalogue::ByName(options.classes().catalogue());
  if (map.catalogue_->name() != grid.catalogue().name()) {
    throw std::invalid_argument("cost map: class policy is for the " + map.catalogue_->name() +
                                " catalogue, the grid holds " + grid.catalogue().name() + " classes");
  }
  const double r = map.resolution_;
  map.origin_x_ = std::floor(min_x / r) * r;
  map.origin_y_ = std::floor(min_y / r) * r;
  map.size_x_ = static_cast<int>(std::ceil((max_x - map.origin_x_) / r - 1e-9));
  map.size_y_ = static_cast<int>(std::ceil((max_y - map.origin_y_) / r - 1e-9));
  if (static_cast<double>(map.size_x_) * map.size_y_ > 4e6) {
    throw std::invalid_argument("cost map: planning area of " + std::to_string(map.size_x_) + " x " +
                                std::to_string(map.size_y_) + " coarse cells is too large");
  }
  const int half = std::max(0, static_cast<int>(std::floor(body_size / (2.0 * r))));
  map.window_ = 2 * half + 1;
  const double x1 = map.origin_x_ + map.size_x_ * r;
  const double y1 = map.origin_y_ + map.size_y_ * r;

  // Non-negotiable class ids.
  std::vector<uint8_t> blocked;
  for (const auto& name : options.classes().non_negotiable()) blocked.push_back(map.catalogue_->IdOf(name));

  const auto view = grid.Read();
  const grid::RegionRaster coarse = view.ExtractCoarse(map.origin_x_, map.origin_y_, x1 - 1e-9, y1 - 1e-9);
  const grid::RegionRaster omega = view.SphericalVarianceMap(map.origin_x_, map.origin_y_, x1 - 1e-9,
                                                             y1 - 1e-9, map.window_ * r, map.window_ * r);
  const auto coarse_index = [&](int cx, int cy) {
    // The extracted rasters start at the same snapped origin.
    return static_cast<size_t>(cy) * coarse.size_x + static_cast<size_t>(cx);
  };
  const float min_known = static_cast<float>(options.cost_map().min_known_fraction());
  map.cells_.assign(static_cast<size_t>(map.size_x_) * map.size_y_, CostCell{});
  for (int cy = 0; cy < map.size_y_; ++cy) {
    for (int cx = 0; cx < map.size_x_; ++cx) {
      CostCell& cell = map.cells_[static_cast<size_t>(cy) * map.size_x_ + cx];
      const size_t ci = coarse_index(cx, cy);
      cell.max_height = coarse.known_fraction[ci] >= min_known ? coarse.heights[ci] : NAN;
      for (uint32_t c = 0; c < coarse.class_count && c < grid::kMaxClasses; ++c) {
        cell.probabilities[c] = coarse.class_probabilities[ci * coarse.class_count + c];
      }
      cell.omega = omega.heights[ci];
    }
  }
  // Body window aggregates.
  const double nn_threshold = options.classes().non_negotiable_probability();
  std::vector<CostCell> out = map.cells_;
  for (int cy = 0; cy < map.size_y_; ++cy) {
    for (int cx = 0; cx < map.size_x_; ++cx) {
      CostCell& cell = out[static_cast<size_t>(cy) * map.size_x_ + cx];
      float hi = -INFINITY, lo = INFINITY;
      int known = 0, total = 0;
      bool nn = false;
      double sx = 0, sy = 0, sz = 0, sxx = 0, syy = 0, sxy = 0, sxz = 0, syz = 0;
      for (int dy = -half; dy <= half; ++dy) {
        for (int dx = -half; dx <= half; ++dx) {
          ++total;
          const int nx = cx + dx, ny = cy + dy;
          if (!map.InBounds(nx, ny)) continue;
          const CostCell& n = map.cells_[static_cast<size_t>(ny) * map.size_x_ + nx];
          double p = 0;
          for (uint8_t b : blocked) p += n.probabilities[b];
          if (p >= nn_threshold) nn = true;
          if (std::isnan(n.max_height)) continue;
          ++known;
          hi = std::max(hi, n.max_height);
          lo = std::min(lo, n.max_height);
          const double x = dx * r, y = dy * r, z = n.max_height;
          sx += x; sy += y; sz += z; sxx += x * x; syy += y * y; sxy += x * y; sxz += x * z; syz += y * z;
        }
      }
      cell.non_negotiable = nn;
      cell.known = !std::isnan(cell.max_height) && known * 2 > total;
      if (known > 0) {
        cell.body_max_height = hi;
        cell.body_height_range = hi - lo;
      }
      // Least-squares plane z = a x + b y + c over the window's cell heights -> slope.
      if (known >= 3) {
        const double n = known;
        const double mx = sx / n, my = sy / n, mz = sz / n;
        const double cxx = sxx / n - mx * mx, cyy = syy / n - my * my, cxy = sxy / n - mx * my;
        const double cxz = sxz / n - mx * mz, cyz = syz / n - my * mz;
        const double det = cxx * cyy - cxy * cxy;
        if (std::abs(det) > 1e-12) {
          const double a = (cxz * cyy - cyz * cxy) / det;
          const double b = (cyz * cxx - cxz * cxy) / det;
          cell.slope = static_cast<float>(std::atan(std::hypot(a, b)));
        } else {
          cell.slope = 0.f;
        }
      } else {
        cell.slope = NAN;
      }
    }
  }
  map.cells_ = std::move(out);
  return map;
}

TransitionFeatures FeaturesOf(const CostCell& from, const CostCell& to) {
  TransitionFeatures f;
  f.step = std::abs(static_cast<double>(to.max_height) - from.max_height);
  f.slope = std::isnan(to.slope) ? 0.0 : to.slope;
  f.body_range = std::isnan(to.body_height_range) ? 0.0 : to.body_height_range;
  return f;
}

}  // namespace planner
}  // namespace terrain
