#include "terrain/dataset/writer.h"

#include <cstdio>
#include <filesystem>

#include "terrain/dataset/image_io.h"
#include "terrain/dataset/reader.h"

namespace terrain {
namespace dataset {
namespace fs = std::filesystem;
namespace {

void OpenIndex(std::ofstream* out, const std::string& path, const char* title) {
  out->open(path, std::ios::trunc);
  if (!*out) throw DatasetError(path + ": cannot write");
  *out << "# " << title << "\n# timestamp filename\n";
}

}  // namespace

DatasetWriter::DatasetWriter(std::string directory, map_types::CameraModel camera)
    : directory_(std::move(directory)), camera_(camera) {
  try {
    camera_.Validate();
  } catch (const std::invalid_argument& e) {
    throw DatasetError(directory_ + ": " + e.what());
  }
  if (camera_.max_depth * camera_.depth_scale > 65535.0) {
    throw DatasetError(directory_ + ": max_depth " + std::to_string(camera_.max_depth) +
                       " m does not fit 16-bit depth at depth_scale " + std::to_string(camera_.depth_scale));
  }
  std::error_code ec;
  for (const char* sub : {"rgb", "depth"}) {
    fs::create_directories(fs::path(directory_) / sub, ec);
    if (ec) throw DatasetError((fs::path(directory_) / sub).string() + ": cannot create: " + ec.message());
  }
  OpenIndex(&rgb_txt_, (fs::path(directory_) / "rgb.txt").string(), "color images");
  OpenIndex(&depth_txt_, (fs::path(directory_) / "depth.txt").string(), "depth maps");
  WriteCameraJson((fs::path(directory_) / "camera.json").string(), camera_);
}

DatasetWriter::~DatasetWriter() {
  try {
    Close();
  } catch (...) {
    // Destructors must not throw; Close() reports errors to callers that call it.
  }
}

void DatasetWriter::Write(const Frame& f) {
  if (closed_) throw DatasetError(directory_ + ": writer is closed");
  if (f.width != camera_.width || f.height != camera_.height) {
    throw DatasetError(directory_ + ": frame is " + std::to_string(f.width) + "x" +
                       std::to_string(f.height) + " but the camera is " +
                       std::to_string(camera_.width) + "x" + std::to_string(camera_.height));
  }
  if (f.depth_scale != camera_.depth_scale) {
    throw DatasetError(directory_ + ": frame depth_scale " + std::to_string(f.depth_scale) +
                       " differs from the camera's " + std::to_string(camera_.depth_scale));
  }
  if (f.stamp_ns <= last_stamp_ns_) {
    throw DatasetError(directory_ + ": frame stamp " + FormatStamp(f.stamp_ns) +
                       " does not increase (previous " + FormatStamp(last_stamp_ns_) + ")");
  }
  const std::string stamp = FormatStamp(f.stamp_ns);
  const std::string rgb_rel = "rgb/" + stamp + ".png";
  const std::string depth_rel = "depth/" + stamp + ".png";
  WriteDepth((fs::path(directory_) / depth_rel).string(), DepthImage{f.width, f.height, f.depth},
             DatasetOptions::PNG16);
  WriteRgb((fs::path(directory_) / rgb_rel).string(), RgbImage{f.width, f.height, f.rgb});
  if (!f.labels.empty()) {
    std::error_code ec;
    fs::create_directories(fs::path(directory_) / "labels", ec);
    WriteLabels((fs::path(directory_) / "labels" / (stamp + ".png")).string(),
                LabelImage{f.width, f.height, f.labels});
  }
  rgb_txt_ << stamp << " " << rgb_rel << "\n";
  depth_txt_ << stamp << " " << depth_rel << "\n";
  if (f.camera_to_world) {
    if (!groundtruth_txt_.is_open()) {
      const std::string path = (fs::path(directory_) / "groundtruth.txt").string();
      groundtruth_txt_.open(path, std::ios::trunc);
      if (!groundtruth_txt_) throw DatasetError(path + ": cannot write");
      groundtruth_txt_ << "# ground truth trajectory (camera optical frame to world)\n"
                          "# timestamp tx ty tz qx qy qz qw\n";
    }
    const Eigen::Vector3d t = f.camera_to_world->translation();
    const Eigen::Quaterniond q(f.camera_to_world->linear());
    char buf[256];
    std::snprintf(buf, sizeof(buf), "%s %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", stamp.c_str(), t.x(),
                  t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    groundtruth_txt_ << buf;
  }
  last_stamp_ns_ = f.stamp_ns;
  ++count_;
}

void DatasetWriter::Close() {
  if (closed_) return;
  closed_ = true;
  rgb_txt_.close();
  depth_txt_.close();
  if (groundtruth_txt_.is_open()) groundtruth_txt_.close();
  if (rgb_txt_.fail() || depth_txt_.fail() || groundtruth_txt_.fail()) {
    throw DatasetError(directory_ + ": failed to write the index files");
  }
}

}  // namespace dataset
}  // namespace terrain
