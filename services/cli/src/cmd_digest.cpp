// terrain digest: content digests of a map, to check that two runs built the same map (a
// replayed recording and the live run, two replicas, two hosts).
//   terrain digest [--octree DIR] [--grid FILE] [--json]
// --octree: an octree snapshot directory (terrain-octree --snapshot-dir, or a `terrain map`
// directory: octree.ot + map_state.pb); --grid: a grid snapshot (terrain-grid --snapshot DIR
// writes DIR/grid_snapshot.pb). The digests cover content only (voxels with statistics and
// labels, ground plane; tiles with heights and labels), not version counters, which count
// updates and so depend on timing.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "services/grid_server/lib/grid_snapshot.pb.h"
#include "services/octree/lib/octree_options.pb.h"
#include "services/octree/lib/map_snapshot.pb.h"
#include "subcommands.h"
#include "terrain/core/command_line.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/grid_files.h"
#include "terrain/octree/map_files.h"

namespace terrain {
namespace cli {
namespace {

std::string Hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

nlohmann::json OctreeDigest(const std::string& dir) {
  const std::unique_ptr<octree::SemanticMap> map = octree::RestoreMapDirectory(dir);
  return {{"digest", Hex(map->ContentDigest())}, {"leaves", map->LeafCount()}, {"map_version", map->version()}};
}

nlohmann::json GridDigest(const std::string& path) {
  grid::GridSnapshot snapshot;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in || !snapshot.ParseFromIstream(&in)) throw std::runtime_error(path + ": missing or not a grid snapshot");
  }
  grid::ElevationGridOptions options;
  options.set_resolution(snapshot.resolution());
  options.set_tile_size(snapshot.tile_size());
  options.set_catalogue(snapshot.catalogue());
  grid::ElevationGrid g(options);
  grid_server::RestoreGridSnapshot(g, path);
  return {{"digest", Hex(g.ContentDigest())}, {"tiles", g.TileKeys().size()}, {"known_cells", g.KnownCellCount()}};
}

}  // namespace

int RunDigest(int argc, const char* const* argv) {
  CommandLine cli("terrain digest",
                  "Content digests (FNV-1a 64) of an octree snapshot and a grid snapshot: equal "
                  "digests = the same map, whatever the version counters say.");
  cli.AddOption("octree", "DIR", "octree snapshot or `terrain map` directory (octree.ot + map_state.pb)");
  cli.AddOption("grid", "FILE", "grid snapshot (grid_snapshot.pb of terrain-grid --snapshot)");
  cli.AddFlag("json", "print one JSON object");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (!cli.Has("octree") && !cli.Has("grid")) {
    std::cerr << "terrain digest: give --octree DIR and/or --grid FILE\n" << cli.Usage();
    return 2;
  }
  nlohmann::json j = nlohmann::json::object();
  try {
    if (cli.Has("octree")) j["octree"] = OctreeDigest(cli.Get("octree"));
    if (cli.Has("grid")) j["grid"] = GridDigest(cli.Get("grid"));
  } catch (const std::exception& e) {
    std::cerr << "terrain digest: " << e.what() << "\n";
    return 1;
  }
  if (cli.Flag("json")) {
    std::cout << j.dump() << "\n";
  } else {
    if (j.contains("octree")) {
      std::cout << "octree " << j["octree"]["digest"].get<std::string>() << "  (" << j["octree"]["leaves"]
                << " leaves, map version " << j["octree"]["map_version"] << ")\n";
    }
    if (j.contains("grid")) {
      std::cout << "grid   " << j["grid"]["digest"].get<std::string>() << "  (" << j["grid"]["tiles"]
                << " tiles, " << j["grid"]["known_cells"] << " known cells)\n";
    }
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
