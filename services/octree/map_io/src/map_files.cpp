#include "terrain/octree/map_files.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "services/octree/lib/map_snapshot.pb.h"
#include "services/octree/lib/octree_options.pb.h"
#include "services/octree/map_io/block_file.pb.h"
#include "terrain/core/atomic_file.h"

namespace terrain {
namespace octree {

size_t BlockFile::LabelledCount() const {
  size_t n = 0;
  for (const BlockFeatures& b : blocks) n += b.ground_truth_label != kUnknownLabel ? 1 : 0;
  return n;
}

BlockFile CollectBlocks(SemanticMap& map, const std::string& source,
                        const std::vector<std::string>& class_names) {
  BlockFile file;
  file.source = source;
  file.resolution = map.resolution();
  file.block_size_voxels = map.options().block_size_voxels();
  file.block_size = map.block_size();
  file.class_names = class_names;
  file.frames_integrated = map.stats().frames_integrated;
  for (const RegionKey& r : map.AllRegions()) {
    RegionBlocks region = map.ExtractRegion(r);
    for (BlockFeatures& b : region.blocks) file.blocks.push_back(std::move(b));
  }
  std::sort(file.blocks.begin(), file.blocks.end(),
            [](const BlockFeatures& a, const BlockFeatures& b) { return a.key < b.key; });
  file.ground_plane = map.ground_plane();
  file.map_version = map.version();
  return file;
}

void WriteBlockFile(const std::string& path, const BlockFile& file) {
  BlockFeatureFile msg;
  msg.set_format_version(kBlockFileFormatVersion);
  msg.set_source(file.source);
  msg.set_resolution(file.resolution);
  msg.set_block_size_voxels(file.block_size_voxels);
  msg.set_block_size(file.block_size);
  msg.set_map_version(file.map_version);
  if (file.ground_plane) {
    BlockFilePlane* p = msg.mutable_ground_plane();
    p->set_nx(file.ground_plane->normal.x());
    p->set_ny(file.ground_plane->normal.y());
    p->set_nz(file.ground_plane->normal.z());
    p->set_offset(file.ground_plane->offset);
  }
  for (const std::string& name : file.class_names) msg.add_class_names(name);
  msg.set_frames_integrated(file.frames_integrated);
  for (const BlockFeatures& b : file.blocks) {
    BlockRecord* r = msg.add_blocks();
    r->set_x(b.key.x);
    r->set_y(b.key.y);
    r->set_z(b.key.z);
    r->set_point_count(b.point_count);
    r->set_voxel_count(b.voxel_count);
    for (float v : b.mean_rgb) r->add_mean_rgb(v);
    r->set_median_height(b.median_height);
    r->set_mean_hue(b.mean_hue);
    r->set_mean_saturation(b.mean_saturation);
    for (float v : b.hue_histogram) r->add_hue_histogram(v);
    for (float v : b.saturation_histogram) r->add_saturation_histogram(v);
    for (float v : b.extended) r->add_extended(v);
    r->set_ground_truth_label(b.ground_truth_label);
    r->set_ground_truth_votes(b.ground_truth_votes);
    r->set_ground_truth_no_class_votes(b.ground_truth_no_class_votes);
  }
  std::string bytes;
  if (!msg.SerializeToString(&bytes)) throw std::runtime_error(path + ": cannot serialise the block file");
  WriteFileAtomically(path, bytes);
}

BlockFile ReadBlockFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the block file");
  BlockFeatureFile msg;
  if (!msg.ParseFromIstream(&in)) throw std::runtime_error(path + ": not a block feature file (protobuf parse failed)");
  if (msg.format_version() != kBlockFileFormatVersion) {
    throw std::runtime_error(path + ": block file format version " + std::to_string(msg.format_version()) +
                             ", expected " + std::to_string(kBlockFileFormatVersion));
  }
  if (!(msg.resolution() > 0) || msg.block_size_voxels() < 1) {
    throw std::runtime_error(path + ": resolution / block_size_voxels missing or not positive");
  }
  BlockFile file;
  file.source = msg.source();
  file.resolution = msg.resolution();
  file.block_size_voxels = msg.block_size_voxels();
  file.block_size = msg.block_size();
  file.map_version = msg.map_version();
  if (msg.has_ground_plane()) {
    Plane p;
    p.normal = Eigen::Vector3d(msg.ground_plane().nx(), msg.ground_plane().ny(), msg.ground_plane().nz());
    p.offset = msg.ground_plane().offset();
    if (!p.normal.allFinite() || std::abs(p.normal.norm() - 1.0) > 1e-6 || !std::isfinite(p.offset)) {
      throw std::runtime_error(path + ": ground plane normal not finite and unit length");
    }
    file.ground_plane = p;
  }
  for (const std::string& name : msg.class_names()) file.class_names.push_back(name);
  file.frames_integrated = msg.frames_integrated();
  file.blocks.reserve(static_cast<size_t>(msg.blocks_size()));
  for (int i = 0; i < msg.blocks_size(); ++i) {
    const BlockRecord& r = msg.blocks(i);
    const std::string where = path + ": block " + std::to_string(i) + " (" + std::to_string(r.x()) + ", " +
                              std::to_string(r.y()) + ", " + std::to_string(r.z()) + "): ";
    if (r.mean_rgb_size() != 3) throw std::runtime_error(where + "mean_rgb has " + std::to_string(r.mean_rgb_size()) + " values, expected 3");
    if (r.hue_histogram_size() != kHistogramBins || r.saturation_histogram_size() != kHistogramBins) {
      throw std::runtime_error(where + "histograms must have " + std::to_string(kHistogramBins) + " bins");
    }
    // Files of the first slices of issue 23 hold the values before the context group: they
    // load (layout 'outdoor' reads none of them; an extended model refuses them, naming the block).
    if (r.extended_size() != 0 && r.extended_size() != kExtendedFeatureCount &&
        r.extended_size() != kExtendedFeatureCountBeforeContext) {
      throw std::runtime_error(where + "extended has " + std::to_string(r.extended_size()) + " values, expected " +
                               std::to_string(kExtendedFeatureCount) + " (or " +
                               std::to_string(kExtendedFeatureCountBeforeContext) + " before the context group, or none)");
    }
    if (r.ground_truth_label() > 255) throw std::runtime_error(where + "ground_truth_label > 255");
    BlockFeatures b;
    b.key = BlockKey{r.x(), r.y(), r.z()};
    b.point_count = r.point_count();
    b.voxel_count = r.voxel_count();
    for (int k = 0; k < 3; ++k) b.mean_rgb[static_cast<size_t>(k)] = r.mean_rgb(k);
    b.median_height = r.median_height();
    b.mean_hue = r.mean_hue();
    b.mean_saturation = r.mean_saturation();
    for (int k = 0; k < kHistogramBins; ++k) {
      b.hue_histogram[static_cast<size_t>(k)] = r.hue_histogram(k);
      b.saturation_histogram[static_cast<size_t>(k)] = r.saturation_histogram(k);
    }
    b.extended.assign(r.extended().begin(), r.extended().end());
    b.ground_truth_label = static_cast<uint8_t>(r.ground_truth_label());
    b.ground_truth_votes = r.ground_truth_votes();
    b.ground_truth_no_class_votes = r.ground_truth_no_class_votes();
    file.blocks.push_back(b);
  }
  return file;
}

BlockFile ReadMapBlocks(const std::string& map_dir) {
  return ReadBlockFile((std::filesystem::path(map_dir) / kBlockFileName).string());
}

std::unique_ptr<SemanticMap> RestoreMapDirectory(const std::string& dir, const OctreeOptions& base) {
  const std::string state_path = SnapshotStatePath(dir);
  MapSnapshotState state;
  {
    std::ifstream in(state_path, std::ios::binary);
    if (!in || !state.ParseFromIstream(&in)) {
      throw std::runtime_error(state_path + ": missing or not a map state (is " + dir +
                               " a `terrain map` or octree snapshot directory?)");
    }
  }
  OctreeOptions options = base;
  options.set_resolution(state.resolution());
  options.set_block_size_voxels(state.block_size_voxels());
  options.set_region_size_blocks(state.region_size_blocks());
  auto map = std::make_unique<SemanticMap>(options);
  map->RestoreSnapshot(dir);
  return map;
}

void WriteGroundPlaneJson(const std::string& path, const std::optional<Plane>& plane,
                          const GroundPlaneResult& result) {
  nlohmann::json j;
  j["ok"] = plane.has_value();
  if (plane) {
    j["normal"] = {plane->normal.x(), plane->normal.y(), plane->normal.z()};
    j["offset"] = plane->offset;
    j["tilt_deg"] = std::acos(std::min(1.0, std::abs(plane->normal.z()))) * 180.0 / M_PI;
  }
  j["inliers"] = result.inliers;
  j["refinements"] = result.iterations;
  j["gravity_prior_used"] = result.gravity_prior_used;
  j["message"] = result.message;
  WriteFileAtomically(path, j.dump(2) + "\n");
}

std::optional<Plane> ReadGroundPlaneJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (!j.at("ok").get<bool>()) return std::nullopt;
    const auto& n = j.at("normal");
    if (!n.is_array() || n.size() != 3) throw std::runtime_error("'normal' must be [nx, ny, nz]");
    Plane p;
    p.normal = Eigen::Vector3d(n[0].get<double>(), n[1].get<double>(), n[2].get<double>());
    p.offset = j.at("offset").get<double>();
    return p;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

}  // namespace octree
}  // namespace terrain
