#include "terrain/grid_server/grid_files.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "services/grid_server/lib/grid_snapshot.pb.h"
#include "terrain/core/atomic_file.h"
#include "terrain/elevation_grid/export.h"

namespace terrain {
namespace grid_server {
namespace {

constexpr uint32_t kSnapshotFormat = 2;
constexpr uint32_t kTilesOnlySnapshotFormat = 1;

template <typename T>
std::string Bytes(const std::vector<T>& v) {
  static_assert(std::is_trivially_copyable<T>::value, "raw bytes of plain values only");
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

// Fills `out` from raw bytes; false when their length is not a multiple of sizeof(T).
template <typename T>
bool FromBytes(const std::string& bytes, std::vector<T>* out) {
  if (bytes.size() % sizeof(T) != 0) return false;
  out->resize(bytes.size() / sizeof(T));
  if (!bytes.empty()) std::memcpy(out->data(), bytes.data(), bytes.size());
  return true;
}

void SaveRegion(const RegionKey& key, const grid::VoxelColumns& c, grid::GridSnapshotRegion* r) {
  r->set_x(key.x);
  r->set_y(key.y);
  r->set_z(key.z);
  r->set_map_version(c.map_version);
  r->set_resolution(c.resolution);
  r->set_origin_key_x(c.origin_key_x);
  r->set_origin_key_y(c.origin_key_y);
  r->set_size_x(c.size_x);
  r->set_size_y(c.size_y);
  r->set_column_start(Bytes(c.column_start));
  r->set_z_index(Bytes(c.z_index));
  r->set_labels(Bytes(c.labels));
  if (!c.elevations.empty()) r->set_elevations(Bytes(c.elevations));
  r->set_ground_normal_x(c.ground_plane.normal.x());
  r->set_ground_normal_y(c.ground_plane.normal.y());
  r->set_ground_normal_z(c.ground_plane.normal.z());
  r->set_ground_offset(c.ground_plane.offset);
}

// Offers the saved regions to `store`; throws naming the file and region when one is malformed.
void RestoreRegions(const grid::GridSnapshot& snapshot, const std::string& path, ColumnStore& store) {
  for (const grid::GridSnapshotRegion& r : snapshot.regions()) {
    const std::string what = path + ": region (" + std::to_string(r.x()) + ", " + std::to_string(r.y()) +
                             ", " + std::to_string(r.z()) + ")";
    grid::VoxelColumns c;
    c.region.x = r.x();
    c.region.y = r.y();
    c.region.z = r.z();
    c.map_version = r.map_version();
    c.resolution = r.resolution();
    c.origin_key_x = r.origin_key_x();
    c.origin_key_y = r.origin_key_y();
    c.size_x = r.size_x();
    c.size_y = r.size_y();
    if (!FromBytes(r.column_start(), &c.column_start) || !FromBytes(r.z_index(), &c.z_index) ||
        !FromBytes(r.labels(), &c.labels) || !FromBytes(r.elevations(), &c.elevations)) {
      throw std::runtime_error(what + ": column arrays of a length that is not a whole number of values");
    }
    c.ground_plane.normal = Eigen::Vector3d(r.ground_normal_x(), r.ground_normal_y(), r.ground_normal_z());
    c.ground_plane.offset = r.ground_offset();
    const OfferResult offered = store.Offer(RegionKey{r.x(), r.y(), r.z()}, c);
    if (offered.status == OfferStatus::kInvalid) throw std::runtime_error(what + ": " + offered.message);
    if (offered.status != OfferStatus::kAccepted) throw std::runtime_error(what + ": saved twice");
  }
}

render::MapGeometry GeometryOf(const raster::RasterGrid& r) {
  render::MapGeometry g;
  g.origin_x = r.origin_x;
  g.origin_y = r.origin_y;
  g.resolution = r.resolution;
  return g;
}

void Overlay(render::Rendering& rendering, const PlanOverlay& overlay) {
  if (!overlay.paths.empty()) render::DrawPaths(rendering, overlay.paths);
  if (!overlay.footholds.empty()) render::DrawFootholds(rendering, overlay.footholds);
}

}  // namespace

void WriteGridSnapshot(const grid::ElevationGrid& grid, const std::string& path, const ColumnStore* store) {
  grid::GridSnapshot snapshot;
  snapshot.set_format_version(kSnapshotFormat);
  snapshot.set_resolution(grid.resolution());
  snapshot.set_tile_size(grid.tile_size());
  snapshot.set_catalogue(grid.catalogue().name());
  {
    const grid::ElevationGrid::View view = grid.Read();
    for (const grid::TileIndex& key : view.TileKeys()) {
      const std::optional<grid::TileRaster> tile = view.ExportTile(key);
      if (!tile) continue;
      grid::GridSnapshotTile* t = snapshot.add_tiles();
      t->set_x(key.x);
      t->set_y(key.y);
      t->set_version(tile->version);
      t->set_heights(std::string(reinterpret_cast<const char*>(tile->heights.data()),
                                 tile->heights.size() * sizeof(float)));
      t->set_labels(std::string(reinterpret_cast<const char*>(tile->labels.data()),
                                tile->labels.size()));
    }
  }
  if (store) {
    for (const auto& [key, columns] : store->regions()) SaveRegion(key, columns, snapshot.add_regions());
  }
  const std::filesystem::path target(path);
  if (target.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(target.parent_path(), ec);
    if (ec) throw std::runtime_error(path + ": cannot create the snapshot directory: " + ec.message());
  }
  // PATH.tmp, checked writes, fdatasync, rename, directory fsync: a failure (ENOSPC, EIO, a
  // crash) keeps the previous snapshot; AtomicFile removes the temporary file on an error.
  AtomicFile file(path);
  if (!snapshot.SerializeToOstream(&file.stream())) file.stream().setstate(std::ios::failbit);
  file.Commit();
}

size_t RestoreGridSnapshot(grid::ElevationGrid& grid, const std::string& path, ColumnStore* store) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the grid snapshot");
  grid::GridSnapshot snapshot;
  if (!snapshot.ParseFromIstream(&in)) throw std::runtime_error(path + ": not a grid snapshot");
  if (snapshot.format_version() != kSnapshotFormat && snapshot.format_version() != kTilesOnlySnapshotFormat) {
    throw std::runtime_error(path + ": snapshot format " + std::to_string(snapshot.format_version()) +
                             ", expected " + std::to_string(kTilesOnlySnapshotFormat) + " or " +
                             std::to_string(kSnapshotFormat));
  }
  if (std::abs(snapshot.resolution() - grid.resolution()) > 1e-9 ||
      snapshot.tile_size() != grid.tile_size() || snapshot.catalogue() != grid.catalogue().name()) {
    throw std::runtime_error(path + ": snapshot geometry (resolution " +
                             std::to_string(snapshot.resolution()) + " m, tile " +
                             std::to_string(snapshot.tile_size()) + ", catalogue '" +
                             snapshot.catalogue() + "') differs from the grid options");
  }
  const size_t cells = static_cast<size_t>(grid.tile_size()) * grid.tile_size();
  std::vector<grid::TileRaster> tiles;
  for (const grid::GridSnapshotTile& t : snapshot.tiles()) {
    if (t.heights().size() != cells * sizeof(float) || t.labels().size() != cells) {
      throw std::runtime_error(path + ": tile (" + std::to_string(t.x()) + ", " + std::to_string(t.y()) +
                               ") has the wrong number of cells");
    }
    grid::TileRaster tile;
    tile.key = grid::TileIndex{t.x(), t.y()};
    tile.version = t.version();
    tile.resolution = grid.resolution();
    tile.size_x = tile.size_y = static_cast<uint32_t>(grid.tile_size());
    tile.origin_x = tile.key.x * grid.tile_size() * grid.resolution();
    tile.origin_y = tile.key.y * grid.tile_size() * grid.resolution();
    tile.heights.resize(cells);
    std::memcpy(tile.heights.data(), t.heights().data(), cells * sizeof(float));
    tile.labels.assign(t.labels().begin(), t.labels().end());
    tile.catalogue = grid.catalogue().name();
    tiles.push_back(std::move(tile));
  }
  // The regions first, into a scratch store: a malformed one leaves grid and store unchanged.
  ColumnStore restored_store(grid.resolution());
  if (store) RestoreRegions(snapshot, path, restored_store);
  size_t applied = 0;
  for (const grid::TileRaster& tile : tiles) {
    const grid::TileApplyResult r = grid.ApplyTile(tile);
    if (r.status == grid::TileApplyStatus::kApplied) ++applied;
    if (r.status == grid::TileApplyStatus::kInvalid) {
      throw std::runtime_error(path + ": tile (" + std::to_string(tile.key.x) + ", " +
                               std::to_string(tile.key.y) + "): " + r.message);
    }
  }
  if (store) *store = std::move(restored_store);
  return applied;
}

void ReadPlanJson(const std::string& path, PlanOverlay* overlay) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the plan file");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("path") || !j.at("path").is_array()) {
    throw std::runtime_error(path + ": no \"path\" array of [x, y] points");
  }
  render::Path p;
  p.label = std::filesystem::path(path).stem().string();
  size_t i = 0;
  for (const auto& point : j.at("path")) {
    if (!point.is_array() || point.size() < 2 || !point[0].is_number() || !point[1].is_number()) {
      throw std::runtime_error(path + ": path[" + std::to_string(i) + "] is not [x, y]");
    }
    p.points.push_back({point[0].get<double>(), point[1].get<double>()});
    ++i;
  }
  overlay->paths.push_back(std::move(p));
  if (j.contains("states") && j.at("states").is_array()) {
    for (const auto& state : j.at("states")) {
      if (!state.is_object() || !state.contains("feet") || !state.at("feet").is_array()) continue;
      for (const auto& foot : state.at("feet")) {
        if (foot.is_array() && foot.size() >= 2 && foot[0].is_number() && foot[1].is_number()) {
          overlay->footholds.push_back({foot[0].get<double>(), foot[1].get<double>()});
        } else if (foot.is_object() && foot.contains("x") && foot.contains("y")) {
          overlay->footholds.push_back({foot.at("x").get<double>(), foot.at("y").get<double>()});
        }
      }
    }
  }
}

