// bench_tile_latency: end-to-end latency of the mapping pipeline, from a frame's publication to
// the grid tile that contains it. terrain-octree stamps each region's VoxelColumns with the
// publication time of the newest frame that changed it (the DDS source timestamp of the frame)
// and terrain-grid stamps each tile with the newest stamp of the columns that changed it, so
// latency = tile reception time - tile header stamp. Only tiles stamped after this tool started
// count (transient-local history from before is skipped). Both clocks must agree: same host, or
// hosts synchronised (chrony/PTP).
//   bench_tile_latency [--domain N] [--duration S]   (stops on SIGINT/SIGTERM too) -> JSON
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <mutex>
#include <numeric>
#include <thread>
#include <vector>

#include "terrain/core/command_line.h"
#include "terrain/core/shutdown.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"
#include "terrain_idl/terrain_grid.h"

namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = static_cast<size_t>(std::ceil(p / 100.0 * v.size())) - 1;
  return v[std::min(i, v.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("bench_tile_latency",
                           "Frame-publication-to-grid-tile latency of the running pipeline (JSON).");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  cli.AddOption("duration", "S", "stop after S seconds (0: at SIGINT/SIGTERM)", "0");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::transport::TransportOptions options;
  if (cli.Has("domain")) options.set_domain_id(std::stoi(cli.Get("domain")));
  options = terrain::transport::WithEnvironmentOverrides(options);
  if (cli.Has("domain")) options.set_domain_id(std::stoi(cli.Get("domain")));
  terrain::InstallShutdownHandler();
  const int64_t start_ns = NowNs();
  std::mutex mutex;
  std::vector<double> latencies_ms;
  uint64_t skipped = 0;
  terrain::transport::Participant participant(options);
  terrain::transport::Subscriber<terrain::msg::grid::GridTile> tiles(
      participant, terrain::transport::topics::kGridTiles,
      [&](const terrain::msg::grid::GridTile& t, const terrain::transport::SampleMeta& meta) {
        std::lock_guard<std::mutex> lock(mutex);
        if (t.header().stamp_ns() < start_ns) {
          ++skipped;
          return;
        }
        latencies_ms.push_back(static_cast<double>(meta.reception_timestamp_ns - t.header().stamp_ns()) * 1e-6);
      });
  const double duration = std::stod(cli.Get("duration"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration);
  while (!terrain::ShutdownRequested() && (duration <= 0 || std::chrono::steady_clock::now() < deadline)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::lock_guard<std::mutex> lock(mutex);
  const double mean = latencies_ms.empty()
                          ? 0.0
                          : std::accumulate(latencies_ms.begin(), latencies_ms.end(), 0.0) / latencies_ms.size();
  std::cout << "{\"tiles\": " << latencies_ms.size() << ", \"skipped_older\": " << skipped
            << ", \"p50_ms\": " << Percentile(latencies_ms, 50) << ", \"p90_ms\": " << Percentile(latencies_ms, 90)
            << ", \"p99_ms\": " << Percentile(latencies_ms, 99) << ", \"max_ms\": " << Percentile(latencies_ms, 100)
            << ", \"mean_ms\": " << mean << "}" << std::endl;
  return 0;
}
