// bench_recorder: MCAP writer throughput (1 KB and 1 MiB messages, chunked, uncompressed and
// zstd), end-to-end DDS recording (terrain-recorder-peer floods reliable frames into an
// in-process RecorderNode; every message must arrive) and replay timing error. Prints JSON.
//   build/bin/bench_recorder [--dir /tmp] [--seed N]
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>
#include <sstream>
#include <thread>

#include "terrain/core/command_line.h"
#include "terrain/mcap/reader.h"
#include "terrain/mcap/writer.h"
#include "terrain/recorder/recorder_node.h"
#include "terrain/recorder/replayer_node.h"
#include "terrain/testing/process.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace mcap = terrain::mcap;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Writer only: `count` messages of `size` bytes (seeded, moderately compressible).
std::string WriterCase(const std::string& dir, size_t size, size_t count, mcap::Compression compression,
                       uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<uint8_t> payload(size);
  for (auto& b : payload) b = static_cast<uint8_t>(rng() % 16);
  const std::string path = dir + "/bench_recorder_writer.mcap";
  mcap::WriterOptions options;
  options.compression = compression;
  const auto start = Clock::now();
  {
    mcap::Writer writer(path, options);
    const uint16_t schema = writer.AddSchema("terrain::msg::sensor::RgbdFrame", "omgidl", "struct RgbdFrame {};");
    const uint16_t channel = writer.AddChannel(schema, "terrain/frames", "cdr", {});
    for (size_t i = 0; i < count; ++i) {
      payload[i % size] = static_cast<uint8_t>(i);
      writer.Write({channel, static_cast<uint32_t>(i), 1000 + i, 1000 + i, payload.data(), payload.size()});
    }
    writer.Close();
  }
  const double s = Seconds(start, Clock::now());
  mcap::Reader reader(path);
  const uint64_t file_size = reader.file_size();
  const auto vstart = Clock::now();
  reader.Validate();
  const double vs = Seconds(vstart, Clock::now());
  std::remove(path.c_str());
  std::ostringstream out;
  out << "{\"message_bytes\":" << size << ",\"messages\":" << count << ",\"compression\":\""
      << (compression == mcap::Compression::kNone ? "none" : mcap::CompressionName(compression))
      << "\",\"chunk_bytes\":" << options.chunk_size << ",\"seconds\":" << s
      << ",\"MB_per_s\":" << size * count / s / 1e6 << ",\"msgs_per_s\":" << count / s
      << ",\"file_bytes\":" << file_size << ",\"validate_MB_per_s\":" << size * count / vs / 1e6 << "}";
  return out.str();
}

// Peer floods `count` reliable frames of `size` bytes; an in-process recorder writes them.
std::string DdsCase(const std::string& dir, size_t size, size_t count, int domain) {
  const std::string path = dir + "/bench_recorder_dds.mcap";
  terrain::transport::TransportOptions transport;
  transport.set_domain_id(domain);
  terrain::transport::Participant participant(transport);
  terrain::recorder::SinkOptions sink;
  sink.writer.compression = mcap::Compression::kNone;
  auto node = std::make_unique<terrain::recorder::RecorderNode>(
      participant, path, sink, terrain::recorder::TopicFilter("terrain/frames"),
      std::map<std::string, std::string>{{"sensor_stream", "sensor_stream_reliable"}});
  terrain::testing::ChildProcess peer({terrain::testing::BinDir() + "/../tests/terrain-recorder-peer", "flood",
                                       "--domain", std::to_string(domain), "--count", std::to_string(count),
                                       "--bytes", std::to_string(size)});
  const bool done = peer.WaitForOutput("DONE", std::chrono::seconds(300));
  // The peer's time covers writing until every sample was acknowledged by the recorder.
  const std::string out = peer.Output();
  double peer_seconds = 0;
  const auto at = out.find("PUBLISHED ");
  if (at != std::string::npos) {
    std::istringstream in(out.substr(at + 10));
    size_t n;
    in >> n >> peer_seconds;
  }
  node->Stop();
  uint64_t written = 0, dropped = 0, lost = 0, received = 0;
  for (const auto& s : node->sink().Stats()) {
    written += s.written;
    dropped += s.dropped;
    lost += s.dds_lost;
    received += s.received;
  }
  node.reset();
  std::remove(path.c_str());
  std::ostringstream json;
  json << "{\"message_bytes\":" << size << ",\"published\":" << count << ",\"received\":" << received
       << ",\"written\":" << written << ",\"dropped\":" << dropped << ",\"dds_lost\":" << lost
       << ",\"completed\":" << (done ? "true" : "false") << ",\"seconds\":" << peer_seconds
       << ",\"MB_per_s\":" << (peer_seconds > 0 ? size * written / peer_seconds / 1e6 : 0)
       << ",\"msgs_per_s\":" << (peer_seconds > 0 ? written / peer_seconds : 0) << "}";
  return json.str();
}

