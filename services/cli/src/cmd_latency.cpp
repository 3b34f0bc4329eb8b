// terrain latency: where the time goes between a frame's publication and the labelled grid tile
// that contains it, live, per stage (common/latency/pipeline_latency.h defines the stages). Every
// --period seconds a table of the last --window seconds; at the end (--duration, Ctrl-C) the
// whole run, or with --json one JSON line (tests/bench/bench_pipeline_latency.sh and
// tests/system/robot_workstation_test.sh read it).
#include <chrono>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <ostream>
#include <thread>

#include "subcommands.h"
#include "terrain/core/command_line.h"
#include "terrain/core/shutdown.h"
#include "terrain/latency/latency_probe.h"
#include "terrain/transport/participant.h"

namespace terrain {
namespace cli {

namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void PrintTable(std::ostream& out, const latency::LatencySummary& s, const std::string& title) {
  out << title << "\n"
      << std::left << std::setw(26) << "STAGE" << std::right << std::setw(7) << "N" << std::setw(10) << "P50 ms"
      << std::setw(10) << "P90 ms" << std::setw(10) << "P99 ms" << std::setw(10) << "MAX ms" << "\n";
  const latency::Stage order[] = {latency::Stage::kFrameToColumns,       latency::Stage::kColumnsToTile,
                                  latency::Stage::kFrameToTile,          latency::Stage::kFrameToFeatures,
                                  latency::Stage::kFeaturesToLabels,     latency::Stage::kLabelsToLabelledTile,
                                  latency::Stage::kFrameToLabelledTile};
  for (latency::Stage stage : order) {
    const latency::StageStats& st = s[stage];
    out << std::left << std::setw(26) << latency::StageName(stage) << std::right << std::setw(7) << st.count
        << std::fixed << std::setprecision(1) << std::setw(10) << st.p50_ms << std::setw(10) << st.p90_ms
        << std::setw(10) << st.p99_ms << std::setw(10) << st.max_ms << "\n";
  }
  out << s.regions_unanswered << " region state(s) waiting for labels or their tile\n" << std::flush;
}

}  // namespace

int RunLatency(int argc, const char* const* argv) {
  CommandLine cli(argv[0],
                  "Frame -> labelled tile latency of the running pipeline, per stage, live (the stages' stamps; "
                  "clocks of the hosts must agree).");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  cli.AddOption("period", "S", "print the table every S seconds; 0: only at the end [s]", "5");
  cli.AddOption("window", "S", "the periodic table covers the last S seconds [s]", "30");
  cli.AddOption("duration", "S", "stop after S seconds; 0: at Ctrl-C / SIGTERM [s]", "0");
  cli.AddFlag("json", "at the end print one JSON line of the whole run (tables go to stderr)");
  cli.AddFlag("tiles-only", "read only the grid tiles (frame -> tile), not features, labels and columns");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const double period = cli.GetDouble("period"), window = cli.GetDouble("window"),
               duration = cli.GetDouble("duration");
  if (period < 0 || window <= 0 || duration < 0) {
    std::cerr << "terrain latency: --period and --duration must be >= 0 and --window > 0\n";
    return 2;
  }
  const bool json = cli.Flag("json");
  transport::TransportOptions options = transport::WithEnvironmentOverrides({});
  if (cli.Has("domain")) options.set_domain_id(static_cast<int>(cli.GetInt("domain")));
  InstallShutdownHandler();
  transport::Participant participant(options);
  latency::ProbeOptions probe_options;
  probe_options.stages = !cli.Flag("tiles-only");
  // The end-of-run figures cover the whole run; otherwise only the window is kept.
  probe_options.retention_ns = json || period == 0 ? 0 : static_cast<int64_t>(window * 1e9);
  latency::LatencyProbe probe(participant, probe_options);
  std::ostream& tables = json ? std::cerr : std::cout;
  const auto start = std::chrono::steady_clock::now();
  auto next_table = start + std::chrono::duration<double>(period);
  while (!ShutdownRequested() &&
         (duration <= 0 || std::chrono::steady_clock::now() - start < std::chrono::duration<double>(duration))) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (period > 0 && std::chrono::steady_clock::now() >= next_table) {
      next_table += std::chrono::duration<double>(period);
      PrintTable(tables, probe.Summarise(NowNs() - static_cast<int64_t>(window * 1e9)),
                 "last " + std::to_string(static_cast<int>(window)) + " s, domain " +
                     std::to_string(participant.domain_id()) + ":");
    }
  }
  const latency::LatencySummary all = probe.Summarise();
  if (json) {
    std::cout << latency::SummaryJson(all, probe.OctreeCounters(), probe_options.stages) << std::endl;
  } else {
    PrintTable(tables, all, period == 0 ? "the whole run:" : "the last " + std::to_string(static_cast<int>(window)) + " s:");
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
