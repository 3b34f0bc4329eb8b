#include "terrain/recorder/foxglove_channels.h"

#include <algorithm>
#include <stdexcept>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>

#include "terrain/core/logging.h"
#include "terrain/foxglove_bridge/schemas.h"
#include "terrain/foxglove_wire/wire_views.h"
#include "terrain/grid_node/conversions.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace recorder {
namespace {

namespace fb = foxglove_bridge;

constexpr const char* kGrid = "/grid";
constexpr const char* kGridCoarse = "/grid_coarse";
constexpr const char* kPlan = "/plan";
constexpr const char* kTf = "/tf";
constexpr const char* kCamera = "/camera";
constexpr const char* kLog = "/log";

// A recorded CDR payload (encapsulation header + data) as the generated type, as its
// PubSubType::deserialize does it (without constructing the type support, which computes the
// type's maximum serialized size: ~0.3 s for PlanResult). Throws std::invalid_argument when the
// payload does not decode (truncated, bad boolean or encapsulation).
template <typename T>
T Decode(const std::string& topic, const uint8_t* data, size_t size) {
  T sample;
  try {
    eprosima::fastcdr::FastBuffer buffer(const_cast<char*>(reinterpret_cast<const char*>(data)),
                                         size);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                               eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.read_encapsulation();
    sample.deserialize(cdr);
  } catch (const std::exception& e) {
    throw std::invalid_argument(topic + ": a " + std::to_string(size) +
                                "-byte sample does not decode as CDR (" + e.what() + ")");
  }
  return sample;
}

template <typename T>
std::string DescriptorSet() {
  return fb::FileDescriptorSet(T::descriptor());
}

}  // namespace

FoxgloveChannels::FoxgloveChannels(const FoxgloveChannelOptions& options)
    : options_(options), coarse_map_(std::max(1, options.coarse_factor)) {
  if (options_.coarse_factor < 1 || options_.coarse_factor > 64) {
    throw std::invalid_argument("foxglove coarse factor must be in [1, 64] fine cells, not " +
                                std::to_string(options_.coarse_factor));
  }
  if (!(options_.coarse_period_s >= 0)) {
    throw std::invalid_argument("foxglove coarse grid period must be >= 0 s, not " +
                                std::to_string(options_.coarse_period_s));
  }
  if (!(options_.camera_rate_hz >= 0)) {
    throw std::invalid_argument("foxglove camera rate must be >= 0 Hz, not " +
                                std::to_string(options_.camera_rate_hz));
  }
  if (!(options_.camera_scale > 0) || options_.camera_scale > 1) {
    throw std::invalid_argument("foxglove camera scale must be in (0, 1], not " +
                                std::to_string(options_.camera_scale));
  }
  if (options_.grid) {
    Add(kGrid, foxglove::Grid::descriptor()->full_name(), DescriptorSet<foxglove::Grid>(),
        transport::topics::kGridTiles.name);
  }
  if (options_.grid_coarse) {
    // Not in by_source_: /grid has the same source.
    const size_t before = by_source_.count(transport::topics::kGridTiles.name);
    const size_t grid_index = before ? by_source_.at(transport::topics::kGridTiles.name) : 0;
    coarse_channel_ = Add(kGridCoarse, foxglove::Grid::descriptor()->full_name(),
                          DescriptorSet<foxglove::Grid>(), transport::topics::kGridTiles.name);
    if (before) {
      by_source_[transport::topics::kGridTiles.name] = grid_index;
    } else {
      by_source_.erase(transport::topics::kGridTiles.name);
    }
  }
  if (options_.plan) {
    Add(kPlan, foxglove::SceneUpdate::descriptor()->full_name(),
        DescriptorSet<foxglove::SceneUpdate>(), transport::topics::kPlanResult.name);
  }
  if (options_.tf) {
    Add(kTf, foxglove::FrameTransform::descriptor()->full_name(),
        DescriptorSet<foxglove::FrameTransform>(), transport::topics::kCameraPose.name);
  }
  if (options_.camera_rate_hz > 0) {
    Add(kCamera, foxglove::RawImage::descriptor()->full_name(), DescriptorSet<foxglove::RawImage>(),
        transport::topics::kFrames.name);
  }
  if (options_.log) {
    Add(kLog, foxglove::Log::descriptor()->full_name(), DescriptorSet<foxglove::Log>(),
        transport::topics::kHeartbeat.name);
  }
}

size_t FoxgloveChannels::Add(const std::string& topic, const std::string& schema_name,
                             const std::string& descriptor_set, const std::string& from) {
  ChannelSpec spec;
  spec.topic = topic;
  spec.schema_name = schema_name;
  spec.schema_encoding = "protobuf";
  spec.schema_data = descriptor_set;
  spec.message_encoding = "protobuf";
  spec.metadata[kDerivedKey] = "foxglove";
  spec.metadata[kDerivedFromKey] = from;
  channels_.push_back(spec);
  by_source_[from] = channels_.size() - 1;
  return channels_.size() - 1;
}

