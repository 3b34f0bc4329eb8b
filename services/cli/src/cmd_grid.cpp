// terrain grid: the fine elevation grid of a map, offline (no DDS), with the library code of
// terrain-grid (ColumnStore + ElevationGrid), exported in the raster exchange format
// (height.tiff, classes.png, grid.json) plus grid.pcd and height_geo.tiff + height_geo.tfw.
//   terrain grid --map MAPDIR --out GRIDDIR        (a `terrain map` directory: voxels + labels)
//   terrain grid --octomap FILE.bt|.ot --out GRIDDIR  (any OctoMap: geometry only, unknown labels)
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>

#include <octomap/AbstractOcTree.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>
#include <octomap/OcTreeStamped.h>

#include "common/robot/robot_description.pb.h"
#include "services/grid_server/grid_service_options.pb.h"
#include "services/octree/lib/map_snapshot.pb.h"
#include "subcommands.h"
#include "terrain/core/resources.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/export.h"
#include "terrain/grid_server/column_store.h"
#include "terrain/grid_server/grid_files.h"
#include "terrain/octree/ground_plane.h"
#include "terrain/octree/map_files.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/octree/semantic_octree.h"

namespace terrain {
namespace cli {
namespace {

constexpr const char* kLog = "grid";
constexpr int kKeyOffset = 32768;  // OctoMap key of fine index 0

// Occupied fine voxels (x, y) -> ascending z of a plain OctoMap (pruned leaves expanded).
using ColumnMap = std::map<std::pair<int32_t, int32_t>, std::vector<int32_t>>;

template <typename TreeT>
void CollectOccupied(const TreeT& tree, ColumnMap* columns) {
  const unsigned depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const octomap::OcTreeKey k = it.getIndexKey();
    const int n = 1 << (depth - it.getDepth());
    for (int dx = 0; dx < n; ++dx)
      for (int dy = 0; dy < n; ++dy)
        for (int dz = 0; dz < n; ++dz) {
          (*columns)[{int32_t(k[0]) + dx - kKeyOffset, int32_t(k[1]) + dy - kKeyOffset}].push_back(
              int32_t(k[2]) + dz - kKeyOffset);
        }
  }
}

// Reads any OctoMap file; returns its resolution [m]. Throws std::runtime_error naming the file.
double ReadOctomap(const std::string& path, ColumnMap* columns) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (!std::filesystem::exists(path)) throw std::runtime_error(path + ": no such file");
  if (ext == ".bt") {
    octomap::OcTree tree(0.1);
    if (!tree.readBinary(path)) throw std::runtime_error(path + ": not a readable OctoMap binary (.bt) file");
    CollectOccupied(tree, columns);
    return tree.getResolution();
  }
  std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(path));
  if (!tree) throw std::runtime_error(path + ": not a readable OctoMap (.ot) file");
  if (auto* t = dynamic_cast<octree::SemanticOcTree*>(tree.get())) {
    CollectOccupied(*t, columns);
  } else if (auto* c = dynamic_cast<octomap::ColorOcTree*>(tree.get())) {
    CollectOccupied(*c, columns);
  } else if (auto* s = dynamic_cast<octomap::OcTreeStamped*>(tree.get())) {
    CollectOccupied(*s, columns);
  } else if (auto* o = dynamic_cast<octomap::OcTree*>(tree.get())) {
    CollectOccupied(*o, columns);
  } else {
    throw std::runtime_error(path + ": OctoMap type '" + tree->getTreeType() + "' is not supported");
  }
  return tree->getResolution();
}

void Export(const grid::ElevationGrid& grid, const std::filesystem::path& out) {
  std::filesystem::create_directories(out);
  grid::ExportRasterDir(grid, out.string());
  const size_t points = grid::WritePcd(grid, (out / "grid.pcd").string());
  grid::WriteWorldFileTiff(grid::ToRaster(grid), (out / "height_geo.tiff").string());
  std::cout << "  wrote " << (out / "height.tiff").string() << ", classes.png, grid.json, grid.pcd ("
            << points << " points), height_geo.tiff + height_geo.tfw\n";
}

CommandLine GridCommandLine(const char* program) {
  CommandLine cli(program,
                  "Builds the fine elevation grid (top admissible voxel per column, its label) of a "
                  "`terrain map` directory or of a plain OctoMap, with the library code of terrain-grid, "
                  "and writes GRIDDIR/height.tiff, classes.png, grid.json (raster exchange format), "
                  "grid.pcd (x y z label per known cell) and height_geo.tiff + height_geo.tfw "
                  "(float raster with an ESRI world file).");
  cli.AddOption("map", "MAPDIR", "`terrain map` output directory (octree.ot + map_state.pb)");
  cli.AddOption("octomap", "FILE", "plain OctoMap .bt / .ot of any resolution (geometry only)");
  cli.AddOption("out", "GRIDDIR", "output directory (created)");
  cli.AddOption("config", "FILE", "terrain.grid.GridServiceOptions (grid + robot description), e.g. deploy/config/grid.pbtxt");
  cli.AddOption("octree-config", "FILE", "--map: terrain.octree.OctreeOptions whose column_* fields decide which voxels "
                "(and elevations) the grid is built from (default: the defaults; geometry comes from the map)");
  cli.AddOption("max-height", "M", "ignore voxels higher than this over the local ground [m] (default: the robot description's max_height)");
  cli.AddOption("pictures", "DIR", "also write classes.png, elevation.png, spherical_variance.png into DIR");
  return cli;
}

