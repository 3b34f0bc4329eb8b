#pragma once
// Files of a map directory written by `terrain map` (and readable by every other tool):
//   MAPDIR/octree.ot        SemanticOcTree (octomap::AbstractOcTree::read), with map_state.pb
//                           beside it this is also a SemanticMap snapshot (RestoreSnapshot)
//   MAPDIR/octree.bt        occupancy only, plain OcTree (octovis)
//   MAPDIR/ground_plane.json  {"ok", "normal": [nx, ny, nz], "offset" [m], "inliers", ...}
//   MAPDIR/blocks.pb        block features + ground-truth labels (block_file.proto)
//   MAPDIR/summary.json     what was integrated / rejected, counts, timings
// The reader API below is what `terrain train` uses to load the features and labels of
// several maps. Errors are std::runtime_error naming the file.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "terrain/octree/semantic_map.h"
#include "terrain/octree/types.h"

namespace terrain {
namespace octree {

constexpr const char* kBlockFileName = "blocks.pb";
constexpr const char* kGroundPlaneFileName = "ground_plane.json";
constexpr uint32_t kBlockFileFormatVersion = 1;

// Content of a blocks.pb file.
struct BlockFile {
  std::string source;                    // dataset directory the map was built from
  double resolution = 0.0;               // fine voxel edge [m]
  int32_t block_size_voxels = 0;         // block edge [voxels]
  double block_size = 0.0;               // block edge [m]
  uint64_t map_version = 0;
  std::optional<Plane> ground_plane;     // the plane median heights refer to
  std::vector<std::string> class_names;  // class names in id order, empty when unknown
  uint64_t frames_integrated = 0;
  std::vector<BlockFeatures> blocks;     // sorted by key, ground_truth_label / votes filled

  // Blocks whose ground truth is known (ground_truth_label != kUnknownLabel).
  size_t LabelledCount() const;
};

// Every block of the map with its features (dirty blocks recomputed) and ground truth.
BlockFile CollectBlocks(SemanticMap& map, const std::string& source,
                        const std::vector<std::string>& class_names);

// Writes through a temporary file and rename. Throws std::runtime_error on I/O failure.
void WriteBlockFile(const std::string& path, const BlockFile& file);
// Throws std::runtime_error "PATH: ..." when the file is missing, not a block file, of another
// format version, or a block has histograms / colours of the wrong length.
BlockFile ReadBlockFile(const std::string& path);
// MAPDIR/blocks.pb.
BlockFile ReadMapBlocks(const std::string& map_dir);
// The map of a snapshot directory (octree.ot + map_state.pb: a `terrain map` directory or
// terrain-octree's --snapshot-dir), with the geometry (resolution, block and region size) the
// snapshot records. Throws std::runtime_error naming the file when map_state.pb is missing or
// not a map state, or when the snapshot does not restore.
// `options` gives everything else (e.g. the column_* rules of ExtractColumns); its geometry
// fields are replaced by the snapshot's.
std::unique_ptr<SemanticMap> RestoreMapDirectory(const std::string& dir,
                                                 const OctreeOptions& options = OctreeOptions());

// Ground plane as JSON: {"ok": bool, "normal": [..], "offset": d, "inliers": n,
// "tilt_deg": angle of the normal from +z [deg], "message": "..."}.
void WriteGroundPlaneJson(const std::string& path, const std::optional<Plane>& plane,
                          const GroundPlaneResult& result);
// nullopt when the file says "ok": false; throws std::runtime_error on a malformed file.
std::optional<Plane> ReadGroundPlaneJson(const std::string& path);

}  // namespace octree
}  // namespace terrain
