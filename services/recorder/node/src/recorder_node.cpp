#include "terrain/recorder/recorder_node.h"

#include <chrono>
#include <stdexcept>

#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include "terrain/mcap/idl_schema.h"

namespace terrain {
namespace recorder {
namespace {

namespace dds = eprosima::fastdds::dds;

uint64_t NowNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

}  // namespace

std::map<std::string, std::string> ChannelMetadata(transport::Participant& participant,
                                                   const transport::TopicInfo& topic) {
  std::map<std::string, std::string> m;
  m["qos_profile"] = topic.qos_profile;
  m["dds_type"] = topic.type_name;
  m["keyed"] = topic.keyed ? "true" : "false";
  const dds::DataReaderQos qos = participant.ReaderQos(topic.qos_profile, topic.name);
  m["reliability"] = qos.reliability().kind == dds::RELIABLE_RELIABILITY_QOS ? "reliable" : "best_effort";
  switch (qos.durability().kind) {
    case dds::VOLATILE_DURABILITY_QOS: m["durability"] = "volatile"; break;
    case dds::TRANSIENT_LOCAL_DURABILITY_QOS: m["durability"] = "transient_local"; break;
    case dds::TRANSIENT_DURABILITY_QOS: m["durability"] = "transient"; break;
    case dds::PERSISTENT_DURABILITY_QOS: m["durability"] = "persistent"; break;
  }
  if (qos.history().kind == dds::KEEP_ALL_HISTORY_QOS) {
    m["history"] = "keep_all";
  } else {
    m["history"] = "keep_last " + std::to_string(qos.history().depth);
  }
  return m;
}

RecorderNode::RecorderNode(transport::Participant& participant, const std::string& out,
                           SinkOptions options, const TopicFilter& filter,
                           const std::map<std::string, std::string>& qos_map) {
  std::vector<std::string> names;
  for (const auto& t : transport::AllTopics()) {
    names.push_back(t.name);
    if (!filter.Matches(t.name)) continue;
    topics_.push_back(t);
    const auto mapped = qos_map.find(t.qos_profile);
    if (mapped != qos_map.end()) topics_.back().qos_profile = mapped->second;
  }
  const auto unmatched = filter.Unmatched(names);
  if (!unmatched.empty()) {
    throw std::invalid_argument("--topics: '" + unmatched.front() +
                                "' matches none of the system's topics (see `terrain topics`)");
  }
  if (topics_.empty()) throw std::invalid_argument("--topics selects no topic");
  sink_ = std::make_unique<RecordingSink>(out, std::move(options));
  for (const auto& t : topics_) {
    ChannelSpec spec;
    spec.topic = t.name;
    spec.schema_name = t.type_name;
    spec.schema_encoding = mcap::kOmgIdlEncoding;
    spec.schema_data = mcap::OmgIdlSchemaFor(t.type_name);
    spec.message_encoding = mcap::kCdrEncoding;
    spec.metadata = ChannelMetadata(participant, t);
    channels_.push_back(sink_->AddChannel(spec));
  }
  for (size_t i = 0; i < topics_.size(); ++i) {
    RecordingSink* sink = sink_.get();
    const size_t channel = channels_[i];
    subscribers_.push_back(std::make_unique<transport::RawSubscriber>(
        participant, topics_[i].name, topics_[i].type_name, topics_[i].qos_profile,
        [sink, channel](const transport::RawSample& sample, const transport::SampleMeta& meta) {
          const uint64_t log_time = meta.reception_timestamp_ns > 0
                                        ? static_cast<uint64_t>(meta.reception_timestamp_ns)
                                        : NowNs();
          const uint64_t publish_time = meta.source_timestamp_ns > 0
                                            ? static_cast<uint64_t>(meta.source_timestamp_ns)
                                            : log_time;
          sink->Submit(channel, log_time, publish_time, sample.payload);
        }));
  }
}

RecorderNode::~RecorderNode() {
  try {
    Stop();
  } catch (const std::exception&) {
    // Errors are kept in sink().error() for callers that Stop() themselves.
  }
}

void RecorderNode::UpdateLost() {
  for (size_t i = 0; i < subscribers_.size(); ++i) {
    sink_->SetDdsLost(channels_[i], subscribers_[i]->samples_lost());
  }
}

void RecorderNode::Stop() {
  if (!subscribers_.empty()) {
    UpdateLost();
    subscribers_.clear();  // no callback runs after this
  }
  if (sink_) sink_->Stop();
}

size_t RecorderNode::MatchedPublishers() const {
  size_t n = 0;
  for (const auto& s : subscribers_) n += s->MatchedPublishers();
  return n;
}

}  // namespace recorder
}  // namespace terrain
