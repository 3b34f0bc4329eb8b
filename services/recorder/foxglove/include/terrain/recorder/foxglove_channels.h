#pragma once
// The Foxglove channels of a recording (record --foxglove, convert): the recorded CDR samples
// converted with the bridge library's conversions (terrain/foxglove_bridge/conversions.h) into
// Foxglove's well-known protobuf schemas, so that a file opens in Foxglove's 3-D, image and log
// panels. Schema encoding "protobuf" (the type's FileDescriptorSet, as the bridge advertises it,
// not base64), message encoding "protobuf"; metadata kDerivedKey "foxglove" and
// kDerivedFromKey the recorded topic, so replay leaves them out.
//
//   /grid    foxglove.Grid            one per terrain/grid_tiles sample (the bridge's layout)
//   /grid_coarse foxglove.Grid        the whole map at the coarse resolution (the bridge's
//                                     /grid_coarse layout), after a tile changed it, at most once
//                                     per coarse_period_s of recorded time, and once more at the
//                                     end if tiles changed since (Finish)
//   /plan    foxglove.SceneUpdate     one per terrain/plan_result sample, entity plan/<id>
//   /tf      foxglove.FrameTransform  map -> camera per TRACKING terrain/camera_pose sample
//   /camera  foxglove.RawImage rgb8   terrain/frames downscaled, at most camera_rate_hz of
//                                     recorded (log) time; off by default (file size)
//   /log     foxglove.Log             terrain/heartbeat state changes and errors
//
// Each derived message has the log and publish time of its source sample; the message's own
// timestamp is the sample's header stamp.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "terrain/foxglove_bridge/conversions.h"
#include "terrain/recorder/recording.h"

namespace terrain {
namespace recorder {

struct FoxgloveChannelOptions {
  bool grid = true;
  bool grid_coarse = true;
  double coarse_period_s = 1.0;  // [s] of recorded time between /grid_coarse messages, >= 0
  int coarse_factor = 6;         // [fine cells] per coarse cell side, [1, 64]
  bool plan = true;
  bool tf = true;
  bool log = true;
  double camera_rate_hz = 0;   // [Hz] of recorded time, 0 = no /camera
  double camera_scale = 0.25;  // (0, 1]
};

class FoxgloveChannels : public MessageDeriver {
 public:
  // Throws std::invalid_argument for a negative camera rate or a scale outside (0, 1].
  explicit FoxgloveChannels(const FoxgloveChannelOptions& options);

  const std::vector<ChannelSpec>& Channels() const override { return channels_; }
  void Derive(const std::string& topic, uint64_t log_time, uint64_t publish_time,
              const uint8_t* data, size_t size, std::vector<DerivedMessage>* out) override;
  uint64_t errors() const override { return errors_; }
  void Finish(std::vector<DerivedMessage>* out) override;

 private:
  size_t Add(const std::string& topic, const std::string& schema_name,
             const std::string& descriptor_set, const std::string& from);
  void Fail(const std::string& topic, const std::string& what);
  // Appends the whole map's coarse grid (if anything is known) at these times.
  void EmitCoarse(uint64_t log_time, uint64_t publish_time, std::vector<DerivedMessage>* out);

  FoxgloveChannelOptions options_;
  std::vector<ChannelSpec> channels_;
  std::map<std::string, size_t> by_source_;  // recorded topic -> derived channel index
  // /grid_coarse (derived from terrain/grid_tiles as /grid is, so not in by_source_).
  std::optional<size_t> coarse_channel_;
  foxglove_bridge::CoarseMap coarse_map_;
  bool coarse_dirty_ = false;      // tiles changed the map since the last /grid_coarse
  bool have_coarse_ = false;       // a /grid_coarse was written
  uint64_t last_coarse_time_ = 0;  // [ns] log time of the last /grid_coarse
  uint64_t last_tile_log_time_ = 0, last_tile_publish_time_ = 0;  // [ns]
  int64_t last_tile_stamp_ = 0;  // [ns] header stamp of the latest tile
  foxglove_bridge::HeartbeatLog heartbeat_log_;
  bool have_image_ = false;
  uint64_t last_image_time_ = 0;  // [ns] log time of the last /camera image
  uint64_t errors_ = 0;
  std::map<std::string, uint64_t> errors_by_topic_;
};

}  // namespace recorder
}  // namespace terrain