void FoxgloveChannels::EmitCoarse(uint64_t log_time, uint64_t publish_time,
                                  std::vector<DerivedMessage>* out) {
  coarse_dirty_ = false;
  const std::optional<foxglove::Grid> grid = coarse_map_.Build(last_tile_stamp_);
  if (!grid) return;  // nothing known yet
  DerivedMessage m;
  m.channel = *coarse_channel_;
  m.log_time = log_time;
  m.publish_time = publish_time;
  m.payload = grid->SerializeAsString();
  out->push_back(std::move(m));
  have_coarse_ = true;
  last_coarse_time_ = log_time;
}

void FoxgloveChannels::Finish(std::vector<DerivedMessage>* out) {
  if (!coarse_channel_ || !coarse_dirty_) return;
  try {
    EmitCoarse(last_tile_log_time_, last_tile_publish_time_, out);
  } catch (const std::exception& e) {
    Fail(transport::topics::kGridTiles.name, e.what());
  }
}

void FoxgloveChannels::Fail(const std::string& topic, const std::string& what) {
  ++errors_;
  // The first few per topic in full, then every 100th: a recording of bad samples must not
  // flood the log.
  const uint64_t n = ++errors_by_topic_[topic];
  if (n <= 3 || n % 100 == 0) {
    log::Warn("recorder") << "foxglove channel of " << topic << ": sample not converted (" << n
                          << " so far): " << what;
  }
}

void FoxgloveChannels::Derive(const std::string& topic, uint64_t log_time, uint64_t publish_time,
                              const uint8_t* data, size_t size, std::vector<DerivedMessage>* out) {
  const auto channel = by_source_.find(topic);
  const bool tiles = topic == transport::topics::kGridTiles.name;
  if (channel == by_source_.end() && !(tiles && coarse_channel_)) return;
  const size_t index = channel == by_source_.end() ? 0 : channel->second;
  auto emit = [&](const std::string& payload) {
    DerivedMessage m;
    m.channel = index;
    m.log_time = log_time;
    m.publish_time = publish_time;
    m.payload = payload;
    out->push_back(std::move(m));
  };
  try {
    if (tiles) {
      const auto m = Decode<msg::grid::GridTile>(topic, data, size);
      const grid::TileRaster tile = grid_node::FromMessage(m);
      if (channel != by_source_.end()) {
        emit(fb::ToGrid(tile, m.header().stamp_ns()).SerializeAsString());
      }
      if (coarse_channel_) {
        if (coarse_map_.Apply(tile)) coarse_dirty_ = true;
        last_tile_stamp_ = std::max(last_tile_stamp_, m.header().stamp_ns());
        last_tile_log_time_ = log_time;
        last_tile_publish_time_ = publish_time;
        const double period_ns = options_.coarse_period_s * 1e9;
        if (coarse_dirty_ && (!have_coarse_ || log_time < last_coarse_time_ ||
                              static_cast<double>(log_time - last_coarse_time_) >= period_ns)) {
          EmitCoarse(log_time, publish_time, out);
        }
      }
    } else if (topic == transport::topics::kPlanResult.name) {
      const auto m = Decode<msg::plan::PlanResult>(topic, data, size);
      emit(fb::ToSceneUpdate(foxglove_wire::ToPlanView(m), m.header().stamp_ns())
               .SerializeAsString());
    } else if (topic == transport::topics::kCameraPose.name) {
      const auto m = Decode<msg::slam::CameraPose>(topic, data, size);
      const Eigen::Isometry3d camera_to_map = foxglove_wire::ToIsometry(m.camera_to_map());
      // As the bridge: TRACKING poses only (a lost or initialising pose is not where the
      // camera is).
      if (m.state() != msg::slam::TRACKING || !camera_to_map.matrix().allFinite()) return;
      emit(fb::ToFrameTransform(camera_to_map, m.header().stamp_ns(), "map", "camera")
               .SerializeAsString());
    } else if (topic == transport::topics::kFrames.name) {
      const double period_ns = 1e9 / options_.camera_rate_hz;
      if (have_image_ && log_time >= last_image_time_ &&
          static_cast<double>(log_time - last_image_time_) < period_ns) {
        return;
      }
      const auto m = Decode<msg::sensor::RgbdFrame>(topic, data, size);
      emit(fb::ToRawImage(m.intrinsics().width(), m.intrinsics().height(), m.rgb(),
                          options_.camera_scale, m.header().stamp_ns())
               .SerializeAsString());
      have_image_ = true;
      last_image_time_ = log_time;
    } else if (topic == transport::topics::kHeartbeat.name) {
      const auto m = Decode<msg::system::Heartbeat>(topic, data, size);
      for (const auto& line :
           heartbeat_log_.Update(foxglove_wire::ToHeartbeatView(m), m.header().stamp_ns())) {
        emit(line.SerializeAsString());
      }
    }
  } catch (const std::exception& e) {
    Fail(topic, e.what());
  }
}

}  // namespace recorder
}  // namespace terrain
