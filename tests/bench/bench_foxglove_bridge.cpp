// bench_foxglove_bridge: the live operator view's cost, against the real terrain-foxglove-bridge
// process. A DDS writer in this process publishes GridTile samples (64 x 64 cells at 1.5 cm, the
// octree's tiles, over a 20 x 20 tile map, versions counting up) at a steady rate, each stamped
// with the wall clock at the write; WebSocket clients (websocketpp, the tests' Foxglove client)
// subscribed to /grid and /grid_coarse receive them. Measured in one run:
//   - latency: client receive time minus the sample's stamp (p50, p99) with 1 and with 10
//     clients, and, as the baseline, the same writer -> a plain DDS reader of another participant
//     of this process (intraprocess delivery off, so it takes the transport like the bridge);
//   - the bridge's CPU (utime + stime of /proc/PID/stat per second of wall) with 0 (the DDS side
//     alone: receive, convert, keep the map), 1 and 10 clients;
//   - its memory (VmRSS, VmHWM of /proc/PID/status) once a second while one client that
//     subscribed to every channel never reads (bounded by the per-client queue limits); measured
//     first, from the RSS with the full map kept.
// Prints one JSON object. Not a ctest test (about 80 s; --quick about 35 s).
//   build/bin/bench_foxglove_bridge [--quick] [--grid-only] [--domain N] [--rate HZ]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "foxglove/Grid.pb.h"
#include "terrain/core/command_line.h"
#include "terrain/testing/foxglove_client.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"

namespace {

using namespace std::chrono_literals;
using terrain::testing::FoxgloveTestClient;

constexpr int kTileCells = 64;     // cells a side (grid.pbtxt tile_size)
constexpr double kResolution = 0.015;  // [m]
constexpr int kMapTiles = 20;      // tiles a side of the map: 19.2 m x 19.2 m

int64_t WallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}


// A "VmRSS:" style line of /proc/PID/status [kB].
long StatusKb(int pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0) return std::stol(line.substr(key.size() + 1));
  }
  return -1;
}

double LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double l = -1;
  in >> l;
  return l;
}

// Writes tiles at `rate_hz`, cycling over the map; every sample is stamped at its write.
class TileWriter {
 public:
  explicit TileWriter(terrain::transport::Participant& p)
      : pub_(p, terrain::transport::topics::kGridTiles) {
    tile_.header().frame_id("map");
    tile_.resolution(kResolution);
    tile_.size_x(kTileCells);
    tile_.size_y(kTileCells);
    tile_.catalogue("outdoor");
    tile_.heights().resize(kTileCells * kTileCells);
    tile_.labels().resize(kTileCells * kTileCells);
  }
  terrain::transport::Publisher<terrain::msg::grid::GridTile>& publisher() { return pub_; }

  // Publishes for `seconds` at `rate_hz`; returns the number written.
  int Run(double seconds, double rate_hz) {
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / rate_hz));
    const int n = static_cast<int>(seconds * rate_hz);
    auto next = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) {
      std::this_thread::sleep_until(next);
      next += period;
      const int k = count_ % (kMapTiles * kMapTiles);
      const int kx = k % kMapTiles, ky = k / kMapTiles;
      ++count_;
      tile_.key().x(kx);
      tile_.key().y(ky);
      tile_.version(static_cast<uint64_t>(count_));
      tile_.origin_x(kx * kTileCells * kResolution);
      tile_.origin_y(ky * kTileCells * kResolution);
      for (int c = 0; c < kTileCells * kTileCells; ++c) {  // a slope with a few classes
        tile_.heights()[c] = 0.001f * static_cast<float>((c + count_) % 300);
        tile_.labels()[c] = static_cast<uint8_t>((c / 97 + count_) % 8);
      }
      tile_.header().stamp_ns(WallNs());
      pub_.Write(tile_);
    }
    return n;
  }

 private:
  terrain::transport::Publisher<terrain::msg::grid::GridTile> pub_;
  terrain::msg::grid::GridTile tile_;
  int count_ = 0;
};

