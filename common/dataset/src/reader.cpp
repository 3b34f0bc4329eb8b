#include "terrain/dataset/reader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "terrain/core/logging.h"
#include "terrain/dataset/image_io.h"

namespace terrain {
namespace dataset {
namespace fs = std::filesystem;
namespace {

struct StampedPath {
  int64_t stamp_ns;
  std::string path;
  int line;
};

struct StampedPose {
  int64_t stamp_ns;
  Eigen::Vector3d t;
  Eigen::Quaterniond q;
};

std::vector<std::string> Tokens(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  std::string tok;
  while (in >> tok) out.push_back(tok);
  return out;
}

bool SkipLine(const std::string& line) {
  const auto first = line.find_first_not_of(" \t\r");
  return first == std::string::npos || line[first] == '#';
}

std::string Where(const std::string& file, int line) { return file + ":" + std::to_string(line); }

int64_t StampAt(const std::string& token, const std::string& file, int line) {
  try {
    return ParseStampNs(token);
  } catch (const std::invalid_argument& e) {
    throw DatasetError(Where(file, line) + ": " + e.what());
  }
}

double NumberAt(const std::string& token, const std::string& file, int line) {
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(token, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != token.size() || !std::isfinite(v)) {
    throw DatasetError(Where(file, line) + ": malformed number '" + token + "'");
  }
  return v;
}

void CheckIncreasing(int64_t previous, int64_t stamp, const std::string& file, int line) {
  if (stamp == previous) {
    throw DatasetError(Where(file, line) + ": duplicate timestamp " + FormatStamp(stamp));
  }
  if (stamp < previous) {
    throw DatasetError(Where(file, line) + ": unsorted timestamps (" + FormatStamp(stamp) +
                       " after " + FormatStamp(previous) + ")");
  }
}

std::string Resolve(const std::string& dir, const std::string& rel) {
  const fs::path p(rel);
  return p.is_absolute() ? rel : (fs::path(dir) / p).string();
}

std::vector<StampedPath> ReadIndex(const std::string& dir, const std::string& name) {
  const std::string file = (fs::path(dir) / name).string();
  std::ifstream in(file);
  if (!in) throw DatasetError(file + ": missing or unreadable index file");
  std::vector<StampedPath> out;
  std::string line;
  int number = 0;
  int64_t previous = -1;
  while (std::getline(in, line)) {
    ++number;
    if (SkipLine(line)) continue;
    const auto tok = Tokens(line);
    if (tok.size() != 2) {
      throw DatasetError(Where(file, number) + ": malformed line (expected 'timestamp path', got " +
                         std::to_string(tok.size()) + " fields)");
    }
    const int64_t stamp = StampAt(tok[0], file, number);
    CheckIncreasing(previous, stamp, file, number);
    previous = stamp;
    out.push_back({stamp, Resolve(dir, tok[1]), number});
  }
  return out;
}

Eigen::Quaterniond QuaternionAt(double qx, double qy, double qz, double qw, const std::string& file,
                                int line) {
  Eigen::Quaterniond q(qw, qx, qy, qz);
  const double n = q.norm();
  if (!(n > 1e-6)) throw DatasetError(Where(file, line) + ": zero quaternion");
  if (std::abs(n - 1.0) > 0.01) {
    throw DatasetError(Where(file, line) + ": quaternion norm " + std::to_string(n) +
                       " is not 1 (expected qx qy qz qw)");
  }
  q.normalize();
  return q;
}

// "tx ty tz qx qy qz qw" fields starting at tok[first].
StampedPose PoseFromTokens(const std::vector<std::string>& tok, size_t first, const std::string& file,
                           int line) {
  double v[7];
  for (int i = 0; i < 7; ++i) v[i] = NumberAt(tok[first + i], file, line);
  StampedPose p;
  p.stamp_ns = 0;
  p.t = Eigen::Vector3d(v[0], v[1], v[2]);
  p.q = QuaternionAt(v[3], v[4], v[5], v[6], file, line);
  return p;
}

Eigen::Isometry3d ToIsometry(const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = q.toRotationMatrix();
  iso.translation() = t;
  return iso;
}

std::optional<Eigen::Isometry3d> Interpolate(const std::vector<StampedPose>& poses, int64_t stamp,
                                             int64_t max_gap_ns) {
  if (poses.empty()) return std::nullopt;
  auto it = std::lower_bound(poses.begin(), poses.end(), stamp,
                             [](const StampedPose& p, int64_t s) { return p.stamp_ns < s; });
  if (it != poses.end() && it->stamp_ns == stamp) return ToIsometry(it->t, it->q);
  if (it == poses.begin() || it == poses.end()) {
    const auto& nearest = it == poses.end() ? poses.back() : poses.front();
    if (std::llabs(nearest.stamp_ns - stamp) * 2 <= max_gap_ns) return ToIsometry(nearest.t, nearest.q);
    return std::nullopt;
  }
  const auto& b = *it;
  const auto& a = *(it - 1);
  if (b.stamp_ns - a.stamp_ns > max_gap_ns) return std::nullopt;
  const double s = static_cast<double>(stamp - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
  return ToIsometry(a.t + s * (b.t - a.t), a.q.slerp(s, b.q));
}

}  // namespace

map_types::CameraModel CameraFromOptions(const CameraOptions& o) {
  map_types::CameraModel k;
  k.fx = o.fx();
  k.fy = o.fy();
  k.cx = o.cx();
  k.cy = o.cy();
  k.width = o.width();
  k.height = o.height();
  k.depth_scale = o.depth_scale();
  k.min_depth = o.min_depth();
  k.max_depth = o.max_depth();
  return k;
}

map_types::CameraModel ReadCameraJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DatasetError(path + ": cannot open");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw DatasetError(path + ": invalid JSON: " + e.what());
  }
  if (!j.is_object()) throw DatasetError(path + ": expected a JSON object");
  map_types::CameraModel k;
  auto number = [&](const char* key, double* out, bool required) {
    if (!j.contains(key)) {
      if (required) throw DatasetError(path + ": missing field '" + key + "'");
      return;
    }
    if (!j[key].is_number()) throw DatasetError(path + ": field '" + key + "' must be a number");
    *out = j[key].get<double>();
  };
  double w = 0, h = 0;
  number("fx", &k.fx, true);
  number("fy", &k.fy, true);
  number("cx", &k.cx, true);
  number("cy", &k.cy, true);
  number("width", &w, true);
  number("height", &h, true);
  number("depth_scale", &k.depth_scale, false);
  number("min_depth", &k.min_depth, false);
  number("max_depth", &k.max_depth, false);
  if (w != std::floor(w) || h != std::floor(h)) throw DatasetError(path + ": width/height must be integers");
  k.width = static_cast<int>(w);
  k.height = static_cast<int>(h);
  try {
    k.Validate();
  } catch (const std::invalid_argument& e) {
    throw DatasetError(path + ": " + e.what());
  }
  return k;
}

void WriteCameraJson(const std::string& path, const map_types::CameraModel& k) {
  nlohmann::ordered_json j;
  j["fx"] = k.fx;
  j["fy"] = k.fy;
  j["cx"] = k.cx;
  j["cy"] = k.cy;
  j["width"] = k.width;
  j["height"] = k.height;
  j["depth_scale"] = k.depth_scale;
  j["min_depth"] = k.min_depth;
  j["max_depth"] = k.max_depth;
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (!out) throw DatasetError(path + ": cannot write");
}

DatasetReader::DatasetReader(std::string directory, DatasetOptions options)
    : directory_(std::move(directory)), options_(std::move(options)) {
  std::error_code ec;
  if (!fs::is_directory(directory_, ec)) throw DatasetError(directory_ + ": not a directory");
  camera_ = CameraFromOptions(options_.camera());
  if (options_.layout() == DatasetOptions::NYU && !options_.camera().has_depth_scale()) {
    camera_.depth_scale = 1000.0;  // millimetres
  }
  const std::string json = (fs::path(directory_) / "camera.json").string();
  if (options_.use_camera_json() && fs::exists(json, ec)) camera_ = ReadCameraJson(json);
  try {
    camera_.Validate();
  } catch (const std::invalid_argument& e) {
    throw DatasetError(directory_ + ": " + e.what());
  }
  if (options_.layout() == DatasetOptions::NYU) {
    IndexNyu();
  } else {
    IndexTum();
  }
}

void DatasetReader::IndexTum() {
  const auto rgb = ReadIndex(directory_, "rgb.txt");
  const auto depth = ReadIndex(directory_, "depth.txt");
  std::vector<StampedPose> poses;
  const std::string gt_file = (fs::path(directory_) / "groundtruth.txt").string();
  std::error_code ec;
  if (options_.read_poses() && fs::exists(gt_file, ec)) {
    std::ifstream in(gt_file);
    if (!in) throw DatasetError(gt_file + ": unreadable");
    std::string line;
    int number = 0;
    int64_t previous = -1;
    while (std::getline(in, line)) {
      ++number;
      if (SkipLine(line)) continue;
      const auto tok = Tokens(line);
      if (tok.size() != 8) {
        throw DatasetError(Where(gt_file, number) +
                           ": malformed line (expected 'timestamp tx ty tz qx qy qz qw', got " +
                           std::to_string(tok.size()) + " fields)");
      }
      const int64_t stamp = StampAt(tok[0], gt_file, number);
      CheckIncreasing(previous, stamp, gt_file, number);
      previous = stamp;
      StampedPose p = PoseFromTokens(tok, 1, gt_file, number);
      p.stamp_ns = stamp;
      poses.push_back(p);
    }
  }
  const int64_t max_dt = static_cast<int64_t>(std::llround(options_.max_association_dt_s() * 1e9));
  const int64_t max_gap = static_cast<int64_t>(std::llround(options_.max_pose_gap_s() * 1e9));
  std::vector<bool> used(rgb.size(), false);
  for (const auto& d : depth) {
    auto it = std::lower_bound(rgb.begin(), rgb.end(), d.stamp_ns,
                               [](const StampedPath& p, int64_t s) { return p.stamp_ns < s; });
    size_t best = rgb.size();
    int64_t best_dt = max_dt + 1;
    for (auto c : {it, it == rgb.begin() ? rgb.end() : it - 1}) {
      if (c == rgb.end()) continue;
      const int64_t dt = std::llabs(c->stamp_ns - d.stamp_ns);
      if (dt < best_dt) {
        best_dt = dt;
        best = static_cast<size_t>(c - rgb.begin());
      }
    }
    if (best == rgb.size() || used[best]) {
      ++unassociated_;
      continue;
    }
    used[best] = true;
    FrameEntry e;
    e.stamp_ns = d.stamp_ns;
    e.rgb_path = rgb[best].path;
    e.depth_path = d.path;
    if (options_.read_labels()) {
      const fs::path label = fs::path(directory_) / "labels" /
                             (fs::path(d.path).stem().string() + ".png");
      if (fs::exists(label, ec)) e.labels_path = label.string();
    }
    e.camera_to_world = Interpolate(poses, d.stamp_ns, max_gap);
    entries_.push_back(std::move(e));
  }
  if (unassociated_ > 0) {
    log::Warn("dataset") << directory_ << ": " << unassociated_
                         << " depth image(s) without a colour image within "
                         << options_.max_association_dt_s() << " s";
  }
}

void DatasetReader::IndexNyu() {
  std::error_code ec;
  const double period_ns = 1e9 / options_.frame_rate_hz();
  for (int n = 1;; ++n) {
    const fs::path rgb = fs::path(directory_) / "color" / (std::to_string(n) + ".png");
    const fs::path depth = fs::path(directory_) / "depth" / (std::to_string(n) + ".pgm");
    if (!fs::exists(rgb, ec) && !fs::exists(depth, ec)) break;
    FrameEntry e;
    e.stamp_ns = static_cast<int64_t>(std::llround((n - 1) * period_ns));
    e.rgb_path = rgb.string();
    e.depth_path = depth.string();
    if (options_.read_labels()) {
      const fs::path label = fs::path(directory_) / "labels" / (std::to_string(n) + ".png");
      if (fs::exists(label, ec)) e.labels_path = label.string();
    }
    entries_.push_back(std::move(e));
  }
  if (entries_.empty()) {
    throw DatasetError(directory_ + ": no frames (expected color/1.png and depth/1.pgm)");
  }
  const std::string pose_file = (fs::path(directory_) / "pose.txt").string();
  if (!options_.read_poses() || !fs::exists(pose_file, ec)) return;
  std::ifstream in(pose_file);
  if (!in) throw DatasetError(pose_file + ": unreadable");
  std::string line;
  int number = 0;
  size_t frame = 0;
  while (std::getline(in, line)) {
    ++number;
    if (SkipLine(line)) continue;
    const auto tok = Tokens(line);
    if (tok.size() != 7) {
      throw DatasetError(Where(pose_file, number) +
                         ": malformed line (expected 'tx ty tz qx qy qz qw', got " +
                         std::to_string(tok.size()) + " fields)");
    }
    if (frame >= entries_.size()) {
      throw DatasetError(Where(pose_file, number) + ": more poses than the " +
                         std::to_string(entries_.size()) + " frames");
    }
    const StampedPose p = PoseFromTokens(tok, 0, pose_file, number);
    entries_[frame++].camera_to_world = ToIsometry(p.t, p.q);
  }
  if (frame != entries_.size()) {
    throw DatasetError(pose_file + ": " + std::to_string(frame) + " poses for " +
                       std::to_string(entries_.size()) + " frames");
  }
}

Frame DatasetReader::Read(size_t index) const {
  if (index >= entries_.size()) {
    throw std::out_of_range("frame " + std::to_string(index) + " of " + std::to_string(entries_.size()));
  }
  const FrameEntry& e = entries_[index];
  DepthImage depth = ReadDepth(e.depth_path, options_.depth_encoding());
  RgbImage rgb = ReadRgb(e.rgb_path);
  if (depth.width != rgb.width || depth.height != rgb.height) {
    throw DatasetError(e.depth_path + ": depth is " + std::to_string(depth.width) + "x" +
                       std::to_string(depth.height) + " but colour " + e.rgb_path + " is " +
                       std::to_string(rgb.width) + "x" + std::to_string(rgb.height));
  }
  if (depth.width != camera_.width || depth.height != camera_.height) {
    throw DatasetError(e.depth_path + ": image is " + std::to_string(depth.width) + "x" +
                       std::to_string(depth.height) + " but the camera is " +
                       std::to_string(camera_.width) + "x" + std::to_string(camera_.height));
  }
  Frame f;
  f.stamp_ns = e.stamp_ns;
  f.width = depth.width;
  f.height = depth.height;
  f.depth = std::move(depth.data);
  f.depth_scale = camera_.depth_scale;
  f.rgb = std::move(rgb.data);
  f.camera_to_world = e.camera_to_world;
  f.rgb_path = e.rgb_path;
  f.depth_path = e.depth_path;
  if (!e.labels_path.empty()) {
    LabelImage labels = ReadLabels(e.labels_path);
    if (labels.width != f.width || labels.height != f.height) {
      throw DatasetError(e.labels_path + ": labels are " + std::to_string(labels.width) + "x" +
                         std::to_string(labels.height) + " but depth is " +
                         std::to_string(f.width) + "x" + std::to_string(f.height));
    }
    f.labels = std::move(labels.data);
  }
  return f;
}

std::optional<Frame> DatasetReader::Next() {
  while (next_ < entries_.size()) {
    const size_t i = next_++;
    try {
      return Read(i);
    } catch (const DatasetError& e) {
      ++skipped_;
      errors_.push_back(e.what());
      log::Warn("dataset") << "skipping frame " << i << ": " << e.what();
    }
  }
  return std::nullopt;
}

}  // namespace dataset
}  // namespace terrain
