#pragma once
// Reads an RGB-D dataset directory frame by frame.
//
//   TUM layout: rgb.txt and depth.txt ("timestamp path" lines, '#' comments), associated by
//   nearest timestamp within max_association_dt_s; groundtruth.txt ("timestamp tx ty tz qx qy
//   qz qw", camera-to-world) interpolated at the depth timestamp; labels/<depth name>.png;
//   camera.json (fx, fy, cx, cy, width, height, depth_scale, min_depth, max_depth).
//   NYU layout: color/N.png, depth/N.pgm (big-endian, millimetres), pose.txt one line per
//   frame, timestamps from frame_rate_hz.
//
// The constructor reads the index (throws DatasetError for malformed, unsorted or duplicate
// entries, naming file and line). Read(i) loads one frame and throws DatasetError for a
// missing/unreadable image, wrong bit depth or a depth/colour size mismatch; Next() skips
// such frames, counts them and keeps their messages.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "common/dataset/dataset_options.pb.h"
#include "terrain/dataset/frame.h"

namespace terrain {
namespace dataset {

struct FrameEntry {
  int64_t stamp_ns = 0;     // depth timestamp [ns]
  std::string rgb_path;     // absolute or relative to the working directory
  std::string depth_path;
  std::string labels_path;  // empty when none
  std::optional<Eigen::Isometry3d> camera_to_world;
};

// The camera of a dataset: camera.json when present and allowed, else the options.
map_types::CameraModel CameraFromOptions(const CameraOptions& options);
// Reads and validates camera.json; throws DatasetError naming the file and field.
map_types::CameraModel ReadCameraJson(const std::string& path);
void WriteCameraJson(const std::string& path, const map_types::CameraModel& camera);

class DatasetReader {
 public:
  DatasetReader(std::string directory, DatasetOptions options);

  const std::string& directory() const { return directory_; }
  const map_types::CameraModel& camera() const { return camera_; }
  size_t size() const { return entries_.size(); }
  const std::vector<FrameEntry>& entries() const { return entries_; }
  // rgb images without a depth image within the association window (TUM layout).
  size_t unassociated() const { return unassociated_; }

  // Loads frame i; throws DatasetError naming the file on bad input, std::out_of_range on i.
  Frame Read(size_t index) const;

  // Sequential reading that survives bad frames: returns the next good frame, or nullopt at
  // the end. Bad frames are skipped, counted and their messages kept (and logged as warnings).
  std::optional<Frame> Next();
  size_t position() const { return next_; }
  void Rewind() { next_ = 0; }
  size_t skipped() const { return skipped_; }
  const std::vector<std::string>& errors() const { return errors_; }

 private:
  void IndexTum();
  void IndexNyu();

  std::string directory_;
  DatasetOptions options_;
  map_types::CameraModel camera_;
  std::vector<FrameEntry> entries_;
  size_t unassociated_ = 0;
  size_t next_ = 0;
  size_t skipped_ = 0;
  std::vector<std::string> errors_;
};

}  // namespace dataset
}  // namespace terrain