// A plain DDS reader of the tiles: the baseline latency.
class BaselineReader {
 public:
  explicit BaselineReader(terrain::transport::Participant& p)
      : sub_(p, terrain::transport::topics::kGridTiles,
             [this](const terrain::msg::grid::GridTile& t, const terrain::transport::SampleMeta&) {
               const double ms = static_cast<double>(WallNs() - t.header().stamp_ns()) / 1e6;
               std::lock_guard<std::mutex> lock(mutex_);
               if (recording_) latencies_ms_.push_back(ms);
             }) {}
  void Record(bool on) {
    std::lock_guard<std::mutex> lock(mutex_);
    recording_ = on;
    if (on) latencies_ms_.clear();
  }
  std::vector<double> latencies_ms() {
    std::lock_guard<std::mutex> lock(mutex_);
    return latencies_ms_;
  }
  terrain::transport::Subscriber<terrain::msg::grid::GridTile>& subscriber() { return sub_; }

 private:
  std::mutex mutex_;
  bool recording_ = false;
  std::vector<double> latencies_ms_;
  terrain::transport::Subscriber<terrain::msg::grid::GridTile> sub_;
};

struct Subscribed {
  std::unique_ptr<FoxgloveTestClient> client;
  size_t skip = 0;  // /grid messages before the measurement window
};

uint32_t ChannelOf(FoxgloveTestClient& c, const std::string& topic) {
  auto ch = c.WaitForChannel(topic, 10s);
  if (!ch) throw std::runtime_error(topic + " not advertised");
  return ch->at("id").get<uint32_t>();
}

// Client -> /grid latencies [ms] of the messages after `skip`, stamped after `since_ns`.
std::vector<double> GridLatencies(const FoxgloveTestClient& c, size_t skip, int64_t since_ns) {
  std::vector<double> out;
  const auto all = c.AllData(1);
  for (size_t i = skip; i < all.size(); ++i) {
    foxglove::Grid g;
    if (!g.ParseFromString(all[i].payload)) continue;
    const int64_t stamp = g.timestamp().seconds() * 1000000000LL + g.timestamp().nanos();
    if (stamp < since_ns) continue;  // catch-up of older tiles
    out.push_back(static_cast<double>(static_cast<int64_t>(all[i].local_ns) - stamp) / 1e6);
  }
  return out;
}

struct Phase {
  int clients = 0;
  int tiles_written = 0;
  double seconds = 0;
  double cpu_per_s = 0;  // [s of CPU / s of wall]
  std::vector<double> bridge_ms, dds_ms;
  size_t received = 0;
  double load = 0;
};

// `clients` subscribe to /grid (subscription 1) and, unless grid_only, /grid_coarse (2), then
// tiles flow.
Phase Measure(int bridge_pid, uint16_t port, TileWriter& writer, BaselineReader& baseline,
              int clients, double seconds, double rate_hz, bool grid_only) {
  std::vector<std::unique_ptr<FoxgloveTestClient>> cs;
  for (int i = 0; i < clients; ++i) {
    cs.push_back(std::make_unique<FoxgloveTestClient>(port));
    cs.back()->Subscribe(1, ChannelOf(*cs.back(), "/grid"));
    if (!grid_only) cs.back()->Subscribe(2, ChannelOf(*cs.back(), "/grid_coarse"));
  }
  // Subscriptions registered and every client's catch-up (the whole map) delivered.
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  for (auto& c : cs) {
    while (c->DataCount(1) < static_cast<size_t>(kMapTiles * kMapTiles) &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(20ms);
    }
  }
  std::this_thread::sleep_for(200ms);
  std::vector<size_t> skip;
  for (auto& c : cs) skip.push_back(c->DataCount(1));
  Phase p;
  p.clients = clients;
  const int64_t since = WallNs();
  baseline.Record(true);
  const double cpu0 = terrain::testing::ProcessCpuSeconds(bridge_pid);
  const auto t0 = std::chrono::steady_clock::now();
  p.tiles_written = writer.Run(seconds, rate_hz);
  std::this_thread::sleep_for(500ms);  // the last ones arrive
  p.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  p.cpu_per_s = (terrain::testing::ProcessCpuSeconds(bridge_pid) - cpu0) / p.seconds;
  p.load = LoadAverage();
  baseline.Record(false);
  p.dds_ms = baseline.latencies_ms();
  for (size_t i = 0; i < cs.size(); ++i) {
    auto l = GridLatencies(*cs[i], skip[i], since);
    p.received += l.size();
    p.bridge_ms.insert(p.bridge_ms.end(), l.begin(), l.end());
  }
  return p;
}

