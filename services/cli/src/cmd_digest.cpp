// terrain digest: content digests of a map, to check that two runs built the same map (a
// replayed recording and the live run, two replicas, two hosts).
//   terrain digest [--octree DIR [--diff DIR2]] [--grid FILE] [--json]
// --octree: an octree snapshot directory (terrain-octree --snapshot-dir, or a `terrain map`
// directory: octree.ot + map_state.pb); --grid: a grid snapshot (terrain-grid --snapshot DIR
// writes DIR/grid_snapshot.pb). The digests cover content only (voxels with statistics and
// labels, ground plane; tiles with heights and labels), not version counters, which count
// updates and so depend on timing. --diff DIR2 says where two octrees differ, voxel by voxel:
// voxels only in one, occupancy (occupied / free), log-odds, statistics (count, mean colour and
// elevation) and labels, so that "the digests differ" can be traced to what differs.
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

// Where octree `b` differs from `a`, per leaf of `a` (pruned leaves compared at their depth).
nlohmann::json OctreeDiff(const octree::SemanticMap& a_map, const octree::SemanticMap& b_map) {
  const octree::SemanticOcTree& a = a_map.tree();
  const octree::SemanticOcTree& b = b_map.tree();
  if (a.getResolution() != b.getResolution()) throw std::invalid_argument("the two octrees have different resolutions");
  size_t only_a = 0, only_b = 0, depth_differs = 0, occupancy = 0, log_odds = 0, statistics = 0;
  size_t labels = 0, labels_one_unknown = 0, same = 0;
  for (auto it = a.begin_leafs(), end = a.end_leafs(); it != end; ++it) {
    const octree::SemanticOcTreeNode* nb = b.search(it.getKey());  // b's leaf at the key
    if (nb == nullptr) {
      ++only_a;
      continue;
    }
    const octree::SemanticOcTreeNode& na = *it;
    bool differs = false;
    // b's leaf is the node at a's depth only when b is pruned no higher than a there.
    if (b.search(it.getKey(), it.getDepth()) != nb) {
      ++depth_differs;
      differs = true;
    }
    if (a.isNodeOccupied(na) != b.isNodeOccupied(*nb)) {
      ++occupancy;
      differs = true;
    } else if (na.getLogOdds() != nb->getLogOdds()) {
      ++log_odds;
      differs = true;
    }
    if (na.count() != nb->count() || na.mean_r() != nb->mean_r() || na.mean_g() != nb->mean_g() ||
        na.mean_b() != nb->mean_b() || na.mean_elevation() != nb->mean_elevation()) {
      ++statistics;
      differs = true;
    }
    if (na.label() != nb->label()) {
      ++labels;
      if (na.label() == octree::kUnknownLabel || nb->label() == octree::kUnknownLabel) ++labels_one_unknown;
      differs = true;
    }
    if (!differs) ++same;
  }
  for (auto it = b.begin_leafs(), end = b.end_leafs(); it != end; ++it) {
    if (a.search(it.getKey()) == nullptr) ++only_b;
  }
  return {{"same", same},
          {"only_in_first", only_a},
          {"only_in_second", only_b},
          {"depth_differs", depth_differs},
          {"occupancy_differs", occupancy},
          {"log_odds_differs", log_odds},
          {"statistics_differ", statistics},
          {"labels_differ", labels},
          {"labels_differ_one_unknown", labels_one_unknown}};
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
  cli.AddOption("diff", "DIR", "with --octree: a second octree directory; says voxel by voxel where the two differ "
                "(occupancy, log-odds, statistics, labels)");
  cli.AddOption("grid", "FILE", "grid snapshot (grid_snapshot.pb of terrain-grid --snapshot)");
  cli.AddFlag("json", "print one JSON object");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (cli.Has("diff") && !cli.Has("octree")) {
    std::cerr << "terrain digest: --diff needs --octree\n" << cli.Usage();
    return 2;
  }
  if (!cli.Has("octree") && !cli.Has("grid")) {
    std::cerr << "terrain digest: give --octree DIR and/or --grid FILE\n" << cli.Usage();
    return 2;
  }
  nlohmann::json j = nlohmann::json::object();
  try {
    if (cli.Has("octree")) j["octree"] = OctreeDigest(cli.Get("octree"));
    if (cli.Has("diff")) {
      const std::unique_ptr<octree::SemanticMap> a = octree::RestoreMapDirectory(cli.Get("octree"));
      const std::unique_ptr<octree::SemanticMap> b = octree::RestoreMapDirectory(cli.Get("diff"));
      j["octree_diff"] = OctreeDiff(*a, *b);
    }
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
    if (j.contains("octree_diff")) {
      std::cout << "octree leaves against " << cli.Get("diff") << ":\n";
      for (const auto& [name, n] : j["octree_diff"].items()) std::cout << "  " << name << " " << n << "\n";
    }
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
