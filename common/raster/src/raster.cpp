#include "terrain/raster/raster.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace terrain {
namespace raster {
namespace fs = std::filesystem;

void RasterGrid::Resize(int w, int h) {
  if (w <= 0 || h <= 0) {
    throw std::invalid_argument("raster size must be positive, got " + std::to_string(w) + "x" +
                                std::to_string(h));
  }
  width = w;
  height = h;
  heights.assign(static_cast<size_t>(w) * h, std::numeric_limits<float>::quiet_NaN());
  class_ids.assign(static_cast<size_t>(w) * h, 255);
}

Cell RasterGrid::CellAt(double x, double y) const {
  Cell c;
  c.col = static_cast<int>(std::floor((x - origin_x) / resolution));
  const int row_from_bottom = static_cast<int>(std::floor((y - origin_y) / resolution));
  c.row = height - 1 - row_from_bottom;
  return c;
}

namespace {

nlohmann::json PoseJson(const Pose2D& p) { return nlohmann::json::array({p.x, p.y, p.yaw}); }

Pose2D PoseFromJson(const nlohmann::json& j, const std::string& file, const char* key) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() ||
      !j[2].is_number()) {
    throw RasterError(file + ": '" + key + "' must be [x, y, yaw] numbers");
  }
  return Pose2D{j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

template <typename T>
T Required(const nlohmann::json& j, const std::string& file, const char* key) {
  if (!j.contains(key)) throw RasterError(file + ": missing field '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw RasterError(file + ": field '" + key + "' has the wrong type (" + e.what() + ")");
  }
}

}  // namespace

void WriteRaster(const std::string& dir, const RasterGrid& grid) {
  const size_t n = static_cast<size_t>(grid.width) * grid.height;
  if (grid.width <= 0 || grid.height <= 0 || grid.heights.size() != n || grid.class_ids.size() != n) {
    throw RasterError(dir + ": raster of " + std::to_string(grid.width) + "x" +
                      std::to_string(grid.height) + " cells has " +
                      std::to_string(grid.heights.size()) + " heights and " +
                      std::to_string(grid.class_ids.size()) + " class ids");
  }
  if (!(grid.resolution > 0.0)) throw RasterError(dir + ": resolution must be positive");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw RasterError(dir + ": cannot create directory: " + ec.message());

  const cv::Mat heights(grid.height, grid.width, CV_32FC1, const_cast<float*>(grid.heights.data()));
  const cv::Mat classes(grid.height, grid.width, CV_8UC1, const_cast<uint8_t*>(grid.class_ids.data()));
  const std::string height_path = (fs::path(dir) / "height.tiff").string();
  const std::string classes_path = (fs::path(dir) / "classes.png").string();
  const std::string json_path = (fs::path(dir) / "grid.json").string();
  try {
    if (!cv::imwrite(height_path, heights)) throw RasterError(height_path + ": cannot write");
    if (!cv::imwrite(classes_path, classes)) throw RasterError(classes_path + ": cannot write");
  } catch (const cv::Exception& e) {
    throw RasterError(dir + ": cannot write raster images: " + e.what());
  }
  nlohmann::json j;
  j["origin_x"] = grid.origin_x;
  j["origin_y"] = grid.origin_y;
  j["resolution"] = grid.resolution;
  j["width"] = grid.width;
  j["height"] = grid.height;
  j["classes"] = grid.classes;
  if (grid.start) j["start"] = PoseJson(*grid.start);
  if (grid.goal) j["goal"] = PoseJson(*grid.goal);
  std::ofstream out(json_path);
  out << j.dump(2) << "\n";
  if (!out) throw RasterError(json_path + ": cannot write");
}

RasterGrid ReadRaster(const std::string& dir) {
  const std::string height_path = (fs::path(dir) / "height.tiff").string();
  const std::string classes_path = (fs::path(dir) / "classes.png").string();
  const std::string json_path = (fs::path(dir) / "grid.json").string();

  std::ifstream in(json_path);
  if (!in) throw RasterError(json_path + ": cannot open");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw RasterError(json_path + ": invalid JSON: " + e.what());
  }
  RasterGrid grid;
  grid.origin_x = Required<double>(j, json_path, "origin_x");
  grid.origin_y = Required<double>(j, json_path, "origin_y");
  grid.resolution = Required<double>(j, json_path, "resolution");
  const int width = Required<int>(j, json_path, "width");
  const int height = Required<int>(j, json_path, "height");
  grid.classes = Required<std::vector<std::string>>(j, json_path, "classes");
  if (!(grid.resolution > 0.0)) throw RasterError(json_path + ": 'resolution' must be positive");
  if (width <= 0 || height <= 0) throw RasterError(json_path + ": 'width' and 'height' must be positive");
  if (j.contains("start")) grid.start = PoseFromJson(j["start"], json_path, "start");
  if (j.contains("goal")) grid.goal = PoseFromJson(j["goal"], json_path, "goal");
  grid.Resize(width, height);

  cv::Mat h = cv::imread(height_path, cv::IMREAD_UNCHANGED);
  if (h.empty()) throw RasterError(height_path + ": missing or unreadable image");
  if (h.type() != CV_32FC1) {
    throw RasterError(height_path + ": expected a 32-bit float single-channel image");
  }
  if (h.cols != width || h.rows != height) {
    throw RasterError(height_path + ": size " + std::to_string(h.cols) + "x" +
                      std::to_string(h.rows) + " differs from grid.json " +
                      std::to_string(width) + "x" + std::to_string(height));
  }
  cv::Mat c = cv::imread(classes_path, cv::IMREAD_UNCHANGED);
  if (c.empty()) throw RasterError(classes_path + ": missing or unreadable image");
  if (c.type() != CV_8UC1) throw RasterError(classes_path + ": expected an 8-bit single-channel image");
  if (c.cols != width || c.rows != height) {
    throw RasterError(classes_path + ": size " + std::to_string(c.cols) + "x" +
                      std::to_string(c.rows) + " differs from grid.json " +
                      std::to_string(width) + "x" + std::to_string(height));
  }
  for (int r = 0; r < height; ++r) {
    const float* hp = h.ptr<float>(r);
    const uint8_t* cp = c.ptr<uint8_t>(r);
    std::copy(hp, hp + width, grid.heights.begin() + static_cast<size_t>(r) * width);
    std::copy(cp, cp + width, grid.class_ids.begin() + static_cast<size_t>(r) * width);
  }
  return grid;
}

}  // namespace raster
}  // namespace terrain