// Replay of 300 messages recorded 10 ms apart, at rate 1 and rate 4.
std::string ReplayCase(const std::string& dir, int domain, double rate) {
  const std::string path = dir + "/bench_recorder_replay.mcap";
  {
    mcap::Writer writer(path);
    const uint16_t schema = writer.AddSchema("terrain::msg::slam::CameraPose", "omgidl", "");
    const uint16_t channel = writer.AddChannel(schema, "terrain/camera_pose", "cdr", {{"qos_profile", "pose_stream"}});
    std::vector<uint8_t> payload(1024, 0);
    payload[1] = 1;  // CDR_LE encapsulation
    for (uint32_t i = 0; i < 300; ++i) {
      writer.Write({channel, i, 1000000000ull + i * 10000000ull, 0, payload.data(), payload.size()});
    }
  }
  terrain::transport::TransportOptions transport;
  transport.set_domain_id(domain);
  terrain::transport::Participant participant(transport);
  terrain::recorder::ReplayConfig config;
  config.rate = rate;
  config.wait_s = 0;
  config.ack_timeout_s = 1;
  terrain::recorder::Replayer replayer(participant, path, config);
  const terrain::recorder::ReplayStats stats = replayer.Run([] { return false; });
  std::remove(path.c_str());
  std::ostringstream json;
  json << "{\"rate\":" << rate << ",\"messages\":" << stats.published << ",\"intended_delay_ms\":" << 10.0 / rate
       << ",\"mean_abs_delay_error_ms\":" << stats.mean_delay_error_s * 1e3
       << ",\"max_abs_delay_error_ms\":" << stats.max_delay_error_s * 1e3 << ",\"seconds\":" << stats.duration_s
       << "}";
  return json.str();
}

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("bench_recorder", "MCAP writer, DDS recording and replay timing benchmark (JSON).");
  cli.AddOption("dir", "DIR", "directory for the temporary files", "/tmp");
  cli.AddOption("seed", "N", "payload seed", "1");
  cli.AddOption("domain", "ID", "DDS domain id", "129");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const std::string dir = cli.Get("dir");
  const auto seed = static_cast<uint64_t>(cli.GetInt("seed"));
  const int domain = static_cast<int>(cli.GetInt("domain"));
  try {
    std::cout << "{\n  \"writer\": [\n";
    std::cout << "    " << WriterCase(dir, 1000, 200000, mcap::Compression::kNone, seed) << ",\n";
    std::cout << "    " << WriterCase(dir, 1000, 200000, mcap::Compression::kZstd, seed) << ",\n";
    std::cout << "    " << WriterCase(dir, 1 << 20, 512, mcap::Compression::kNone, seed) << ",\n";
    std::cout << "    " << WriterCase(dir, 1 << 20, 512, mcap::Compression::kZstd, seed) << "\n  ],\n";
    std::cout << "  \"dds_recording\": [\n";
    std::cout << "    " << DdsCase(dir, 1000, 20000, domain) << ",\n";
    std::cout << "    " << DdsCase(dir, 1 << 20, 300, domain) << "\n  ],\n";
    std::cout << "  \"replay_timing\": [\n";
    std::cout << "    " << ReplayCase(dir, domain, 1.0) << ",\n";
    std::cout << "    " << ReplayCase(dir, domain, 4.0) << "\n  ]\n}\n";
  } catch (const std::exception& e) {
    std::cerr << "bench_recorder: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
