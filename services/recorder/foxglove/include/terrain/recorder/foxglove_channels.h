#pragma once
// The Foxglove channels of a recording (record --foxglove, convert): the recorded CDR samples
// converted with the bridge library's conversions (terrain/foxglove_bridge/conversions.h) into
// Foxglove's well-known protobuf schemas, so that a file opens in Foxglove's 3-D, image and log
// panels. Schema encoding "protobuf" (the type's FileDescriptorSet, as the bridge advertises it,
// not base64), message encoding "protobuf"; metadata kDerivedKey "foxglove" and
// kDerivedFromKey the recorded topic, so replay leaves them out.
//
//   /grid    foxglove.Grid            one per terrain/grid_tiles sample (the bridge's layout)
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
#include <string>
#include <vector>

#include "terrain/foxglove_bridge/conversions.h"
#include "terrain/recorder/recording.h"

namespace terrain {
namespace recorder {

struct FoxgloveChannelOptions {
  bool grid = true;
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

 private:
  size_t Add(const std::string& topic, const std::string& schema_name,
             const std::string& descriptor_set, const std::string& from);
  void Fail(const std::string& topic, const std::string& what);

  FoxgloveChannelOptions options_;
  std::vector<ChannelSpec> channels_;
  std::map<std::string, size_t> by_source_;  // recorded topic -> derived channel index
  foxglove_bridge::HeartbeatLog heartbeat_log_;
  bool have_image_ = false;
  uint64_t last_image_time_ = 0;  // [ns] log time of the last /camera image
  uint64_t errors_ = 0;
  std::map<std::string, uint64_t> errors_by_topic_;
};

}  // namespace recorder
}  // namespace terrain
