#pragma once
// DDS side of `terrain-recorder record`: one raw subscriber per selected topic, each sample's
// CDR payload handed to a RecordingSink (which writes it off the DDS callback threads).
#include <memory>
#include <string>
#include <vector>

#include "terrain/recorder/recording.h"
#include "terrain/recorder/topic_filter.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/raw_topic.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace recorder {

// The channel metadata of a topic: its QoS profile and what the profile means.
std::map<std::string, std::string> ChannelMetadata(transport::Participant& participant,
                                                   const transport::TopicInfo& topic);

class RecorderNode {
 public:
  // `participant` must not have typed readers/writers (raw access; see raw_topic.h). Throws
  // std::invalid_argument when the filter selects no topic or names an unknown one.
  // `qos_map` replaces topic QoS profiles (e.g. sensor_stream -> sensor_stream_reliable to
  // record frames from reliable writers without loss).
  RecorderNode(transport::Participant& participant, const std::string& out, SinkOptions options,
               const TopicFilter& filter, const std::map<std::string, std::string>& qos_map = {});
  ~RecorderNode();
  RecorderNode(const RecorderNode&) = delete;
  RecorderNode& operator=(const RecorderNode&) = delete;

  // Copies the DDS readers' lost-sample counts into the statistics.
  void UpdateLost();
  // Stops the subscribers, then drains the queue and closes the files. Idempotent.
  void Stop();
  RecordingSink& sink() { return *sink_; }
  const std::vector<transport::TopicInfo>& topics() const { return topics_; }
  size_t MatchedPublishers() const;

 private:
  std::vector<transport::TopicInfo> topics_;
  std::unique_ptr<RecordingSink> sink_;
  std::vector<std::unique_ptr<transport::RawSubscriber>> subscribers_;
  std::vector<size_t> channels_;
};

}  // namespace recorder
}  // namespace terrain
