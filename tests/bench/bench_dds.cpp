// bench_dds: DDS between two processes (this one and terrain-dds-peer in echo mode).
// For 1 KB, 1 MB and 4 MB samples over shared memory and over UDP loopback it measures the
// round-trip latency (p50, p99, one sample in flight) and the sustained reliable echo
// throughput (a window of samples in flight). Prints one JSON object.
//   build/bin/bench_dds [--quick]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <mutex>
#include <condition_variable>
#include <sstream>
#include <vector>

#include "terrain/core/command_line.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace {

using Clock = std::chrono::steady_clock;
using terrain::msg::sensor::RgbdFrame;
using terrain::transport::Topic;

struct Result {
  std::string transport;
  size_t bytes;
  double p50_us, p99_us, mean_us;
  double msgs_per_s, mb_per_s;
  size_t lost;
};

class EchoClient {
 public:
  EchoClient(terrain::transport::Participant& p)
      : out_(p, Topic<RgbdFrame>{"test/echo_out/RgbdFrame", "request_reply"},
             [this](const RgbdFrame& f, const terrain::transport::SampleMeta&) {
               std::lock_guard<std::mutex> lock(mutex_);
               received_.push_back({f.frame_index(), Clock::now()});
               cv_.notify_all();
             }),
        in_(p, Topic<RgbdFrame>{"test/echo_in/RgbdFrame", "request_reply"}) {}

  bool Ready() {
    return in_.WaitForSubscribers(1, std::chrono::seconds(20)) &&
           out_.WaitForPublishers(1, std::chrono::seconds(20));
  }
  void Send(RgbdFrame& f) { in_.Write(f); }
  // Waits until `count` echoes arrived in total.
  bool WaitFor(size_t count, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return received_.size() >= count; });
  }
  Clock::time_point ArrivalOf(uint64_t index) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [i, t] : received_) if (i == index) return t;
    return Clock::time_point{};
  }
  size_t Count() {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_.size();
  }
  void Clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    received_.clear();
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::pair<uint64_t, Clock::time_point>> received_;
  terrain::transport::Subscriber<RgbdFrame> out_;
  terrain::transport::Publisher<RgbdFrame> in_;
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

Result Measure(terrain::transport::Participant& p, const std::string& name, size_t bytes,
               int round_trips, int stream_count) {
  EchoClient client(p);
  if (!client.Ready()) throw std::runtime_error("echo peer did not match");
  RgbdFrame frame;
  frame.rgb(std::vector<uint8_t>(bytes, 0x5a));
  uint64_t index = 0;
  // Warm-up.
  for (int i = 0; i < 3; ++i) {
    frame.frame_index(index++);
    client.Send(frame);
    client.WaitFor(index, std::chrono::seconds(10));
  }
  std::vector<double> rtts;
  size_t lost = 0;
  for (int i = 0; i < round_trips; ++i) {
    frame.frame_index(index);
    const auto t0 = Clock::now();
    client.Send(frame);
    if (!client.WaitFor(index + 1, std::chrono::seconds(10))) {
      ++lost;
      break;
    }
    rtts.push_back(std::chrono::duration<double, std::micro>(client.ArrivalOf(index) - t0).count());
    ++index;
  }
  // Throughput: a window of 4 samples in flight.
  const size_t start_count = client.Count();
  const auto t0 = Clock::now();
  constexpr int kWindow = 4;
  for (int i = 0; i < stream_count; ++i) {
    frame.frame_index(index++);
    client.Send(frame);
    if (i >= kWindow && !client.WaitFor(start_count + i - kWindow + 1, std::chrono::seconds(10))) {
      ++lost;
      break;
    }
  }
  client.WaitFor(start_count + stream_count, std::chrono::seconds(20));
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  const size_t echoed = client.Count() - start_count;
  lost += stream_count - std::min<size_t>(echoed, stream_count);
  double mean = 0;
  for (double r : rtts) mean += r;
  mean = rtts.empty() ? 0 : mean / rtts.size();
  return Result{name, bytes, Percentile(rtts, 0.5), Percentile(rtts, 0.99), mean,
                echoed / seconds, echoed * static_cast<double>(bytes) / seconds / 1e6, lost};
}

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("bench_dds", "DDS latency and throughput between two processes (JSON).");
  cli.AddFlag("quick", "fewer repetitions");
  cli.AddOption("domain", "ID", "DDS domain id", "91");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const bool quick = cli.Flag("quick");
  const std::string bin_dir = [&] {
    std::string self = argv[0];
    const auto slash = self.rfind('/');
    return slash == std::string::npos ? std::string(".") : self.substr(0, slash);
  }();
  const std::string peer = bin_dir + "/../tests/terrain-dds-peer";
  const std::string domain = cli.Get("domain");

  std::vector<Result> results;
  const std::vector<std::pair<std::string, std::string>> transports = {
      {"shm", "terrain_participant_shm"}, {"udp_loopback", "terrain_participant_udp"}};
  const std::vector<size_t> sizes = {1024, 1024 * 1024, 4 * 1024 * 1024};
  for (const auto& [name, profile] : transports) {
    terrain::testing::ChildProcess echo({peer, "echo", "--domain", domain, "--participant-profile",
                                         profile, "--qos-profile", "request_reply"});
    if (!echo.WaitForOutput("READY", std::chrono::seconds(20))) {
      std::cerr << "echo peer failed: " << echo.ErrorOutput() << "\n";
      return 1;
    }
    terrain::transport::TransportOptions options;
    options.set_domain_id(std::stoi(domain));
    options.set_participant_profile(profile);
    terrain::transport::Participant participant(options);
    for (size_t bytes : sizes) {
      const int rt = bytes <= 1024 ? (quick ? 200 : 2000) : (quick ? 20 : 100);
      const int stream = bytes <= 1024 ? (quick ? 500 : 5000) : (quick ? 20 : 100);
      results.push_back(Measure(participant, name, bytes, rt, stream));
      std::cerr << "[bench_dds] " << name << " " << bytes << " B done\n";
    }
  }
  std::ostringstream json;
  json << "{\n  \"benchmark\": \"dds_two_process_echo\",\n  \"qos_profile\": \"request_reply\",\n"
       << "  \"results\": [\n";
  for (size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    char line[512];
    std::snprintf(line, sizeof(line),
                  "    {\"transport\": \"%s\", \"bytes\": %zu, \"rtt_p50_us\": %.1f, "
                  "\"rtt_p99_us\": %.1f, \"rtt_mean_us\": %.1f, \"echo_msgs_per_s\": %.1f, "
                  "\"echo_mb_per_s\": %.2f, \"lost\": %zu}%s\n",
                  r.transport.c_str(), r.bytes, r.p50_us, r.p99_us, r.mean_us, r.msgs_per_s,
                  r.mb_per_s, r.lost, i + 1 < results.size() ? "," : "");
    json << line;
  }
  json << "  ]\n}\n";
  std::cout << json.str();
  return 0;
}
