#pragma once
// Where terrain-ingest gets frames: a dataset directory (TUM or NYU layout) or the simulator.
#include <memory>
#include <optional>
#include <string>

#include "common/dataset/dataset_options.pb.h"
#include "common/sim/sim_options.pb.h"
#include "terrain/dataset/frame.h"

namespace terrain {
namespace ingest {

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual size_t size() const = 0;
  virtual const map_types::CameraModel& camera() const = 0;
  // Frame `index`; a bad frame (unreadable file, size mismatch...) gives nullopt and `error`.
  virtual std::optional<dataset::Frame> Read(size_t index, std::string* error) const = 0;
  // "dataset:<dir>" or "sim:<scene>:<seed>".
  virtual std::string name() const = 0;
};

// Throws dataset::DatasetError (naming the file and line) when the index is unreadable.
std::unique_ptr<FrameSource> MakeDatasetSource(const std::string& directory,
                                               const dataset::DatasetOptions& options);
// Throws std::invalid_argument on bad simulator options.
std::unique_ptr<FrameSource> MakeSimSource(const sim::SimOptions& options);

}  // namespace ingest
}  // namespace terrain
