#pragma once
// File exchange of the elevation grid (target terrain_elevation_grid_io; it links PCL and the
// raster library, which the planner-side model terrain_elevation_grid does not need).
//
// - Raster exchange folder (DESIGN.md, common/raster): height.tiff (float32 [m], NaN unknown),
//   classes.png (8-bit ids, 255 unknown), grid.json (origin of the lower-left cell corner,
//   resolution, width, height, class names). Row 0 = largest y. The round trip
//   grid -> folder -> grid is exact (heights are float32 in both).
// - PCD (PCL's format, binary by default): one point per KNOWN fine cell, fields
//   x y z label (float32 x3, uint32): x, y the cell centre [m], z the cell height [m],
//   label the class id (255 = unknown class). Unknown cells are omitted.
// - GeoTIFF-style float raster: a plain 32-bit float TIFF (row 0 = largest y, NaN = unknown)
//   plus an ESRI world file beside it (same stem, extension .tfw), six lines:
//     resolution, 0, 0, -resolution, x of the upper-left pixel CENTRE, y of that centre [m].
//   GDAL / QGIS read this pair as a georeferenced raster (no CRS: the map frame, metres).
#include <string>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/raster/raster.h"

namespace terrain {
namespace grid {

// The fine grid over the bounding box of its known cells, in the exchange layout (row 0 =
// largest y), classes = the catalogue's names. Throws std::runtime_error if no cell is known.
raster::RasterGrid ToRaster(const ElevationGrid& grid);
// The fine grid over every cell intersecting [min_x, max_x) x [min_y, max_y) [m].
raster::RasterGrid ToRaster(const ElevationGrid& grid, double min_x, double min_y, double max_x,
                            double max_y);
// Any region (fine, coarse, spherical-variance map) flipped into the exchange layout.
raster::RasterGrid ToRaster(const RegionRaster& region, const classes::Catalogue& catalogue);
// A raster in the exchange layout as a fine region (row = y index).
RegionRaster FromRaster(const raster::RasterGrid& raster);
// Writes a raster (e.g. the simulator's ground truth) into the grid. Throws
// std::invalid_argument if its resolution, origin lattice or class names do not fit the
// grid. Returns the number of changed cells.
size_t ImportRaster(ElevationGrid& grid, const raster::RasterGrid& raster);

// ToRaster(grid) written with raster::WriteRaster (throws raster::RasterError).
void ExportRasterDir(const ElevationGrid& grid, const std::string& dir);
// Writes the PCD described above; returns the number of points. Throws std::runtime_error
// naming the file on failure.
size_t WritePcd(const ElevationGrid& grid, const std::string& path, bool binary = true);
// Writes the float TIFF + .tfw world file pair described above from raster.heights.
// Throws std::runtime_error naming the file on failure.
void WriteWorldFileTiff(const raster::RasterGrid& raster, const std::string& tiff_path);
// The world-file path of a TIFF path (extension replaced by .tfw).
std::string WorldFilePath(const std::string& tiff_path);

}  // namespace grid
}  // namespace terrain
