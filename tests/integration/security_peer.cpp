// terrain-security-peer: one participant of the DDS Security test, secured (--security DIR) or
// not, that publishes and subscribes real pipeline topics.
//   --publish TOPIC     (repeatable) write a sample tagged --tag every --period-ms
//   --subscribe TOPIC   (repeatable) read the topic, report the tags of what arrives
// Topics: terrain/frames, terrain/camera_pose, terrain/plan_request, terrain/plan_result.
// Prints
//   WRITER <topic> / READER <topic>          the writer / reader was created
//   REFUSED <topic>: <error>                 it could not be (e.g. not permitted)
//   READY                                    every endpoint was tried; publishing starts
//   RECV <topic> <tag>                       first sample of that tag on that topic
//   COUNT <topic> <tag> <n>                  on exit: samples received per topic and tag
//   PARTICIPANT FAILED: <error>              the participant could not be created (exit 3)
// Exits on SIGTERM/SIGINT or when stdin closes.
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <functional>
#include <chrono>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "terrain/core/command_line.h"
#include "terrain/core/shutdown.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace {

namespace t = terrain;
namespace topics = terrain::transport::topics;

std::mutex g_out_mutex;

void Say(const std::string& line) {
  std::lock_guard<std::mutex> lock(g_out_mutex);
  std::cout << line << std::endl;
}

// Received samples per (topic, tag).
class Tally {
 public:
  void Count(const std::string& topic, const std::string& tag) {
    bool first = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      first = counts_[{topic, tag}]++ == 0;
    }
    if (first) Say("RECV " + topic + " " + tag);
  }
  void Print() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [key, n] : counts_) {
      Say("COUNT " + key.first + " " + key.second + " " + std::to_string(n));
    }
  }

 private:
  std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, uint64_t> counts_;
};

class Endpoint {
 public:
  virtual ~Endpoint() = default;
  virtual void Publish(uint64_t sequence) { (void)sequence; }
};

// Samples carrying `tag` (in `source`, or as the request id of plan messages).
struct Samples {
  std::string tag;
  int width;   // frame size [px]
  int height;  // [px]

  t::msg::sensor::RgbdFrame Frame(uint64_t n) const {
    t::msg::sensor::RgbdFrame f;
    f.header().stamp_ns(static_cast<int64_t>(n) * 33000000);
    f.header().frame_id("camera");
    f.header().sequence_number(n);
    f.frame_index(n);
    f.intrinsics().width(static_cast<uint32_t>(width));
    f.intrinsics().height(static_cast<uint32_t>(height));
    f.depth(std::vector<uint16_t>(static_cast<size_t>(width) * height, static_cast<uint16_t>(1000 + n)));
    f.rgb(std::vector<uint8_t>(static_cast<size_t>(width) * height * 3, static_cast<uint8_t>(n)));
    f.source(tag);
    return f;
  }
  t::msg::slam::CameraPose Pose(uint64_t n) const {
    t::msg::slam::CameraPose p;
    p.header().stamp_ns(static_cast<int64_t>(n) * 33000000);
    p.header().frame_id("map");
    p.header().sequence_number(n);
    p.frame_index(n);
    p.state(t::msg::slam::TRACKING);
    p.camera_to_map().orientation().w(1.0);
    p.source(tag);
    return p;
  }
  t::msg::plan::PlanRequest Request(uint64_t n) const {
    t::msg::plan::PlanRequest r;
    r.header().sequence_number(n);
    r.header().frame_id("map");
    r.request_id(tag);
    r.goal().x(static_cast<double>(n));
    return r;
  }
  t::msg::plan::PlanResult Result(uint64_t n) const {
    t::msg::plan::PlanResult r;
    r.header().sequence_number(n);
    r.header().frame_id("map");
    r.request_id(tag);
    r.status(t::msg::plan::PLAN_OK);
    r.message("plan of " + tag);
    return r;
  }
};

template <typename T>
class Writer : public Endpoint {
 public:
  Writer(t::transport::Participant& p, const t::transport::Topic<T>& topic,
         std::function<T(uint64_t)> make)
      : publisher_(p, topic), make_(std::move(make)) {}
  void Publish(uint64_t sequence) override { publisher_.Write(make_(sequence)); }

 private:
  t::transport::Publisher<T> publisher_;
  std::function<T(uint64_t)> make_;
};

template <typename T>
class Reader : public Endpoint {
 public:
  Reader(t::transport::Participant& p, const t::transport::Topic<T>& topic,
         std::function<std::string(const T&)> tag_of, Tally& tally)
      : subscriber_(p, topic, [topic, tag_of, &tally](const T& sample, const t::transport::SampleMeta&) {
          tally.Count(topic.name, tag_of(sample));
        }) {}

 private:
  t::transport::Subscriber<T> subscriber_;
};