std::string CatalogueForClassNames(const std::vector<std::string>& names) {
  if (names.empty()) return "outdoor";
  for (const char* name : {"outdoor", "indoor"}) {
    if (classes::Catalogue::ByName(name).Names() == names) return name;
  }
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  throw std::invalid_argument("class names [" + list + "] match neither the outdoor nor the indoor catalogue");
}

std::vector<std::string> WritePictures(const raster::RasterGrid& raster,
                                       const grid::ElevationGrid* grid, const std::string& dir,
                                       const PictureOptions& options, const PlanOverlay& overlay) {
  std::filesystem::create_directories(dir);
  std::vector<std::string> written;
  const render::MapGeometry geometry = GeometryOf(raster);
  const classes::Catalogue& catalogue =
      grid ? grid->catalogue() : classes::Catalogue::ByName(CatalogueForClassNames(raster.classes));
  render::RenderOptions ro;
  ro.max_map_size_px = options.max_size_px;
  if (options.class_map) {
    cv::Mat ids(raster.height, raster.width, CV_8UC1, const_cast<uint8_t*>(raster.class_ids.data()));
    ro.title = "terrain classes";
    render::Rendering r = render::RenderClassMap(ids, geometry, catalogue, ro);
    Overlay(r, overlay);
    const std::string path = (std::filesystem::path(dir) / "classes.png").string();
    render::WritePng(path, r.image);
    written.push_back(path);
  }
  if (options.elevation) {
    cv::Mat heights(raster.height, raster.width, CV_32FC1, const_cast<float*>(raster.heights.data()));
    render::RenderOptions eo = ro;
    eo.title = "elevation [m]";
    eo.hillshade = true;
    render::Rendering r = render::RenderElevation(heights, geometry, eo);
    Overlay(r, overlay);
    const std::string path = (std::filesystem::path(dir) / "elevation.png").string();
    render::WritePng(path, r.image);
    written.push_back(path);
  }
  if (options.spherical_variance && grid != nullptr) {
    const double max_x = raster.origin_x + raster.width * raster.resolution;
    const double max_y = raster.origin_y + raster.height * raster.resolution;
    const grid::RegionRaster omega = grid->Read().SphericalVarianceMap(
        raster.origin_x, raster.origin_y, max_x, max_y, options.patch_length, options.patch_width);
    const raster::RasterGrid o = grid::ToRaster(omega, catalogue);
    cv::Mat values(o.height, o.width, CV_32FC1, const_cast<float*>(o.heights.data()));
    render::RenderOptions so = ro;
    so.title = "spherical variance";
    render::Rendering r = render::RenderScalarMap(values, GeometryOf(o), "omega", "", so);
    Overlay(r, overlay);
    const std::string path = (std::filesystem::path(dir) / "spherical_variance.png").string();
    render::WritePng(path, r.image);
    written.push_back(path);
  }
  return written;
}

std::vector<std::string> WritePictures(const grid::ElevationGrid& grid, const std::string& dir,
                                       const PictureOptions& options, const PlanOverlay& overlay) {
  return WritePictures(grid::ToRaster(grid), &grid, dir, options, overlay);
}

}  // namespace grid_server
}  // namespace terrain
