#include "terrain/core/resources.h"
#include "terrain/grid_server/grid_core.h"

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "common/robot/robot_description.pb.h"
#include "terrain/config/options_file.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/column_store.h"
#include "terrain/grid_server/grid_files.h"

namespace terrain {
namespace grid_server {
namespace {

std::string RobotPath(const std::string& path) {
  if (path.empty() || std::filesystem::exists(path) || std::filesystem::path(path).is_absolute()) {
    return path;
  }
  return ResourcePath("robots/" + path);
}

}  // namespace

grid::ElevationGridOptions ResolveGridOptions(const grid::GridServiceOptions& options,
                                              double* patch_length, double* patch_width) {
  grid::ElevationGridOptions g = options.grid();
  double length = options.patch_length(), width = options.patch_width();
  if (!options.robot_description().empty()) {
    const std::string path = RobotPath(options.robot_description());
    robot::RobotDescription robot;
    try {
      robot = config::LoadOptions<robot::RobotDescription>(path);
    } catch (const std::exception& e) {
      throw std::runtime_error("robot description " + path + ": " + e.what());
    }
    if (!g.has_max_robot_height()) g.set_max_robot_height(robot.limits().max_height());
    if (!options.has_patch_length()) length = robot.body().length();
    if (!options.has_patch_width()) width = robot.body().width();
  }
  if (patch_length) *patch_length = length;
  if (patch_width) *patch_width = width;
  return g;
}

GridCore::GridCore(const grid::GridServiceOptions& options)
    : options_(options),
      grid_options_(ResolveGridOptions(options, &patch_length_, &patch_width_)),
      grid_(std::make_unique<grid::ElevationGrid>(grid_options_)),
      store_(std::make_unique<ColumnStore>(grid_options_.resolution())) {}

GridCore::~GridCore() = default;

ColumnsOutcome GridCore::ApplyColumns(const map_types::VoxelColumns& columns) {
  const RegionKey& key = columns.region;
  ColumnsOutcome out;
  grid::ColumnUpdateStats stats;
  OfferResult r;
  try {
    r = store_->Apply(key, columns, *grid_, &stats);
  } catch (const std::invalid_argument& e) {
    out.status = ColumnsOutcome::Status::kInvalid;
    out.message = e.what();
    return out;
  }
  out.message = r.message;
  switch (r.status) {
    case OfferStatus::kAccepted: out.status = ColumnsOutcome::Status::kApplied; break;
    case OfferStatus::kDuplicate: out.status = ColumnsOutcome::Status::kDuplicate; break;
    case OfferStatus::kStale: out.status = ColumnsOutcome::Status::kStale; break;
    case OfferStatus::kInvalid: out.status = ColumnsOutcome::Status::kInvalid; break;
  }
  out.cells_changed = stats.cells_changed;
  out.cells_known = stats.cells_known;
  out.cells_unknown = stats.cells_unknown;
  out.voxels_above_robot = stats.voxels_above_robot;
  out.unknown_class_labels = stats.unknown_class_labels;
  return out;
}

std::vector<grid::TileRaster> GridCore::TakeChangedTiles() {
  const std::vector<grid::TileIndex> keys = grid_->TakeChangedTiles();
  std::vector<grid::TileRaster> out;
  out.reserve(keys.size());
  const grid::ElevationGrid::View view = grid_->Read();
  for (const grid::TileIndex& k : keys) {
    std::optional<grid::TileRaster> t = view.ExportTile(k);
    if (t) out.push_back(std::move(*t));
  }
  return out;
}

std::vector<grid::TileRaster> GridCore::AllTiles() const { return ExportTiles(*grid_); }

GridReply GridCore::Answer(const GridQuery& q) const {
  GridReply invalid;
  invalid.request_id = q.request_id;
  invalid.client_id = q.client_id;
  invalid.level = q.level;
  invalid.status = QueryStatus::kInvalid;
  if (!q.level_valid) {
    invalid.message = "unknown level (FINE or COARSE)";
    return invalid;
  }
  if (!std::isfinite(q.min_x) || !std::isfinite(q.min_y) || !std::isfinite(q.max_x) ||
      !std::isfinite(q.max_y)) {
    invalid.message = "region bounds must be finite";
    return invalid;
  }
  if (!(q.min_x < q.max_x) || !(q.min_y < q.max_y)) {
    invalid.message = "empty or inverted region: min must be below max on both axes";
    return invalid;
  }
  const double r = q.level == Level::kCoarse ? grid_->coarse_resolution() : grid_->resolution();
  const double cells = std::ceil((q.max_x - q.min_x) / r + 1) * std::ceil((q.max_y - q.min_y) / r + 1);
  if (cells > static_cast<double>(options_.query().max_cells())) {
    // `cells` may be 1e600 -> inf for a huge finite box: printed as a double, the cast to an
    // integer was undefined (found by dds_grid_fuzzer).
    std::ostringstream text;
    text << "region of about " << std::setprecision(3) << cells << " cells exceeds query.max_cells = "
         << options_.query().max_cells();
    invalid.message = text.str();
    return invalid;
  }
  try {
    const grid::ElevationGrid::View view = grid_->Read();
    const grid::RegionRaster region = q.level == Level::kCoarse
                                          ? view.ExtractCoarse(q.min_x, q.min_y, q.max_x, q.max_y)
                                          : view.ExtractFine(q.min_x, q.min_y, q.max_x, q.max_y);
    return ToReply(region, q.request_id, q.client_id);
  } catch (const std::invalid_argument& e) {
    invalid.message = e.what();
    return invalid;
  }
}

std::string GridCore::snapshot_path() const {
  return (std::filesystem::path(options_.snapshot().directory()) / kSnapshotFileName).string();
}

size_t GridCore::RestoreSnapshot() {
  if (!snapshots_enabled() || !std::filesystem::exists(snapshot_path())) return 0;
  // Restore into a scratch grid first: a corrupt file leaves the service's grid untouched.
  grid::ElevationGrid scratch(grid_options_);
  auto store = std::make_unique<ColumnStore>(grid_options_.resolution());
  const size_t n = RestoreGridSnapshot(scratch, snapshot_path(), store.get());
  for (const grid::TileRaster& t : ExportTiles(scratch)) grid_->ApplyTile(t);
  store_ = std::move(store);
  return n;
}

void GridCore::WriteSnapshot() const { WriteGridSnapshot(*grid_, snapshot_path(), store_.get()); }

std::vector<std::string> GridCore::WritePictures(const std::string& dir) const {
  if (grid_->KnownCellCount() == 0) return {};
  PictureOptions p;
  p.class_map = options_.pictures().class_map();
  p.elevation = options_.pictures().elevation();
  p.spherical_variance = options_.pictures().spherical_variance();
  p.max_size_px = options_.pictures().max_size_px();
  p.patch_length = patch_length_;
  p.patch_width = patch_width_;
  return grid_server::WritePictures(*grid_, dir, p);
}

size_t GridCore::known_cells() const { return grid_->KnownCellCount(); }
size_t GridCore::tile_count() const { return grid_->TileKeys().size(); }

}  // namespace grid_server
}  // namespace terrain
