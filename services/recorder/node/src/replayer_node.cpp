#include "terrain/recorder/replayer_node.h"

#include <cmath>
#include <thread>

#include "terrain/core/logging.h"
#include "terrain/recorder/recording.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace recorder {
namespace {

std::string DefaultProfile(const std::string& topic) {
  for (const auto& t : transport::AllTopics()) {
    if (t.name == topic) return t.qos_profile;
  }
  return "request_reply";
}

}  // namespace

Replayer::Replayer(transport::Participant& participant, const std::string& path, ReplayConfig config)
    : config_(std::move(config)), reader_(path), clock_(config_.rate, config_.max_rate) {
  if (config_.start_offset_s < 0) throw std::invalid_argument("--start-offset must not be negative");
  // Derived channels (record --foxglove, convert: Foxglove's schemas made from the recorded
  // samples) are never published: only the recorded topics are.
  std::vector<std::string> topics, derived;
  for (const auto& [id, channel] : reader_.summary().channels) {
    (IsDerivedChannel(channel.metadata) ? derived : topics).push_back(channel.topic);
  }
  const auto unmatched = config_.topics.Unmatched(topics);
  if (!unmatched.empty()) {
    const bool only_derived = TopicFilter(unmatched.front()).Unmatched(derived).empty();
    throw std::invalid_argument(
        "--topics: '" + unmatched.front() + "' matches no recorded topic of " + path +
        (only_derived ? " (only derived channels, which replay does not publish)" : ""));
  }
  for (const auto& [id, channel] : reader_.summary().channels) {
    if (IsDerivedChannel(channel.metadata)) {
      log::Debug("recorder") << "not replaying derived channel " << channel.topic;
      continue;
    }
    if (!config_.topics.Matches(channel.topic)) continue;
    std::string type;
    const auto schema = reader_.summary().schemas.find(channel.schema_id);
    if (schema != reader_.summary().schemas.end()) type = schema->second.name;
    const auto dds_type = channel.metadata.find("dds_type");
    if (dds_type != channel.metadata.end()) type = dds_type->second;
    if (type.empty() || channel.message_encoding != "cdr") {
      log::Warn("recorder") << "skipping channel " << channel.topic << ": no DDS type or not CDR";
      continue;
    }
    std::string profile = DefaultProfile(channel.topic);
    const auto recorded = channel.metadata.find("qos_profile");
    if (recorded != channel.metadata.end() && !recorded->second.empty()) profile = recorded->second;
    const auto mapped = config_.qos_map.find(profile);
    if (mapped != config_.qos_map.end()) profile = mapped->second;
    publishers_[id] = std::make_unique<transport::RawPublisher>(participant, channel.topic, type, profile);
    log::Debug("recorder") << "replaying " << channel.topic << " as " << type << " with QoS '" << profile << "'";
  }
  if (publishers_.empty()) throw std::invalid_argument(path + ": no channel to replay");
}

Replayer::~Replayer() = default;

std::vector<std::string> Replayer::topics() const {
  std::vector<std::string> out;
  for (const auto& [id, p] : publishers_) out.push_back(p->topic_name());
  return out;
}

ReplayStats Replayer::Run(const std::function<bool()>& stop) {
  ReplayStats stats;
  using Clock = ReplayClock::Clock;
  const auto begin = Clock::now();
  // Discovery: wait for subscribers.
  const auto deadline = begin + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(config_.wait_s));
  if (config_.wait_subscribers > 0) {
    for (const auto& [id, p] : publishers_) {
      while (p->MatchedSubscribers() < config_.wait_subscribers && Clock::now() < deadline && !stop()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      if (p->MatchedSubscribers() < config_.wait_subscribers) {
        log::Warn("recorder") << p->topic_name() << ": " << p->MatchedSubscribers() << " of "
                              << config_.wait_subscribers << " subscribers after " << config_.wait_s
                              << " s; replaying anyway";
      }
    }
  } else {
    while (Clock::now() < deadline && !stop()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }

  const mcap::Statistics file_stats = reader_.ComputeStatistics();
  mcap::ReadOptions read;
  read.start_time = file_stats.message_start_time +
                    static_cast<uint64_t>(std::llround(config_.start_offset_s * 1e9));
  if (config_.start_offset_s <= 0) read.start_time = 0;
  for (const auto& [id, p] : publishers_) read.topics.insert(p->topic_name());

  double error_sum = 0;
  uint64_t error_count = 0;
  bool stopped = false;
  transport::RawSample sample;
  do {
    bool first = true;
    Clock::time_point previous_intended, previous_actual;
    reader_.ReadMessages([&](const mcap::Channel& channel, const mcap::MessageView& m) {
      auto it = publishers_.find(channel.id);
      if (it == publishers_.end()) return true;
      if (first) clock_.Start(m.log_time);
      Clock::time_point intended;
      if (!clock_.WaitUntilDue(m.log_time, stop, &intended)) {
        stopped = true;
        return false;
      }
      sample.payload.assign(m.data, m.data + m.size);
      try {
        it->second->Write(sample);
        ++stats.published;
      } catch (const std::exception& e) {
        ++stats.failed;
        log::Warn("recorder") << e.what();
      }
      const auto actual = Clock::now();
      if (!first) {
        const double intended_delay = std::chrono::duration<double>(intended - previous_intended).count();
        const double actual_delay = std::chrono::duration<double>(actual - previous_actual).count();
        const double error = std::fabs(actual_delay - intended_delay);
        error_sum += error;
        ++error_count;
        stats.max_delay_error_s = std::max(stats.max_delay_error_s, error);
      }
      first = false;
      previous_intended = intended;
      previous_actual = actual;
      return true;
    }, read);
    ++stats.loops;
  } while (config_.loop && !stopped && !stop());

  // Reliable subscribers get everything before the writers go away.
  const auto ack = std::chrono::milliseconds(static_cast<int64_t>(config_.ack_timeout_s * 1000));
  for (const auto& [id, p] : publishers_) {
    if (!p->WaitForAcknowledgments(ack)) {
      log::Warn("recorder") << p->topic_name() << ": not every sample acknowledged within " << config_.ack_timeout_s << " s";
    }
  }
  stats.mean_delay_error_s = error_count > 0 ? error_sum / static_cast<double>(error_count) : 0.0;
  stats.duration_s = std::chrono::duration<double>(Clock::now() - begin).count();
  return stats;
}

}  // namespace recorder
}  // namespace terrain