// The grid options of --config (`service`), the robot's height from its description unless
// they give it, --max-height over both.
grid::ElevationGridOptions GridOptions(const CommandLine& cli, grid::GridServiceOptions* service) {
  if (cli.Has("config")) config::LoadTextFile(cli.Get("config"), service);
  config::Validate(*service, cli.Has("config") ? cli.Get("config") : "<defaults>");
  grid::ElevationGridOptions options = service->grid();
  if (!options.has_max_robot_height() && !service->robot_description().empty()) {
    std::string robot = service->robot_description();
    if (!std::filesystem::exists(robot)) robot = ResourcePath("robots/" + robot);
    robot::RobotDescription description;
    config::LoadTextFile(robot, &description);
    options.set_max_robot_height(description.limits().max_height());
  }
  if (cli.Has("max-height")) options.set_max_robot_height(cli.GetDouble("max-height"));
  return options;
}

// --map: the grid of a `terrain map` directory, region by region through the ColumnStore (the
// catalogue follows the map's class names unless --config sets one).
std::unique_ptr<grid::ElevationGrid> GridOfMapDirectory(const CommandLine& cli,
                                                        const grid::GridServiceOptions& service,
                                                        grid::ElevationGridOptions options) {
  const std::filesystem::path map_dir = cli.Get("map");
  octree::OctreeOptions octree_options;
  if (cli.Has("octree-config")) {
    config::LoadTextFile(cli.Get("octree-config"), &octree_options);
  }
  const std::unique_ptr<octree::SemanticMap> restored =
      octree::RestoreMapDirectory(map_dir.string(), octree_options);
  const octree::SemanticMap& map = *restored;
  std::vector<std::string> class_names;
  if (std::filesystem::exists(map_dir / octree::kBlockFileName)) {
    class_names = octree::ReadMapBlocks(map_dir.string()).class_names;
  }
  if (!cli.Has("config") || !service.grid().has_catalogue()) {
    options.set_catalogue(grid_server::CatalogueForClassNames(class_names));
  }
  options.set_resolution(map.resolution());
  auto grid = std::make_unique<grid::ElevationGrid>(options);
  grid_server::ColumnStore store(grid->resolution());
  size_t regions = 0, unknown_labels = 0, above = 0;
  // Columns extracted a chunk of regions at a time (on the map's extraction_threads).
  constexpr size_t kRegionsPerChunk = 64;
  const std::vector<octree::RegionKey> all = map.AllRegions();
  for (size_t chunk = 0; chunk < all.size(); chunk += kRegionsPerChunk) {
    const std::vector<octree::RegionKey> keys(all.begin() + static_cast<long>(chunk),
                                              all.begin() + static_cast<long>(std::min(all.size(), chunk + kRegionsPerChunk)));
    const std::vector<octree::VoxelColumns> columns = map.ExtractColumns(keys);
    for (size_t i = 0; i < keys.size(); ++i) {
      const octree::RegionKey& r = keys[i];
      grid::ColumnUpdateStats stats;
      const grid_server::OfferResult res = store.Apply(r, columns[i], *grid, &stats);
      if (res.status == grid_server::OfferStatus::kInvalid) {
        log::Warn(kLog) << "region (" << r.x << ", " << r.y << ", " << r.z << ") skipped: " << res.message;
        continue;
      }
      ++regions;
      unknown_labels += stats.unknown_class_labels;
      above += stats.voxels_above_robot;
    }
  }
  std::cout << "grid of " << map_dir.string() << ": " << regions << " regions, "
            << grid->KnownCellCount() << " known cells at " << grid->resolution() << " m ("
            << grid->catalogue().name() << " classes), " << above
            << " voxel visits above the robot height " << grid->max_robot_height() << " m, "
            << unknown_labels << " labels outside the catalogue\n";
  return grid;
}

