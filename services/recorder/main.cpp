// terrain-recorder: record the system's DDS traffic into MCAP files and replay it.
//   terrain-recorder record --out run.mcap [--duration S] [--topics LIST] [--compression zstd]
//   terrain-recorder replay run.mcap [--rate X | --max-rate] [--loop] [--start-offset S]
//   terrain-recorder info run.mcap
//   terrain-recorder recover run.mcap
//   terrain-recorder convert run.mcap run_foxglove.mcap   (adds the Foxglove channels)
// See services/recorder/README.md.
#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

#include "services/recorder/recorder_options.pb.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/core/subcommands.h"
#include "terrain/mcap/reader.h"
#include "terrain/recorder/bag_info.h"
#include "terrain/recorder/convert.h"
#include "terrain/recorder/foxglove_channels.h"
#include "terrain/recorder/recorder_node.h"
#include "terrain/recorder/replayer_node.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/service_status.h"

namespace {

using terrain::recorder::RecorderOptions;

std::atomic<int> g_pause_toggles{0};

void OnSigusr1(int) { g_pause_toggles.fetch_add(1); }

void AddCommonOptions(terrain::CommandLine& cli) {
  cli.AddOption("config", "FILE", "options file (terrain.recorder.RecorderOptions, protobuf text)");
  cli.AddOption("domain", "ID", "DDS domain id (default: options, TERRAIN_DDS_DOMAIN or 0)");
  cli.AddFlag("print-config", "print the effective options and exit");
}

// Options: file (or defaults), then the command line; validated once.
RecorderOptions LoadOptions(const terrain::CommandLine& cli) {
  RecorderOptions options;
  std::string source = "defaults";
  if (cli.Has("config")) {
    source = cli.Get("config");
    terrain::config::LoadTextFile(source, &options);
  }
  if (!cli.Has("log-level") && options.has_logging()) {
    terrain::log::SetLevel(terrain::log::ParseLevel(options.logging().level()));
  }
  auto* transport = options.mutable_transport();
  *transport = terrain::transport::WithEnvironmentOverrides(*transport);
  if (cli.Has("domain")) transport->set_domain_id(static_cast<int>(cli.GetInt("domain")));
  if (transport->participant_name().empty()) transport->set_participant_name("terrain-recorder");
  auto* record = options.mutable_record();
  if (cli.Has("compression")) record->set_compression(cli.Get("compression"));
  if (cli.Has("topics")) record->set_topics(cli.Get("topics"));
  if (cli.Has("chunk-size")) record->set_chunk_size_mib(cli.GetDouble("chunk-size"));
  if (cli.Has("split-size")) record->set_split_size_mib(cli.GetDouble("split-size"));
  if (cli.Has("split-duration")) record->set_split_duration_s(cli.GetDouble("split-duration"));
  if (cli.Flag("foxglove")) record->mutable_foxglove()->set_enabled(true);
  if (cli.Has("foxglove-camera")) {
    record->mutable_foxglove()->set_camera_rate_hz(cli.GetDouble("foxglove-camera"));
  }
  auto* replay = options.mutable_replay();
  if (cli.Has("rate")) replay->set_rate(cli.GetDouble("rate"));
  if (cli.Has("qos-map")) replay->set_qos_map(cli.Get("qos-map"));
  if (cli.Has("wait")) replay->set_wait_s(cli.GetDouble("wait"));
  if (cli.Has("wait-subscribers")) replay->set_wait_subscribers(static_cast<uint32_t>(cli.GetInt("wait-subscribers")));
  terrain::config::Validate(options, source + " + command line");
  terrain::mcap::ParseCompression(record->compression());  // throws on an unknown name
  return options;
}

// The status participant is separate from the raw one (a participant must not mix typed and
// raw access to a type; the heartbeat is typed).
struct Service {
  explicit Service(const RecorderOptions& options)
      : participant([&] {
          auto t = options.transport();
          t.set_participant_name(t.participant_name() + "-status");
          return t;
        }()),
        heartbeat(participant, "terrain-recorder", status,
                  std::chrono::milliseconds(static_cast<int64_t>(options.heartbeat_period_s() * 1000))) {}
  terrain::transport::Participant participant;
  terrain::service::ServiceStatus status;
  terrain::service::HeartbeatPublisher heartbeat;
};

terrain::recorder::FoxgloveChannelOptions ToFoxgloveOptions(
    const terrain::recorder::FoxgloveChannelsOptions& o) {
  terrain::recorder::FoxgloveChannelOptions f;
  f.grid = o.grid();
  f.grid_coarse = o.grid_coarse();
  f.coarse_period_s = o.coarse_period_s();
  f.coarse_factor = o.coarse_factor();
  f.plan = o.plan();
  f.tf = o.tf();
  f.log = o.log();
  f.camera_rate_hz = o.camera_rate_hz();
  f.camera_scale = o.camera_scale();
  return f;
}

terrain::mcap::WriterOptions ToWriterOptions(const terrain::recorder::RecordOptions& record) {
  terrain::mcap::WriterOptions w;
  w.compression = terrain::mcap::ParseCompression(record.compression());
  w.zstd_level = record.zstd_level();
  w.chunk_size = static_cast<uint64_t>(record.chunk_size_mib() * 1048576.0);
  w.sync_each_chunk = record.sync_each_chunk();
  w.library = "terrain-recorder " + terrain::VersionString();
  return w;
}

void PrintRecordStats(std::ostream& out, const std::vector<terrain::recorder::ChannelStats>& stats) {
  out << std::left << std::setw(30) << "topic" << std::right << std::setw(10) << "received"
      << std::setw(10) << "written" << std::setw(10) << "dropped" << std::setw(10) << "dds_lost"
      << std::setw(14) << "bytes" << "\n";
  for (const auto& s : stats) {
    out << std::left << std::setw(30) << s.topic << std::right << std::setw(10) << s.received
        << std::setw(10) << s.written << std::setw(10) << s.dropped << std::setw(10) << s.dds_lost
        << std::setw(14) << s.bytes << "\n";
  }
}

int RunRecord(int argc, const char* const* argv) {
  terrain::CommandLine cli("terrain-recorder record",
                           "Records the system's DDS topics (CDR payloads as on the wire) into MCAP.");
  AddCommonOptions(cli);
  cli.AddOption("out", "FILE", "MCAP file to write (with splitting: FILE_000.mcap, FILE_001.mcap, ...)");
  cli.AddOption("duration", "S", "stop after S seconds (default: until SIGINT/SIGTERM)");
  cli.AddOption("topics", "LIST", "comma-separated topic names or globs, e.g. 'terrain/grid_*' (default: all)");
  cli.AddOption("compression", "C", "chunk compression: none, zstd or lz4 (default: options, zstd)");
  cli.AddOption("qos-map", "MAP", "replace QoS profiles, e.g. sensor_stream=sensor_stream_reliable");
  cli.AddOption("chunk-size", "MIB", "write a chunk every MIB mebibytes of records (default: options, 4)");
  cli.AddOption("split-size", "MIB", "start a new file every MIB mebibytes (0: never)");
  cli.AddOption("split-duration", "S", "start a new file every S seconds of recording (0: never)");
  cli.AddFlag("foxglove", "also write the Foxglove channels /grid, /plan, /tf, /log (protobuf; replay ignores them)");
  cli.AddOption("foxglove-camera", "HZ", "with --foxglove: also /camera, downscaled RGB at most HZ (0: none, the default)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const RecorderOptions options = LoadOptions(cli);
  if (cli.Flag("print-config")) {
    std::cout << terrain::config::ToText(options);
    return 0;
  }
  if (!cli.Has("out")) throw std::invalid_argument("missing required option --out");
  const double duration = cli.Has("duration") ? cli.GetDouble("duration") : 0.0;
  if (duration < 0) throw std::invalid_argument("--duration must not be negative");
  terrain::InstallShutdownHandler();

  const auto& record = options.record();
  terrain::recorder::SinkOptions sink;
  sink.writer = ToWriterOptions(record);
  if (record.foxglove().enabled()) {
    sink.deriver = std::make_shared<terrain::recorder::FoxgloveChannels>(ToFoxgloveOptions(record.foxglove()));
  }
  sink.queue_capacity_bytes = static_cast<uint64_t>(record.queue_capacity_mib() * 1048576.0);
  sink.queue_max_messages = record.queue_max_messages();
  sink.split_size_bytes = static_cast<uint64_t>(record.split_size_mib() * 1048576.0);
  sink.split_duration_ns = static_cast<uint64_t>(record.split_duration_s() * 1e9);

  std::map<std::string, std::string> qos_map;
  for (const auto& [from, to] : terrain::recorder::ParsePairs(options.replay().qos_map())) qos_map[from] = to;
  Service service(options);
  terrain::transport::Participant participant(options.transport());
  terrain::recorder::RecorderNode node(participant, cli.Get("out"), sink,
                                       terrain::recorder::TopicFilter(record.topics()), qos_map);
  service.status.SetState(terrain::msg::system::SERVICE_RUNNING);
  std::cout << "RECORDING " << cli.Get("out") << " (" << node.topics().size() << " topics"
            << (sink.deriver ? " + Foxglove channels" : "") << ", domain " << participant.domain_id() << ")"
            << std::endl;
  terrain::log::Info("recorder") << "recording " << node.topics().size() << " topics into "
                                 << cli.Get("out") << " (" << record.compression() << ")";

  const auto start = std::chrono::steady_clock::now();
  auto next_stats = start;
  uint64_t written_before = 0, dropped_before = 0;
  bool error_reported = false;
  while (!terrain::ShutdownRequested()) {
    terrain::WaitForShutdown(std::chrono::milliseconds(100));
    const auto now = std::chrono::steady_clock::now();
    node.UpdateLost();
    uint64_t written = 0, dropped = 0, lost = 0, bytes = 0;
    for (const auto& s : node.sink().Stats()) {
      written += s.written;
      dropped += s.dropped;
      lost += s.dds_lost;
      bytes += s.bytes;
    }
    // `written` can go down: a write error takes back the messages of the chunk that failed.
    if (written > written_before) service.status.CountWork(written - written_before);
    const std::string error = node.sink().error();
    if (!error.empty() && !error_reported) {
      // Recording stops at the first write error (no retry, see recording.h); the service stays
      // up, FAILED with the error in its heartbeat, until it is stopped.
      service.status.ReportError(error);
      service.status.SetState(terrain::msg::system::SERVICE_FAILED);
      terrain::log::Error("recorder") << "recording stopped: " << error;
      error_reported = true;
    }
    if (dropped > dropped_before) {
      service.status.Add("messages_dropped", dropped - dropped_before);
      if (error.empty()) {
        terrain::log::Warn("recorder") << dropped - dropped_before
                                       << " message(s) dropped: the disk is slower than the traffic (queue "
                                       << terrain::recorder::FormatBytes(node.sink().queued_bytes()) << ")";
      }  // after a write error: counted, and in the periodic line below, not logged one by one
    }
    written_before = written;
    dropped_before = dropped;
    service.status.SetQueueDepth(static_cast<uint32_t>(node.sink().queued_messages()));
    if (record.stats_period_s() > 0 && now >= next_stats) {
      next_stats = now + std::chrono::milliseconds(static_cast<int64_t>(record.stats_period_s() * 1000));
      terrain::log::Line line(error.empty() ? terrain::log::Level::kInfo : terrain::log::Level::kError, "recorder");
      line << written << " messages written (" << terrain::recorder::FormatBytes(bytes) << "), " << dropped
           << " dropped" << (error.empty() ? "" : " (recording stopped at a write error)") << ", " << lost
           << " lost by DDS, " << node.MatchedPublishers() << " matched writers";
    }
    if (duration > 0 && now - start >= std::chrono::duration<double>(duration)) break;
  }
  service.status.SetState(terrain::msg::system::SERVICE_STOPPING);
  node.Stop();
  const auto stats = node.sink().Stats();
  uint64_t written = 0, dropped = 0, write_failed = 0, lost = 0, bytes = 0;
  for (const auto& s : stats) {
    written += s.written;
    dropped += s.dropped;
    write_failed += s.write_failed;
    lost += s.dds_lost;
    bytes += s.bytes;
  }
  PrintRecordStats(std::cout, stats);
  std::cout << "recorded " << written << " messages (" << terrain::recorder::FormatBytes(bytes) << ") in "
            << node.sink().Files().size() << " file(s):";
  for (const auto& f : node.sink().Files()) std::cout << " " << f;
  std::cout << "\ndropped " << dropped << " (queue full or write error), lost " << lost
            << " (reported by DDS)" << std::endl;
  if (sink.deriver && sink.deriver->errors() > 0) {
    std::cout << "foxglove channels: " << sink.deriver->errors() << " recorded sample(s) could not be converted"
              << std::endl;
  }
  const std::string error = node.sink().error();
  if (!error.empty()) {
    if (!error_reported) terrain::log::Error("recorder") << "recording stopped: " << error;
    std::cerr << "terrain-recorder record: error: " << error << "\n"
              << "terrain-recorder record: " << write_failed << " message(s) lost to the write error ("
              << dropped << " dropped in all); the file(s) hold the " << written << " messages before it\n";
  } else if (dropped > 0) {
    std::cerr << "terrain-recorder record: error: " << dropped
              << " message(s) dropped (the queue to the disk was full): the recording is incomplete\n";
  }
  // Non-zero whenever the files miss messages the recorder received (DDS losses before it are
  // reported, but not the recorder's failure).
  return dropped > 0 ? 1 : 0;
}

// Pause / resume from SIGUSR1 and from stdin lines: pause, resume, toggle (or an empty line), quit.
class PauseControl {
 public:
  explicit PauseControl(terrain::recorder::ReplayClock& clock) : clock_(clock), thread_([this] { Run(); }) {}
  ~PauseControl() {
    done_.store(true);
    thread_.join();
  }

 private:
  void Apply(bool paused) {
    if (paused == clock_.paused()) return;
    clock_.SetPaused(paused);
    std::cout << (paused ? "PAUSED" : "RESUMED") << std::endl;
  }
  void Run() {
    int toggles_seen = 0;
    bool stdin_open = true;
    std::string line;
    while (!done_.load()) {
      const int toggles = g_pause_toggles.load();
      for (; toggles_seen < toggles; ++toggles_seen) Apply(!clock_.paused());
      if (!stdin_open) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      pollfd fd{0, POLLIN, 0};
      if (poll(&fd, 1, 50) <= 0) continue;
      char buffer[256];
      const ssize_t n = read(0, buffer, sizeof(buffer));
      if (n <= 0) {
        stdin_open = false;  // EOF: keep replaying, SIGUSR1 still works
        continue;
      }
      for (ssize_t i = 0; i < n; ++i) {
        if (buffer[i] != '\n') {
          line += buffer[i];
          continue;
        }
        if (line == "pause" || line == "p") Apply(true);
        else if (line == "resume" || line == "r") Apply(false);
        else if (line == "toggle" || line == "t" || line.empty() || line == " ") Apply(!clock_.paused());
        else if (line == "quit" || line == "q") terrain::RequestShutdown();
        else std::cerr << "terrain-recorder replay: unknown command '" << line << "' (pause, resume, toggle, quit)\n";
        line.clear();
      }
    }
  }
  terrain::recorder::ReplayClock& clock_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

int RunReplay(int argc, const char* const* argv) {
  terrain::CommandLine cli("terrain-recorder replay",
                           "Republishes an MCAP recording on DDS with its original timing.\n"
                           "Pause/resume: SIGUSR1 toggles; or type pause, resume, toggle (empty line) or quit on stdin.");
  AddCommonOptions(cli);
  cli.AllowPositional("FILE", "the MCAP file");
  cli.AddOption("rate", "X", "time factor (2: twice as fast)");
  cli.AddFlag("max-rate", "publish as fast as possible");
  cli.AddFlag("loop", "start over at the end, until stopped");
  cli.AddOption("start-offset", "S", "skip the first S seconds of the recording", "0");
  cli.AddOption("topics", "LIST", "comma-separated topic names or globs (default: every recorded topic)");
  cli.AddOption("qos-map", "MAP", "replace QoS profiles, e.g. sensor_stream=sensor_stream_reliable");
  cli.AddOption("wait", "S", "discovery wait before the first message (default 1)");
  cli.AddOption("wait-subscribers", "N", "wait (up to --wait) until every topic has N subscribers");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const RecorderOptions options = LoadOptions(cli);
  if (cli.Flag("print-config")) {
    std::cout << terrain::config::ToText(options);
    return 0;
  }
  if (cli.positional().size() != 1) throw std::invalid_argument("expected one FILE");
  terrain::InstallShutdownHandler();
  struct sigaction action {};
  action.sa_handler = OnSigusr1;
  sigemptyset(&action.sa_mask);
  sigaction(SIGUSR1, &action, nullptr);

  terrain::recorder::ReplayConfig config;
  config.rate = options.replay().rate();
  config.max_rate = cli.Flag("max-rate");
  config.loop = cli.Flag("loop");
  config.start_offset_s = cli.GetDouble("start-offset");
  config.topics = terrain::recorder::TopicFilter(cli.GetOr("topics", ""));
  for (const auto& [from, to] : terrain::recorder::ParsePairs(options.replay().qos_map())) config.qos_map[from] = to;
  config.wait_s = options.replay().wait_s();
  config.wait_subscribers = options.replay().wait_subscribers();
  config.ack_timeout_s = options.replay().ack_timeout_s();

  Service service(options);
  terrain::transport::Participant participant(options.transport());
  terrain::recorder::Replayer replayer(participant, cli.positional()[0], config);
  service.status.SetState(terrain::msg::system::SERVICE_RUNNING);
  std::cout << "REPLAYING " << cli.positional()[0] << " (" << replayer.topics().size() << " topics, "
            << (config.max_rate ? std::string("max rate") : "rate " + std::to_string(config.rate)) << ")"
            << std::endl;
  terrain::recorder::ReplayStats stats;
  {
    PauseControl control(replayer.clock());
    stats = replayer.Run([] { return terrain::ShutdownRequested(); });
  }
  service.status.CountWork(stats.published);
  std::cout << "replayed " << stats.published << " messages in " << std::fixed << std::setprecision(3)
            << stats.duration_s << " s (" << stats.loops << " pass(es)), " << stats.failed
            << " failed; inter-message delay error mean " << stats.mean_delay_error_s * 1e3 << " ms, max "
            << stats.max_delay_error_s * 1e3 << " ms" << std::endl;
  return stats.failed == 0 ? 0 : 1;
}

int RunInfo(int argc, const char* const* argv) {
  terrain::CommandLine cli("terrain-recorder info", "Describes an MCAP recording (like `ros2 bag info`).");
  cli.AllowPositional("FILE", "the MCAP file");
  cli.AddFlag("fast", "summary only: no full scan (no CRC check, no per-topic sizes)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (cli.positional().size() != 1) throw std::invalid_argument("expected one FILE");
  std::cout << terrain::recorder::FormatBagInfo(
      terrain::recorder::ReadBagInfo(cli.positional()[0], !cli.Flag("fast")));
  return 0;
}

int RunRecover(int argc, const char* const* argv) {
  terrain::CommandLine cli("terrain-recorder recover",
                           "Rebuilds the index and summary of an MCAP file cut short (in place).");
  cli.AllowPositional("FILE", "the MCAP file");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (cli.positional().size() != 1) throw std::invalid_argument("expected one FILE");
  const auto report = terrain::mcap::Recover(cli.positional()[0]);
  if (report.was_complete) {
    std::cout << cli.positional()[0] << ": complete and valid, nothing to recover (" << report.messages
              << " messages in " << report.chunks << " chunks)\n";
    return 0;
  }
  std::cout << cli.positional()[0] << ": recovered " << report.messages << " messages in " << report.chunks
            << " chunks; dropped " << report.bytes_dropped << " of " << report.original_size
            << " bytes after the last intact chunk; rebuilt " << report.message_indexes_rebuilt
            << " message index(es); new size " << report.recovered_size << " bytes\n"
            << "stopped at: " << report.stop_reason << "\n";
  return 0;
}

int RunConvert(int argc, const char* const* argv) {
  terrain::CommandLine cli("terrain-recorder convert",
                           "Writes a copy of a recording with the Foxglove channels added (/grid, /plan, /tf, /log;\n"
                           "/camera with --foxglove-camera), derived from its recorded samples. No DDS. IN is never\n"
                           "modified; OUT appears only when complete.");
  cli.AllowPositional("IN OUT", "the recording and the file to write");
  cli.AddOption("config", "FILE", "options file (terrain.recorder.RecorderOptions; record.foxglove, compression)");
  cli.AddOption("compression", "C", "chunk compression of OUT: none, zstd or lz4 (default: options, zstd)");
  cli.AddOption("chunk-size", "MIB", "write a chunk every MIB mebibytes of records (default: options, 4)");
  cli.AddOption("foxglove-camera", "HZ", "also /camera, downscaled RGB at most HZ of recorded time (0: none, the default)");
  cli.AddFlag("force", "replace OUT if it exists (never IN)");
  cli.AddFlag("quiet", "no progress lines");
  cli.AddFlag("print-config", "print the effective options and exit");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const RecorderOptions options = LoadOptions(cli);
  if (cli.Flag("print-config")) {
    std::cout << terrain::config::ToText(options);
    return 0;
  }
  if (cli.positional().size() != 2) throw std::invalid_argument("expected IN and OUT");
  const std::string in = cli.positional()[0], out = cli.positional()[1];
  terrain::recorder::ConvertOptions convert;
  convert.writer = ToWriterOptions(options.record());
  convert.writer.sync_each_chunk = false;  // a copy: IN stays the original
  convert.overwrite = cli.Flag("force");
  terrain::recorder::FoxgloveChannels channels(ToFoxgloveOptions(options.record().foxglove()));
  const bool quiet = cli.Flag("quiet");
  const auto start = std::chrono::steady_clock::now();
  const auto report = terrain::recorder::ConvertRecording(
      in, out, channels, convert, [&](double fraction, uint64_t messages) {
        if (quiet) return;
        std::cout << "convert: " << std::lround(fraction * 100) << "% of " << in << " (" << messages
                  << " messages, " << std::fixed << std::setprecision(1)
                  << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s)"
                  << std::endl;
      });
  uint64_t derived = 0, derived_bytes = 0;
  for (const auto& [topic, n] : report.derived) derived += n;
  for (const auto& [topic, n] : report.derived_bytes) derived_bytes += n;
  std::cout << "converted " << in << " -> " << out << ": " << report.messages_copied << " recorded messages copied, "
            << derived << " derived (" << terrain::recorder::FormatBytes(derived_bytes) << ")";
  for (const auto& [topic, n] : report.derived) std::cout << " " << topic << " " << n;
  std::cout << "\n";
  if (report.derived_replaced > 0) {
    std::cout << "replaced " << report.derived_replaced << " message(s) of derived channels already in " << in << "\n";
  }
  std::cout << "size " << terrain::recorder::FormatBytes(report.input_bytes) << " -> "
            << terrain::recorder::FormatBytes(report.output_bytes) << std::endl;
  if (report.derive_errors > 0) {
    std::cerr << "terrain-recorder convert: " << report.derive_errors
              << " recorded sample(s) could not be converted (see the warnings)\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const terrain::SubcommandTool tool{
      "terrain-recorder",
      "Records the DDS traffic of the terrain pipeline into MCAP files and replays it.", true};
  const std::vector<terrain::Subcommand> subcommands = {
      {"record", "record topics into an MCAP file", &RunRecord},
      {"replay", "republish a recording with its original timing", &RunReplay},
      {"info", "duration, topics, message counts, rates and sizes of a recording", &RunInfo},
      {"recover", "rebuild the index of a file cut short by a crash", &RunRecover},
      {"convert", "copy a recording with the Foxglove channels added (no DDS)", &RunConvert},
  };
  return terrain::RunSubcommands(tool, subcommands, argc, argv);
}
