#pragma once
// Files of the grid stage (no DDS): grid snapshots, the standard pictures, plan JSON paths.
//
// Snapshot (grid_snapshot.pb, lib/grid_snapshot.proto): resolution, tile size, catalogue,
// every tile with its version, and (format 2) the column store: every region's latest voxel
// columns with their map_version. Tiles are restored with ElevationGrid::ApplyTile, so tile
// versions continue across a restart and subscribers keep ignoring older tiles; the store is
// restored so that the samples DDS replays to a restarted server (transient local) are
// recognised as duplicates or stale instead of being applied again over newer data.
//
// Pictures (terrain_render; paper Figs. 4, 14, 16): classes.png (one fixed colour per class,
// legend), elevation.png (TURBO colour scale with a bar in metres, hillshade),
// spherical_variance.png (omega over a robot-body patch at every coarse cell, 0..1 bar).
//
// Plan JSON (terrain-planner's export, `terrain render --path`): an object with "path" =
// [[x, y], ...] [m] (extra elements such as yaw ignored) and optionally "states" = [{"feet":
// [[x, y, z], ...]}, ...] [m]; the feet are drawn as footholds.
#include <array>
#include <string>
#include <vector>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/column_store.h"
#include "terrain/raster/raster.h"
#include "terrain/render/render.h"

namespace terrain {
namespace grid_server {

constexpr const char* kSnapshotFileName = "grid_snapshot.pb";

// Writes PATH.tmp (every write checked, fdatasync), renames it over PATH and fsyncs the
// directory: a failure (ENOSPC, EIO) or a crash at any moment leaves the previous snapshot
// readable and no temporary file after an error. Throws std::runtime_error naming the file and
// the OS error ("PATH not written (PATH.tmp: write failed at byte N: No space left on device);
// the previous file, if any, is kept"). `store` (optional): the column store that produced
// `grid`, saved with it.
void WriteGridSnapshot(const grid::ElevationGrid& grid, const std::string& path,
                       const ColumnStore* store = nullptr);
// Applies every tile of the snapshot to `grid` and, when `store` is given, offers every saved
// region to it (a format-1 file has none); returns the tiles applied. Throws
// std::runtime_error naming the file when it is unreadable, not a snapshot, of another
// resolution / tile size / catalogue than the grid, or holds a malformed tile or region (the
// grid and store are then left unchanged).
size_t RestoreGridSnapshot(grid::ElevationGrid& grid, const std::string& path,
                           ColumnStore* store = nullptr);

struct PictureOptions {
  bool class_map = true;
  bool elevation = true;
  bool spherical_variance = true;
  int max_size_px = 1200;      // longer side of the map area [px]
  double patch_length = 0.299;  // spherical-variance patch (robot body) [m]
  double patch_width = 0.205;   // [m]
};

struct PlanOverlay {
  std::vector<render::Path> paths;
  std::vector<std::array<double, 2>> footholds;  // [x, y] [m]
};

// Reads a plan JSON file (format above) into `overlay` (appends one path, labelled with the
// file's stem, and its footholds). Throws std::runtime_error naming the file.
void ReadPlanJson(const std::string& path, PlanOverlay* overlay);

// Writes the selected pictures of a raster (exchange layout) into `dir` (created); the
// spherical-variance map needs `grid` (the same cells), pass nullptr to skip it. Returns the
// paths written. Throws std::runtime_error naming the file on failure.
std::vector<std::string> WritePictures(const raster::RasterGrid& raster,
                                       const grid::ElevationGrid* grid, const std::string& dir,
                                       const PictureOptions& options,
                                       const PlanOverlay& overlay = PlanOverlay());
// The same for the whole known part of a grid. Throws std::runtime_error if no cell is known.
std::vector<std::string> WritePictures(const grid::ElevationGrid& grid, const std::string& dir,
                                       const PictureOptions& options,
                                       const PlanOverlay& overlay = PlanOverlay());

// The catalogue name ("outdoor" / "indoor") whose class names equal `names`; empty names:
// "outdoor"; throws std::invalid_argument listing the names when none matches.
std::string CatalogueForClassNames(const std::vector<std::string>& names);

}  // namespace grid_server
}  // namespace terrain