// Local ground of a plain OctoMap: Algorithm 1 over the voxel centres (the octree stage's
// code); without a plane, the horizontal plane through the lowest voxel.
grid::Plane LocalGround(const ColumnMap& columns, double resolution, bool* fitted) {
  std::vector<Eigen::Vector3d> centres;
  int32_t min_z = INT32_MAX;
  for (const auto& kv : columns) {
    for (int32_t z : kv.second) {
      centres.emplace_back((kv.first.first + 0.5) * resolution, (kv.first.second + 0.5) * resolution,
                           (z + 0.5) * resolution);
      min_z = std::min(min_z, z);
    }
  }
  octree::GroundPlaneOptions gp;
  gp.set_bin_width(std::max(gp.bin_width(), 2 * resolution));
  const octree::GroundPlaneResult plane = octree::EstimateGroundPlane(centres, gp);
  grid::Plane ground;
  if (plane.ok) {
    ground.normal = plane.plane.normal;
    ground.offset = plane.plane.offset;
  } else {
    ground.offset = min_z * resolution;
    log::Warn(kLog) << "no ground plane (" << plane.message << "): z = " << ground.offset << " m used";
  }
  *fitted = plane.ok;
  return ground;
}

// Feeds the columns into the grid in batches of at most 256 x 256 columns over their bounding
// box (each column's z indices sorted and made unique on the way).
void UpdateFromColumnMap(ColumnMap& columns, double resolution, const grid::Plane& ground,
                         grid::ElevationGrid* grid) {
  int32_t x0 = INT32_MAX, x1 = INT32_MIN, y0 = INT32_MAX, y1 = INT32_MIN;
  for (const auto& kv : columns) {
    x0 = std::min(x0, kv.first.first);
    x1 = std::max(x1, kv.first.first);
    y0 = std::min(y0, kv.first.second);
    y1 = std::max(y1, kv.first.second);
  }
  constexpr int32_t kChunk = 256;
  for (int32_t bx = x0; bx <= x1; bx += kChunk) {
    for (int32_t by = y0; by <= y1; by += kChunk) {
      grid::VoxelColumns batch;
      batch.resolution = resolution;
      batch.origin_key_x = bx;
      batch.origin_key_y = by;
      batch.size_x = static_cast<uint32_t>(std::min(kChunk, x1 - bx + 1));
      batch.size_y = static_cast<uint32_t>(std::min(kChunk, y1 - by + 1));
      batch.ground_plane = ground;
      batch.column_start.assign(size_t(batch.size_x) * batch.size_y + 1, 0);
      for (uint32_t cy = 0; cy < batch.size_y; ++cy) {
        for (uint32_t cx = 0; cx < batch.size_x; ++cx) {
          auto it = columns.find({bx + int32_t(cx), by + int32_t(cy)});
          if (it != columns.end()) {
            std::vector<int32_t>& z = it->second;
            std::sort(z.begin(), z.end());
            z.erase(std::unique(z.begin(), z.end()), z.end());
            batch.z_index.insert(batch.z_index.end(), z.begin(), z.end());
            batch.labels.insert(batch.labels.end(), z.size(), grid::kUnknownLabel);
          }
          batch.column_start[size_t(cy) * batch.size_x + cx + 1] = static_cast<uint32_t>(batch.z_index.size());
        }
      }
      grid->UpdateFromColumns(batch);
    }
  }
}

// --octomap: the grid of a plain OctoMap file, geometry only (every label unknown).
std::unique_ptr<grid::ElevationGrid> GridOfOctomap(const std::string& path,
                                                   grid::ElevationGridOptions options) {
  ColumnMap columns;
  const double resolution = ReadOctomap(path, &columns);
  if (columns.empty()) throw std::runtime_error(path + ": the OctoMap has no occupied voxel");
  options.set_resolution(resolution);
  auto grid = std::make_unique<grid::ElevationGrid>(options);
  bool plane_fitted = false;
  const grid::Plane ground = LocalGround(columns, resolution, &plane_fitted);
  UpdateFromColumnMap(columns, resolution, ground, grid.get());
  std::cout << "grid of " << path << ": " << columns.size() << " occupied columns, "
            << grid->KnownCellCount() << " known cells at " << resolution << " m (labels unknown), "
            << "ground " << (plane_fitted ? "plane fitted" : "lowest voxel") << ", max height "
            << grid->max_robot_height() << " m\n";
  return grid;
}

}  // namespace

int RunGrid(int argc, const char* const* argv) {
  CommandLine cli = GridCommandLine(argv[0]);
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (cli.Has("map") == cli.Has("octomap") || !cli.Has("out")) {
    std::cerr << argv[0] << ": give --out GRIDDIR and one of --map MAPDIR or --octomap FILE\n";
    return 2;
  }
  grid::GridServiceOptions service;
  const grid::ElevationGridOptions options = GridOptions(cli, &service);
  const std::filesystem::path out = cli.Get("out");
  const std::unique_ptr<grid::ElevationGrid> grid =
      cli.Has("map") ? GridOfMapDirectory(cli, service, options)
                     : GridOfOctomap(cli.Get("octomap"), options);
  if (grid->KnownCellCount() == 0) throw std::runtime_error("the grid holds no known cell");
  Export(*grid, out);
  if (cli.Has("pictures")) {
    grid_server::PictureOptions pictures;
    for (const std::string& f : grid_server::WritePictures(*grid, cli.Get("pictures"), pictures)) {
      std::cout << "  wrote " << f << "\n";
    }
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
