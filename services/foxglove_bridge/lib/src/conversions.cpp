#include "terrain/foxglove_bridge/conversions.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "foxglove/PoseInFrame.pb.h"
#include "terrain/classes/catalogue.h"
#include "terrain/foxglove_bridge/schemas.h"

namespace terrain {
namespace foxglove_bridge {
namespace {

using Json = nlohmann::json;

void SetPose(const Eigen::Vector3d& p, const Eigen::Quaterniond& q, foxglove::Pose* out) {
  out->mutable_position()->set_x(p.x());
  out->mutable_position()->set_y(p.y());
  out->mutable_position()->set_z(p.z());
  out->mutable_orientation()->set_x(q.x());
  out->mutable_orientation()->set_y(q.y());
  out->mutable_orientation()->set_z(q.z());
  out->mutable_orientation()->set_w(q.w());
}

void SetColor(double r, double g, double b, double a, foxglove::Color* out) {
  out->set_r(r);
  out->set_g(g);
  out->set_b(b);
  out->set_a(a);
}

Eigen::Quaterniond FromRpy(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

double YawOf(double x, double y, double z, double w) {
  if (x == 0 && y == 0 && z == 0 && w == 0) return 0.0;
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

double Number(const Json& j, const char* path_text, std::initializer_list<const char*> path) {
  const Json* cur = &j;
  for (const char* key : path) {
    if (!cur->is_object() || !cur->contains(key)) {
      throw std::invalid_argument(std::string("goal: missing '") + path_text + "'");
    }
    cur = &cur->at(key);
  }
  if (!cur->is_number())
    throw std::invalid_argument(std::string("goal: '") + path_text + "' must be a number");
  return cur->get<double>();
}

// The first 9 bytes of a Grid cell: elevation float32 little-endian @0 [m] (NaN unknown), class
// uint8 @4 (255 unknown), red green blue alpha uint8 @5-8 = the class colour (grey for a known
// height without a label; alpha 0: unknown).
void EncodeCell(float height, uint8_t label, const classes::Catalogue& catalogue, char* cell) {
  uint32_t bits;
  std::memcpy(&bits, &height, 4);
  for (int b = 0; b < 4; ++b) cell[b] = static_cast<char>((bits >> (8 * b)) & 0xff);
  cell[4] = static_cast<char>(label);
  if (catalogue.Contains(label)) {
    const auto& rgb = catalogue.at(label).colour;
    cell[5] = static_cast<char>(rgb[0]);
    cell[6] = static_cast<char>(rgb[1]);
    cell[7] = static_cast<char>(rgb[2]);
    cell[8] = static_cast<char>(255);
  } else if (!std::isnan(height)) {
    cell[5] = cell[6] = cell[7] = static_cast<char>(128);
    cell[8] = static_cast<char>(255);
  }
}

}  // namespace

foxglove::Grid ToGrid(const grid::TileRaster& tile, int64_t stamp_ns, const std::string& frame_id) {
  const size_t cells = static_cast<size_t>(tile.size_x) * tile.size_y;
  if (tile.size_x == 0 || tile.size_y == 0 || tile.heights.size() != cells ||
      tile.labels.size() != cells) {
    throw std::invalid_argument("tile (" + std::to_string(tile.key.x) + ", " +
                                std::to_string(tile.key.y) + "): " + std::to_string(tile.size_x) +
                                " x " + std::to_string(tile.size_y) + " cells but " +
                                std::to_string(tile.heights.size()) + " heights and " +
                                std::to_string(tile.labels.size()) + " labels");
  }
  if (!(tile.resolution > 0) || !std::isfinite(tile.origin_x) || !std::isfinite(tile.origin_y)) {
    throw std::invalid_argument("tile (" + std::to_string(tile.key.x) + ", " +
                                std::to_string(tile.key.y) + "): bad resolution or origin");
  }
  const classes::Catalogue& catalogue = classes::Catalogue::ByName(tile.catalogue);
  foxglove::Grid g;
  SetTimestamp(stamp_ns, g.mutable_timestamp());
  g.set_frame_id(frame_id);
  SetPose(Eigen::Vector3d(tile.origin_x, tile.origin_y, 0.0), Eigen::Quaterniond::Identity(),
          g.mutable_pose());
  g.set_column_count(tile.size_x);
  g.mutable_cell_size()->set_x(tile.resolution);
  g.mutable_cell_size()->set_y(tile.resolution);
  g.set_cell_stride(kGridCellStride);
  g.set_row_stride(kGridCellStride * tile.size_x);
  struct Field {
    const char* name;
    uint32_t offset;
    foxglove::PackedElementField::NumericType type;
  };
  const Field fields[] = {{"elevation", 0, foxglove::PackedElementField::FLOAT32},
                          {"class", 4, foxglove::PackedElementField::UINT8},
                          {"red", 5, foxglove::PackedElementField::UINT8},
                          {"green", 6, foxglove::PackedElementField::UINT8},
                          {"blue", 7, foxglove::PackedElementField::UINT8},
                          {"alpha", 8, foxglove::PackedElementField::UINT8}};
  for (const Field& f : fields) {
    auto* out = g.add_fields();
    out->set_name(f.name);
    out->set_offset(f.offset);
    out->set_type(f.type);
  }
  std::string data(cells * kGridCellStride, '\0');
  for (size_t i = 0; i < cells; ++i) {
    EncodeCell(tile.heights[i], tile.labels[i], catalogue, &data[i * kGridCellStride]);
  }
  g.set_data(std::move(data));
  return g;
}

CoarseMap::CoarseMap(int coarse_factor) : coarse_factor_(coarse_factor) {
  if (coarse_factor < 1) {
    throw std::invalid_argument("coarse map: the coarse factor must be >= 1, not " +
                                std::to_string(coarse_factor));
  }
}

bool CoarseMap::Apply(const grid::TileRaster& tile) {
  if (!grid_) {
    grid::ElevationGridOptions o;
    o.set_resolution(tile.resolution);
    o.set_tile_size(static_cast<int32_t>(tile.size_x));
    o.set_coarse_factor(std::min<int32_t>(coarse_factor_, static_cast<int32_t>(tile.size_x)));
    o.set_catalogue(tile.catalogue);
    grid_ = std::make_unique<grid::ElevationGrid>(o);
  }
  const grid::TileApplyResult r = grid_->ApplyTile(tile);
  if (r.status == grid::TileApplyStatus::kInvalid) {
    throw std::invalid_argument("tile (" + std::to_string(tile.key.x) + ", " +
                                std::to_string(tile.key.y) +
                                ") does not fit the coarse grid: " + r.message);
  }
  return r.status == grid::TileApplyStatus::kApplied;
}

std::optional<foxglove::Grid> CoarseMap::Build(int64_t stamp_ns,
                                               const std::string& frame_id) const {
  if (!grid_) return std::nullopt;
  grid::ElevationGrid::View view = grid_->Read();
  grid::CellIndex lo, hi;
  if (!view.KnownBounds(&lo, &hi)) return std::nullopt;
  // Exactly the coarse cells holding known fine cells: a box from a quarter into the first to a
  // quarter short of the end of the last (ExtractCoarse takes every cell it touches).
  const grid::CoarseIndex c0 = grid_->CoarseOf(lo), c1 = grid_->CoarseOf(hi);
  const double r = grid_->coarse_resolution();
  const grid::RegionRaster coarse = view.ExtractCoarse((c0.x + 0.25) * r, (c0.y + 0.25) * r,
                                                       (c1.x + 0.75) * r, (c1.y + 0.75) * r);
  return ToCoarseGrid(coarse, grid_->options().catalogue(), stamp_ns, frame_id);
}

foxglove::Grid ToCoarseGrid(const grid::RegionRaster& coarse, const std::string& catalogue_name,
                            int64_t stamp_ns, const std::string& frame_id) {
  const size_t cells = static_cast<size_t>(coarse.size_x) * coarse.size_y;
  const classes::Catalogue& catalogue = classes::Catalogue::ByName(catalogue_name);
  if (!coarse.coarse || cells == 0 || coarse.heights.size() != cells ||
      coarse.labels.size() != cells || coarse.known_fraction.size() != cells ||
      coarse.class_count != catalogue.size() ||
      coarse.class_probabilities.size() != cells * coarse.class_count) {
    throw std::invalid_argument(
        "coarse grid: " + std::to_string(coarse.size_x) + " x " + std::to_string(coarse.size_y) +
        " cells (coarse " + std::to_string(coarse.coarse) + ") but " +
        std::to_string(coarse.heights.size()) + " heights, " +
        std::to_string(coarse.labels.size()) + " labels, " +
        std::to_string(coarse.class_probabilities.size()) + " probabilities of " +
        std::to_string(coarse.class_count) + " classes (catalogue '" + catalogue_name + "' has " +
        std::to_string(catalogue.size()) + ")");
  }
  if (!(coarse.resolution > 0) || !std::isfinite(coarse.origin_x) ||
      !std::isfinite(coarse.origin_y)) {
    throw std::invalid_argument("coarse grid: bad resolution or origin");
  }
  const uint32_t stride = kCoarseCellFixedBytes + coarse.class_count;
  foxglove::Grid g;
  SetTimestamp(stamp_ns, g.mutable_timestamp());
  g.set_frame_id(frame_id);
  SetPose(Eigen::Vector3d(coarse.origin_x, coarse.origin_y, 0.0), Eigen::Quaterniond::Identity(),
          g.mutable_pose());
  g.set_column_count(coarse.size_x);
  g.mutable_cell_size()->set_x(coarse.resolution);
  g.mutable_cell_size()->set_y(coarse.resolution);
  g.set_cell_stride(stride);
  g.set_row_stride(stride * coarse.size_x);
  auto add_field = [&g](const std::string& name, uint32_t offset,
                        foxglove::PackedElementField::NumericType type) {
    auto* out = g.add_fields();
    out->set_name(name);
    out->set_offset(offset);
    out->set_type(type);
  };
  add_field("elevation", 0, foxglove::PackedElementField::FLOAT32);
  add_field("class", 4, foxglove::PackedElementField::UINT8);
  add_field("red", 5, foxglove::PackedElementField::UINT8);
  add_field("green", 6, foxglove::PackedElementField::UINT8);
  add_field("blue", 7, foxglove::PackedElementField::UINT8);
  add_field("alpha", 8, foxglove::PackedElementField::UINT8);
  add_field("known", 9, foxglove::PackedElementField::UINT8);
  for (uint32_t c = 0; c < coarse.class_count; ++c) {
    add_field("p_" + catalogue.at(static_cast<uint8_t>(c)).name, kCoarseCellFixedBytes + c,
              foxglove::PackedElementField::UINT8);
  }
  auto byte = [](float v01) {
    const float v = std::isfinite(v01) ? std::min(1.f, std::max(0.f, v01)) : 0.f;
    return static_cast<char>(static_cast<uint8_t>(std::lround(v * 255.f)));
  };
  std::string data(cells * stride, '\0');
  for (size_t i = 0; i < cells; ++i) {
    char* cell = &data[i * stride];
    EncodeCell(coarse.heights[i], coarse.labels[i], catalogue, cell);
    cell[9] = byte(coarse.known_fraction[i]);
    for (uint32_t c = 0; c < coarse.class_count; ++c)
      cell[kCoarseCellFixedBytes + c] =
          byte(coarse.class_probabilities[i * coarse.class_count + c]);
  }
  g.set_data(std::move(data));
  return g;
}

foxglove::SceneUpdate ToSceneUpdate(const PlanView& plan, int64_t stamp_ns,
                                    const PlanStyle& style) {
  foxglove::SceneUpdate update;
  auto* e = update.add_entities();
  SetTimestamp(stamp_ns, e->mutable_timestamp());
  e->set_frame_id("map");
  e->set_id("plan/" + plan.request_id);
  auto* meta = e->add_metadata();
  meta->set_key("status");
  meta->set_value(plan.status);
  meta = e->add_metadata();
  meta->set_key("revision");
  meta->set_value(std::to_string(plan.revision));

  // The path at the height of the footholds where there are states (the grid is 2.5-D).
  double path_z = 0.0;
  size_t feet = 0;
  for (const auto& s : plan.states) {
    for (const auto& f : s.feet) {
      path_z += f.z();
      ++feet;
    }
  }
  if (feet > 0) path_z /= static_cast<double>(feet);
  if (plan.coarse_path.size() >= 2) {
    auto* line = e->add_lines();
    line->set_type(foxglove::LinePrimitive::LINE_STRIP);
    SetPose(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity(), line->mutable_pose());
    line->set_thickness(style.path_thickness);
    line->set_scale_invariant(false);
    SetColor(0.1, 0.4, 1.0, 1.0, line->mutable_color());
    for (const auto& p : plan.coarse_path) {
      auto* pt = line->add_points();
      pt->set_x(p.x());
      pt->set_y(p.y());
      pt->set_z(path_z + 0.01);
    }
  }
  for (const auto& s : plan.states) {
    const Eigen::Vector3d position(s.body[0], s.body[1], s.body[2]);
    const Eigen::Quaterniond q = FromRpy(s.body[3], s.body[4], s.body[5]);
    auto* cube = e->add_cubes();
    SetPose(position, q, cube->mutable_pose());
    cube->mutable_size()->set_x(style.body_length);
    cube->mutable_size()->set_y(style.body_width);
    cube->mutable_size()->set_z(style.body_height);
    SetColor(0.6, 0.6, 0.7, 0.25, cube->mutable_color());
    auto* arrow = e->add_arrows();
    SetPose(position, q, arrow->mutable_pose());
    arrow->set_shaft_length(0.6 * style.body_length);
    arrow->set_shaft_diameter(0.01);
    arrow->set_head_length(0.3 * style.body_length);
    arrow->set_head_diameter(0.03);
    SetColor(1.0, 1.0, 1.0, 0.9, arrow->mutable_color());
    for (int leg = 0; leg < 6; ++leg) {
      auto* sphere = e->add_spheres();
      SetPose(s.feet[leg], Eigen::Quaterniond::Identity(), sphere->mutable_pose());
      sphere->mutable_size()->set_x(style.foot_diameter);
      sphere->mutable_size()->set_y(style.foot_diameter);
      sphere->mutable_size()->set_z(style.foot_diameter);
      if (s.support[leg]) {
        SetColor(0.1, 0.8, 0.2, 1.0, sphere->mutable_color());
      } else {
        SetColor(1.0, 0.55, 0.0, 1.0, sphere->mutable_color());
      }
    }
  }
  auto* text = e->add_texts();
  Eigen::Vector3d at(0, 0, path_z + 0.3);
  if (!plan.coarse_path.empty()) at.head<2>() = plan.coarse_path.back();
  SetPose(at, Eigen::Quaterniond::Identity(), text->mutable_pose());
  text->set_billboard(true);
  text->set_font_size(14);
  text->set_scale_invariant(true);
  SetColor(1, 1, 1, 1, text->mutable_color());
  std::string label =
      "plan " + plan.request_id + " (rev " + std::to_string(plan.revision) + "): " + plan.status;
  if (plan.length_m > 0) {
    char len[32];
    std::snprintf(len, sizeof(len), ", %.2f m", plan.length_m);
    label += len;
  }
  if (!plan.message.empty() && plan.status != "ok") label += " - " + plan.message;
  text->set_text(label);
  return update;
}

foxglove::FrameTransform ToFrameTransform(const Eigen::Isometry3d& child_to_parent,
                                          int64_t stamp_ns, const std::string& parent_frame,
                                          const std::string& child_frame) {
  foxglove::FrameTransform t;
  SetTimestamp(stamp_ns, t.mutable_timestamp());
  t.set_parent_frame_id(parent_frame);
  t.set_child_frame_id(child_frame);
  const Eigen::Vector3d p = child_to_parent.translation();
  const Eigen::Quaterniond q(child_to_parent.rotation());
  t.mutable_translation()->set_x(p.x());
  t.mutable_translation()->set_y(p.y());
  t.mutable_translation()->set_z(p.z());
  t.mutable_rotation()->set_x(q.x());
  t.mutable_rotation()->set_y(q.y());
  t.mutable_rotation()->set_z(q.z());
  t.mutable_rotation()->set_w(q.w());
  return t;
}

foxglove::RawImage ToRawImage(uint32_t width, uint32_t height, const std::vector<uint8_t>& rgb,
                              double scale, int64_t stamp_ns, const std::string& frame_id) {
  if (width == 0 || height == 0 || rgb.size() != static_cast<size_t>(width) * height * 3) {
    throw std::invalid_argument("image " + std::to_string(width) + " x " + std::to_string(height) +
                                " has " + std::to_string(rgb.size()) + " RGB bytes, expected " +
                                std::to_string(static_cast<size_t>(width) * height * 3));
  }
  if (!(scale > 0.0) || scale > 1.0) {
    throw std::invalid_argument("image scale must be in (0, 1], not " + std::to_string(scale));
  }
  const cv::Mat in(static_cast<int>(height), static_cast<int>(width), CV_8UC3,
                   const_cast<uint8_t*>(rgb.data()));
  cv::Mat out;
  const int w = std::max(1, static_cast<int>(std::lround(width * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(height * scale)));
  if (w == static_cast<int>(width) && h == static_cast<int>(height)) {
    out = in;
  } else {
    cv::resize(in, out, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  }
  foxglove::RawImage img;
  SetTimestamp(stamp_ns, img.mutable_timestamp());
  img.set_frame_id(frame_id);
  img.set_width(static_cast<uint32_t>(out.cols));
  img.set_height(static_cast<uint32_t>(out.rows));
  img.set_encoding("rgb8");
  img.set_step(static_cast<uint32_t>(out.cols * 3));
  std::string data(static_cast<size_t>(out.cols) * out.rows * 3, '\0');
  for (int r = 0; r < out.rows; ++r) {
    std::memcpy(&data[static_cast<size_t>(r) * out.cols * 3], out.ptr(r),
                static_cast<size_t>(out.cols) * 3);
  }
  img.set_data(std::move(data));
  return img;
}

std::vector<foxglove::Log> HeartbeatLog::Update(const HeartbeatView& hb, int64_t stamp_ns) {
  std::vector<foxglove::Log> lines;
  auto make = [&](foxglove::Log::Level level, const std::string& text) {
    foxglove::Log log;
    SetTimestamp(stamp_ns, log.mutable_timestamp());
    log.set_level(level);
    log.set_name(hb.service);
    log.set_message(text);
    log.set_file(hb.host);
    log.set_line(hb.pid);
    lines.push_back(std::move(log));
  };
  auto it = seen_.find(hb.instance_id);
  const bool first = it == seen_.end();
  Seen& seen = seen_[hb.instance_id];
  const std::string who = hb.service + " (" + hb.host + ", pid " + std::to_string(hb.pid) + ")";
  if (first || seen.state != hb.state) {
    foxglove::Log::Level level = foxglove::Log::INFO;
    if (hb.state == "failed") level = foxglove::Log::ERROR;
    if (hb.state == "degraded") level = foxglove::Log::WARNING;
    make(level, first ? who + " is " + hb.state : who + ": " + seen.state + " -> " + hb.state);
  }
  if (!hb.last_error.empty() && hb.last_error != seen.last_error) {
    make(foxglove::Log::ERROR, who + ": " + hb.last_error);
  }
  seen.state = hb.state;
  seen.last_error = hb.last_error;
  return lines;
}

GoalPose ParseGoal(const std::string& encoding, const std::string& schema_name,
                   const std::string& payload) {
  GoalPose goal;
  double qx = 0, qy = 0, qz = 0, qw = 0;
  if (encoding == "protobuf") {
    if (schema_name != "foxglove.PoseInFrame") {
      throw std::invalid_argument("goal: protobuf schema must be foxglove.PoseInFrame, not '" +
                                  schema_name + "'");
    }
    foxglove::PoseInFrame pose;
    if (!pose.ParseFromString(payload))
      throw std::invalid_argument("goal: payload is not a foxglove.PoseInFrame");
    goal.frame_id = pose.frame_id();
    goal.x = pose.pose().position().x();
    goal.y = pose.pose().position().y();
    qx = pose.pose().orientation().x();
    qy = pose.pose().orientation().y();
    qz = pose.pose().orientation().z();
    qw = pose.pose().orientation().w();
  } else if (encoding == "json") {
    Json j;
    try {
      j = Json::parse(payload);
    } catch (const Json::exception& e) {
      throw std::invalid_argument(std::string("goal: malformed JSON: ") + e.what());
    }
    if (!j.is_object()) throw std::invalid_argument("goal: JSON payload must be an object");
    if (j.contains("frame_id") && j.at("frame_id").is_string()) {
      goal.frame_id = j.at("frame_id").get<std::string>();
    } else if (j.contains("header") && j.at("header").is_object() &&
               j.at("header").contains("frame_id") && j.at("header").at("frame_id").is_string()) {
      goal.frame_id = j.at("header").at("frame_id").get<std::string>();
    }
    goal.x = Number(j, "pose.position.x", {"pose", "position", "x"});
    goal.y = Number(j, "pose.position.y", {"pose", "position", "y"});
    if (j.at("pose").contains("orientation")) {
      qx = Number(j, "pose.orientation.x", {"pose", "orientation", "x"});
      qy = Number(j, "pose.orientation.y", {"pose", "orientation", "y"});
      qz = Number(j, "pose.orientation.z", {"pose", "orientation", "z"});
      qw = Number(j, "pose.orientation.w", {"pose", "orientation", "w"});
    }
  } else {
    throw std::invalid_argument("goal: encoding must be protobuf or json, not '" + encoding + "'");
  }
  if (!std::isfinite(goal.x) || !std::isfinite(goal.y) || !std::isfinite(qx) ||
      !std::isfinite(qy) || !std::isfinite(qz) || !std::isfinite(qw)) {
    throw std::invalid_argument(
        "goal: position and orientation must be finite (got NaN or infinity)");
  }
  if (!goal.frame_id.empty() && goal.frame_id != "map") {
    throw std::invalid_argument("goal: frame_id must be 'map' (or empty), not '" + goal.frame_id +
                                "'");
  }
  goal.yaw = YawOf(qx, qy, qz, qw);
  return goal;
}

}  // namespace foxglove_bridge
}  // namespace terrain