std::unique_ptr<Endpoint> MakeWriter(t::transport::Participant& p, const std::string& topic,
                                     const Samples& s) {
  if (topic == topics::kFrames.name) {
    return std::make_unique<Writer<t::msg::sensor::RgbdFrame>>(p, topics::kFrames, [s](uint64_t n) { return s.Frame(n); });
  }
  if (topic == topics::kCameraPose.name) {
    return std::make_unique<Writer<t::msg::slam::CameraPose>>(p, topics::kCameraPose, [s](uint64_t n) { return s.Pose(n); });
  }
  if (topic == topics::kPlanRequest.name) {
    return std::make_unique<Writer<t::msg::plan::PlanRequest>>(p, topics::kPlanRequest, [s](uint64_t n) { return s.Request(n); });
  }
  if (topic == topics::kPlanResult.name) {
    return std::make_unique<Writer<t::msg::plan::PlanResult>>(p, topics::kPlanResult, [s](uint64_t n) { return s.Result(n); });
  }
  throw std::invalid_argument("unsupported topic " + topic);
}

std::unique_ptr<Endpoint> MakeReader(t::transport::Participant& p, const std::string& topic, Tally& tally) {
  if (topic == topics::kFrames.name) {
    return std::make_unique<Reader<t::msg::sensor::RgbdFrame>>(
        p, topics::kFrames, [](const t::msg::sensor::RgbdFrame& f) { return f.source(); }, tally);
  }
  if (topic == topics::kCameraPose.name) {
    return std::make_unique<Reader<t::msg::slam::CameraPose>>(
        p, topics::kCameraPose, [](const t::msg::slam::CameraPose& c) { return c.source(); }, tally);
  }
  if (topic == topics::kPlanRequest.name) {
    return std::make_unique<Reader<t::msg::plan::PlanRequest>>(
        p, topics::kPlanRequest, [](const t::msg::plan::PlanRequest& r) { return r.request_id().to_string(); }, tally);
  }
  if (topic == topics::kPlanResult.name) {
    return std::make_unique<Reader<t::msg::plan::PlanResult>>(
        p, topics::kPlanResult, [](const t::msg::plan::PlanResult& r) { return r.request_id().to_string(); }, tally);
  }
  throw std::invalid_argument("unsupported topic " + topic);
}

bool StdinClosed() {
  pollfd fd{0, POLLIN, 0};
  if (poll(&fd, 1, 0) <= 0) return false;
  char c;
  return read(0, &c, 1) <= 0;
}

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("terrain-security-peer", "DDS Security test participant.");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  cli.AddOption("security", "DIR", "security directory (default: TERRAIN_DDS_SECURITY; none: plain DDS)");
  cli.AddOption("participant-profile", "NAME", "participant profile", "terrain_participant");
  cli.AddOption("tag", "NAME", "tag of the published samples (at most 11 characters)", "peer");
  cli.AddRepeatedOption("publish", "TOPIC", "topic to publish");
  cli.AddRepeatedOption("subscribe", "TOPIC", "topic to subscribe to");
  cli.AddOption("period-ms", "MS", "publishing period [ms]", "100");
  cli.AddOption("frame-size", "WxH", "size of published frames [px]", "64x48");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::InstallShutdownHandler();

  Samples samples;
  samples.tag = cli.Get("tag");
  if (samples.tag.empty() || samples.tag.size() > 11) {
    std::cerr << "terrain-security-peer: --tag must have 1 to 11 characters\n";
    return 2;
  }
  if (std::sscanf(cli.Get("frame-size").c_str(), "%dx%d", &samples.width, &samples.height) != 2 ||
      samples.width <= 0 || samples.height <= 0) {
    std::cerr << "terrain-security-peer: --frame-size must be WxH\n";
    return 2;
  }

  terrain::transport::TransportOptions options;
  options.set_participant_profile(cli.Get("participant-profile"));
  options = terrain::transport::WithEnvironmentOverrides(options);
  if (cli.Has("domain")) options.set_domain_id(static_cast<int>(cli.GetInt("domain")));
  if (cli.Has("security")) options.set_security_dir(cli.Get("security"));
  options.set_participant_name("security-peer-" + samples.tag);
  std::unique_ptr<terrain::transport::Participant> participant;
  try {
    participant = std::make_unique<terrain::transport::Participant>(options);
  } catch (const std::exception& e) {
    Say(std::string("PARTICIPANT FAILED: ") + e.what());
    return 3;
  }

  Tally tally;
  std::vector<std::unique_ptr<Endpoint>> readers;
  std::vector<std::unique_ptr<Endpoint>> writers;
  for (const std::string& topic : cli.GetAll("subscribe")) {
    try {
      readers.push_back(MakeReader(*participant, topic, tally));
      Say("READER " + topic);
    } catch (const terrain::transport::TransportError& e) {
      Say("REFUSED " + topic + ": " + e.what());
    }
  }
  for (const std::string& topic : cli.GetAll("publish")) {
    try {
      writers.push_back(MakeWriter(*participant, topic, samples));
      Say("WRITER " + topic);
    } catch (const terrain::transport::TransportError& e) {
      Say("REFUSED " + topic + ": " + e.what());
    }
  }
  Say("READY");

  const auto period = std::chrono::milliseconds(cli.GetInt("period-ms"));
  uint64_t sequence = 0;
  auto next = std::chrono::steady_clock::now();
  while (!terrain::ShutdownRequested() && !StdinClosed()) {
    if (std::chrono::steady_clock::now() >= next) {
      for (auto& w : writers) {
        try {
          w->Publish(sequence);
        } catch (const terrain::transport::TransportError& e) {
          std::cerr << e.what() << "\n";  // best-effort history full etc.: try again next period
        }
      }
      ++sequence;
      next += period;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  writers.clear();
  readers.clear();
  tally.Print();
  return 0;
}
