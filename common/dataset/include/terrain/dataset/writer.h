#pragma once
// Writes frames as a TUM RGB-D layout directory: rgb/<stamp>.png, depth/<stamp>.png (16-bit,
// the camera's depth_scale), labels/<stamp>.png (when frames carry labels), rgb.txt,
// depth.txt, groundtruth.txt (when frames carry poses) and camera.json. The output bytes
// depend only on the frames (no dates, no host names).
#include <fstream>
#include <string>

#include "terrain/dataset/frame.h"

namespace terrain {
namespace dataset {

class DatasetWriter {
 public:
  // Creates `directory` and its sub-folders; throws DatasetError if it cannot.
  DatasetWriter(std::string directory, map_types::CameraModel camera);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Appends one frame. Its size must match the camera's, its stamps must increase, and its
  // depth_scale must equal the camera's; throws DatasetError otherwise.
  void Write(const Frame& frame);
  // Flushes the index files (also done by the destructor).
  void Close();
  size_t frames_written() const { return count_; }
  const std::string& directory() const { return directory_; }

 private:
  std::string directory_;
  map_types::CameraModel camera_;
  std::ofstream rgb_txt_;
  std::ofstream depth_txt_;
  std::ofstream groundtruth_txt_;
  size_t count_ = 0;
  int64_t last_stamp_ns_ = -1;
  bool closed_ = false;
};

}  // namespace dataset
}  // namespace terrain
