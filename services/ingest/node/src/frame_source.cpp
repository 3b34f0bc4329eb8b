#include "terrain/ingest/frame_source.h"

#include "terrain/dataset/reader.h"
#include "terrain/sim/simulator.h"

namespace terrain {
namespace ingest {
namespace {

class DatasetSource : public FrameSource {
 public:
  DatasetSource(const std::string& directory, const dataset::DatasetOptions& options)
      : reader_(directory, options) {}
  size_t size() const override { return reader_.size(); }
  const map_types::CameraModel& camera() const override { return reader_.camera(); }
  std::optional<dataset::Frame> Read(size_t index, std::string* error) const override {
    try {
      return reader_.Read(index);
    } catch (const dataset::DatasetError& e) {
      if (error != nullptr) *error = e.what();
      return std::nullopt;
    }
  }
  std::string name() const override { return "dataset:" + reader_.directory(); }

 private:
  dataset::DatasetReader reader_;
};

class SimSource : public FrameSource {
 public:
  explicit SimSource(const sim::SimOptions& options) : sim_(options) {}
  size_t size() const override { return sim_.size(); }
  const map_types::CameraModel& camera() const override { return sim_.camera(); }
  std::optional<dataset::Frame> Read(size_t index, std::string* error) const override {
    try {
      return sim_.RenderFrame(index);
    } catch (const std::exception& e) {
      if (error != nullptr) *error = e.what();
      return std::nullopt;
    }
  }
  std::string name() const override {
    return "sim:" + sim_.options().world().scene() + ":" + std::to_string(sim_.options().world().seed());
  }

 private:
  sim::Simulator sim_;
};

}  // namespace

std::unique_ptr<FrameSource> MakeDatasetSource(const std::string& directory,
                                               const dataset::DatasetOptions& options) {
  return std::make_unique<DatasetSource>(directory, options);
}

std::unique_ptr<FrameSource> MakeSimSource(const sim::SimOptions& options) {
  return std::make_unique<SimSource>(options);
}

}  // namespace ingest
}  // namespace terrain
