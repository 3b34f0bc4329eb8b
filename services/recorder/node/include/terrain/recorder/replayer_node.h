#pragma once
// DDS side of `terrain-recorder replay`: one raw publisher per recorded channel, messages
// republished in file order with the recorded timing (scaled by the rate).
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "terrain/mcap/reader.h"
#include "terrain/recorder/replay_clock.h"
#include "terrain/recorder/topic_filter.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/raw_topic.h"

namespace terrain {
namespace recorder {

struct ReplayConfig {
  double rate = 1.0;             // time factor
  bool max_rate = false;         // no waiting
  bool loop = false;
  double start_offset_s = 0.0;   // skip the first seconds of the recording [s]
  TopicFilter topics;
  std::map<std::string, std::string> qos_map;  // recorded profile -> profile to replay with
  double wait_s = 1.0;           // discovery wait before the first message [s]
  uint32_t wait_subscribers = 0; // subscribers each topic must have before replay starts
  double ack_timeout_s = 10.0;   // wait for acknowledgments at the end [s]
};

struct ReplayStats {
  uint64_t published = 0;
  uint64_t failed = 0;           // writes the DDS writer rejected
  uint64_t loops = 0;            // passes over the file
  // |actual - intended| delay between consecutive messages (pauses excluded) [s].
  double mean_delay_error_s = 0;
  double max_delay_error_s = 0;
  double duration_s = 0;         // wall time of the replay [s]
};

class Replayer {
 public:
  // Opens the file (throws mcap::McapError) and creates the publishers (throws
  // transport::TransportError). `participant` must be for raw access only.
  Replayer(transport::Participant& participant, const std::string& path, ReplayConfig config);
  ~Replayer();

  // Waits for subscribers, then replays until the end (or forever with loop) or until `stop()`.
  ReplayStats Run(const std::function<bool()>& stop);
  ReplayClock& clock() { return clock_; }
  std::vector<std::string> topics() const;

 private:
  ReplayConfig config_;
  mcap::Reader reader_;
  ReplayClock clock_;
  std::map<uint16_t, std::unique_ptr<transport::RawPublisher>> publishers_;  // by channel id
};

}  // namespace recorder
}  // namespace terrain