std::string PhaseJson(const Phase& p) {
  const double b50 = Percentile(p.bridge_ms, 0.5), b99 = Percentile(p.bridge_ms, 0.99);
  const double d50 = Percentile(p.dds_ms, 0.5), d99 = Percentile(p.dds_ms, 0.99);
  char line[1024];
  std::snprintf(line, sizeof(line),
                "{\"clients\": %d, \"tiles_written\": %d, \"seconds\": %.2f, "
                "\"ws_messages_received\": %zu, \"ws_expected\": %d, "
                "\"bridge_latency_ms\": {\"p50\": %.3f, \"p99\": %.3f}, "
                "\"dds_reader_latency_ms\": {\"p50\": %.3f, \"p99\": %.3f, \"samples\": %zu}, "
                "\"ratio_p50\": %.2f, \"ratio_p99\": %.2f, \"bridge_cpu_s_per_s\": %.4f, "
                "\"loadavg_1min\": %.2f}",
                p.clients, p.tiles_written, p.seconds, p.received, p.tiles_written * p.clients,
                b50, b99, d50, d99, p.dds_ms.size(), d50 > 0 ? b50 / d50 : 0,
                d99 > 0 ? b99 / d99 : 0, p.cpu_per_s, p.load);
  return line;
}

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("bench_foxglove_bridge",
                           "terrain-foxglove-bridge latency, CPU and memory (JSON).");
  cli.AddFlag("quick", "shorter phases");
  cli.AddFlag("grid-only", "the clients subscribe to /grid only (not /grid_coarse too)");
  cli.AddOption("domain", "ID", "DDS domain id", "144");
  cli.AddOption("rate", "HZ", "tiles written per second", "50");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const bool quick = cli.Flag("quick");
  const int domain = static_cast<int>(cli.GetInt("domain"));
  const double rate = cli.GetDouble("rate");
  const bool grid_only = cli.Flag("grid-only");
  const double latency_s = quick ? 5 : 20, cpu10_s = quick ? 5 : 10, memory_s = quick ? 10 : 30;
  const double cpu0_s = quick ? 3 : 5;
  const std::string bin_dir = [&] {
    std::string self = argv[0];
    const auto slash = self.rfind('/');
    return slash == std::string::npos ? std::string(".") : self.substr(0, slash);
  }();

  terrain::testing::ChildProcess bridge({bin_dir + "/terrain-foxglove-bridge", "--domain",
                                         std::to_string(domain), "--port", "0", "--no-camera",
                                         "--log-level", "warn"});
  if (!bridge.WaitForOutput("terrain-foxglove-bridge ready on port", 30s)) {
    std::cerr << "bridge did not start: " << bridge.ErrorOutput() << "\n";
    return 1;
  }
  const std::string out = bridge.Output();
  const std::string marker = "ready on port ";
  const uint16_t port = static_cast<uint16_t>(std::stoi(out.substr(out.find(marker) + marker.size())));
  const int pid = bridge.pid();

  terrain::transport::DisableIntraprocessDelivery();
  terrain::transport::TransportOptions options;
  options.set_domain_id(domain);
  terrain::transport::Participant writer_participant(options);
  terrain::transport::Participant reader_participant(options);
  TileWriter writer(writer_participant);
  BaselineReader baseline(reader_participant);
  if (!writer.publisher().WaitForSubscribers(2, 20s)) {
    std::cerr << "the bridge and the baseline reader did not match the tile writer\n";
    return 1;
  }
  std::cerr << "[bench_foxglove_bridge] bridge pid " << pid << " port " << port << "\n";
  const long rss_idle_kb = StatusKb(pid, "VmRSS");
  // Fill the map once (every tile key) so the bridge's kept state is full before measuring.
  writer.Run(kMapTiles * kMapTiles / 200.0, 200);
  std::this_thread::sleep_for(1s);
  const long rss_map_kb = StatusKb(pid, "VmRSS");

  // Memory first (from the full map's RSS): one client subscribes to every channel and never
  // reads; its queue fills to the limits, then stream messages are dropped.
  std::vector<std::pair<double, long>> rss;  // [s], [kB]
  bool stuck_closed = false;
  {
    FoxgloveTestClient stuck(port, "foxglove.websocket.v1", /*read=*/false);
    FoxgloveTestClient lister(port);  // reads the advertisements for the stuck client
    lister.WaitForChannel("/grid", 10s);
    std::this_thread::sleep_for(500ms);
    uint32_t sub = 1;
    for (const auto& t : lister.Texts()) {
      if (t.value("op", "") != "advertise") continue;
      for (const auto& ch : t.at("channels")) stuck.Subscribe(sub++, ch.at("id").get<uint32_t>());
    }
    std::cerr << "[bench_foxglove_bridge] the stuck client subscribed to " << sub - 1
              << " channels\n";
    const auto t0 = std::chrono::steady_clock::now();
    std::thread sampler([&] {
      for (int s = 0; s <= static_cast<int>(memory_s); ++s) {
        std::this_thread::sleep_until(t0 + std::chrono::seconds(s));
        rss.emplace_back(s, StatusKb(pid, "VmRSS"));
      }
    });
    writer.Run(memory_s, rate);
    sampler.join();
    stuck_closed = stuck.closed();
  }
  const long hwm_stuck_kb = StatusKb(pid, "VmHWM");
  const double load_memory = LoadAverage();
  std::cerr << "[bench_foxglove_bridge] memory done\n";

  const Phase zero = Measure(pid, port, writer, baseline, 0, cpu0_s, rate, grid_only);
  const Phase one = Measure(pid, port, writer, baseline, 1, latency_s, rate, grid_only);
  std::cerr << "[bench_foxglove_bridge] 1 client done\n";
  const Phase ten = Measure(pid, port, writer, baseline, 10, cpu10_s, rate, grid_only);
  std::cerr << "[bench_foxglove_bridge] 10 clients done\n";
  const long hwm_kb = StatusKb(pid, "VmHWM");
  bridge.Signal(SIGTERM);
  bridge.Wait(10s);

  std::ostringstream json;
  json << "{\n  \"benchmark\": \"foxglove_bridge\",\n"
       << "  \"tile\": {\"cells\": \"" << kTileCells << "x" << kTileCells
       << "\", \"map_tiles\": " << kMapTiles * kMapTiles << ", \"rate_hz\": " << rate << "},\n"
       << "  \"subscriptions\": \"" << (grid_only ? "/grid" : "/grid + /grid_coarse") << "\",\n"
       << "  \"memory_stuck_client\": {\"rss_idle_kb\": " << rss_idle_kb
       << ", \"rss_full_map_kb\": " << rss_map_kb << ", \"rss_kb_per_s\": [";
  for (size_t i = 0; i < rss.size(); ++i) json << (i ? ", " : "") << rss[i].second;
  json << "], \"vm_hwm_kb\": " << hwm_stuck_kb << ", \"seconds\": " << memory_s
       << ", \"stuck_client_closed\": " << (stuck_closed ? "true" : "false")
       << ", \"loadavg_1min\": " << load_memory << "},\n"
       << "  \"zero_clients\": " << PhaseJson(zero) << ",\n"
       << "  \"one_client\": " << PhaseJson(one) << ",\n"
       << "  \"ten_clients\": " << PhaseJson(ten) << ",\n"
       << "  \"vm_hwm_kb_end\": " << hwm_kb << "\n}\n";
  std::cout << json.str();
  return 0;
}
