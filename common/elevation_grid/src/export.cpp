#include "terrain/elevation_grid/export.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace terrain {
namespace grid {
namespace fs = std::filesystem;

raster::RasterGrid ToRaster(const RegionRaster& region, const classes::Catalogue& catalogue) {
  if (region.size_x == 0 || region.size_y == 0 ||
      region.heights.size() != static_cast<size_t>(region.size_x) * region.size_y) {
    throw std::invalid_argument("ToRaster: empty or inconsistent region");
  }
  raster::RasterGrid out;
  out.origin_x = region.origin_x;
  out.origin_y = region.origin_y;
  out.resolution = region.resolution;
  out.classes = catalogue.Names();
  out.Resize(static_cast<int>(region.size_x), static_cast<int>(region.size_y));
  const bool has_labels = region.labels.size() == region.heights.size();
  for (uint32_t row = 0; row < region.size_y; ++row) {
    const size_t dst = static_cast<size_t>(region.size_y - 1 - row) * region.size_x;
    for (uint32_t col = 0; col < region.size_x; ++col) {
      const size_t src = region.Index(col, row);
      out.heights[dst + col] = region.heights[src];
      if (has_labels) out.class_ids[dst + col] = region.labels[src];
    }
  }
  return out;
}

raster::RasterGrid ToRaster(const ElevationGrid& grid, double min_x, double min_y, double max_x,
                            double max_y) {
  return ToRaster(grid.Read().ExtractFine(min_x, min_y, max_x, max_y), grid.catalogue());
}

raster::RasterGrid ToRaster(const ElevationGrid& grid) {
  RegionRaster region;
  {
    const ElevationGrid::View view = grid.Read();
    CellIndex lo, hi;
    if (!view.KnownBounds(&lo, &hi)) throw std::runtime_error("ToRaster: the grid holds no known cell");
    const double r = grid.resolution();
    // Cell centres as the box corners: exactly the cells lo..hi intersect it.
    region = view.ExtractFine(grid.CellCentreX(lo.x) - 0.25 * r, grid.CellCentreY(lo.y) - 0.25 * r,
                              grid.CellCentreX(hi.x) + 0.25 * r, grid.CellCentreY(hi.y) + 0.25 * r);
  }
  return ToRaster(region, grid.catalogue());
}

RegionRaster FromRaster(const raster::RasterGrid& r) {
  const size_t n = static_cast<size_t>(r.width) * r.height;
  if (r.width <= 0 || r.height <= 0 || r.heights.size() != n || r.class_ids.size() != n) {
    throw std::invalid_argument("FromRaster: empty or inconsistent raster");
  }
  RegionRaster out;
  out.resolution = r.resolution;
  out.origin_x = r.origin_x;
  out.origin_y = r.origin_y;
  out.size_x = static_cast<uint32_t>(r.width);
  out.size_y = static_cast<uint32_t>(r.height);
  out.heights.resize(n);
  out.labels.resize(n);
  for (int row = 0; row < r.height; ++row) {
    const size_t src = static_cast<size_t>(row) * r.width;
    const size_t dst = static_cast<size_t>(r.height - 1 - row) * r.width;
    std::copy(r.heights.begin() + src, r.heights.begin() + src + r.width, out.heights.begin() + dst);
    std::copy(r.class_ids.begin() + src, r.class_ids.begin() + src + r.width, out.labels.begin() + dst);
  }
  return out;
}

size_t ImportRaster(ElevationGrid& grid, const raster::RasterGrid& raster) {
  if (!raster.classes.empty() && raster.classes != grid.catalogue().Names()) {
    std::string names;
    for (const auto& c : raster.classes) names += (names.empty() ? "" : ", ") + c;
    throw std::invalid_argument("ImportRaster: raster classes [" + names +
                                "] differ from the grid's " + grid.catalogue().name() +
                                " catalogue");
  }
  return grid.WriteRegion(FromRaster(raster));
}

void ExportRasterDir(const ElevationGrid& grid, const std::string& dir) {
  raster::WriteRaster(dir, ToRaster(grid));
}

size_t WritePcd(const ElevationGrid& grid, const std::string& path, bool binary) {
  pcl::PointCloud<pcl::PointXYZL> cloud;
  {
    const ElevationGrid::View view = grid.Read();
    const int ts = grid.tile_size();
    for (const TileIndex& key : view.TileKeys()) {
      const std::optional<TileRaster> tile = view.ExportTile(key);
      for (int ly = 0; ly < ts; ++ly) {
        for (int lx = 0; lx < ts; ++lx) {
          const size_t i = static_cast<size_t>(ly) * ts + lx;
          const float h = tile->heights[i];
          if (std::isnan(h)) continue;
          pcl::PointXYZL p;
          p.x = static_cast<float>(grid.CellCentreX(key.x * ts + lx));
          p.y = static_cast<float>(grid.CellCentreY(key.y * ts + ly));
          p.z = h;
          p.label = tile->labels[i];
          cloud.push_back(p);
        }
      }
    }
  }
  cloud.width = static_cast<uint32_t>(cloud.size());
  cloud.height = 1;
  cloud.is_dense = true;
  if (cloud.empty()) throw std::runtime_error(path + ": the grid holds no known cell");
  const int rc = binary ? pcl::io::savePCDFileBinary(path, cloud)
                        : pcl::io::savePCDFileASCII(path, cloud);
  if (rc != 0) throw std::runtime_error(path + ": cannot write PCD");
  return cloud.size();
}

std::string WorldFilePath(const std::string& tiff_path) {
  return fs::path(tiff_path).replace_extension(".tfw").string();
}

void WriteWorldFileTiff(const raster::RasterGrid& r, const std::string& tiff_path) {
  const size_t n = static_cast<size_t>(r.width) * r.height;
  if (r.width <= 0 || r.height <= 0 || r.heights.size() != n || !(r.resolution > 0.0)) {
    throw std::runtime_error(tiff_path + ": empty or inconsistent raster");
  }
  const cv::Mat heights(r.height, r.width, CV_32FC1, const_cast<float*>(r.heights.data()));
  try {
    if (!cv::imwrite(tiff_path, heights)) throw std::runtime_error(tiff_path + ": cannot write");
  } catch (const cv::Exception& e) {
    throw std::runtime_error(tiff_path + ": cannot write: " + e.what());
  }
  const std::string tfw = WorldFilePath(tiff_path);
  std::ofstream out(tfw);
  out << std::setprecision(17);
  out << r.resolution << "\n0\n0\n" << -r.resolution << "\n"
      << r.origin_x + 0.5 * r.resolution << "\n"
      << r.origin_y + (r.height - 0.5) * r.resolution << "\n";
  if (!out) throw std::runtime_error(tfw + ": cannot write");
}

}  // namespace grid
}  // namespace terrain
