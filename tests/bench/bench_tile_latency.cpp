// bench_tile_latency: end-to-end latency of the mapping pipeline, from a frame's publication to
// the grid tile that contains it, and per stage. Every stage stamps what it publishes with the
// publication time of the newest frame in it (the frame's DDS source timestamp): terrain-octree
// its BlockFeatureBatch and VoxelColumns of a region, terrain-classifier its BlockLabelBatch
// (the stamp of the features it answers), terrain-grid its tiles (the newest stamp of the columns
// that changed them). Latency = reception time here - stamp. Both clocks must agree: same host,
// or hosts synchronised (chrony/PTP). Only samples stamped after this tool started count
// (transient-local history from before is skipped).
//
// Measured (JSON, every figure in ms; p50 / p90 / p99 / max / mean and a count; all but
// frame_to_tile need --stages):
//   frame_to_tile          a tile whose stamp is newer than the previous one of that tile (a
//                          frame's geometry reached the grid; the tool's original figure)
//   frame_to_labelled_tile per fresh region state (features of a region whose stamp is newer than
//                          its previous features'): the first tile covering that region received
//                          after the classifier's first answer to those features (labels ->
//                          octree -> columns -> grid), minus the features' stamp
//   stage frame_to_features / frame_to_columns: fresh features / columns of a region (stamp
//                          newer than the region's previous one) - stamp
//   stage features_to_labels: first label batch answering fresh features (region, map_version)
//                          - reception of those features
//   stage labels_to_labelled_tile: that tile's reception - the label batch's reception
//   stage columns_to_tile: fresh tile reception - reception of the newest columns with its stamp
// Samples that are republished without a newer frame (a ground-plane change, the CRF's settle
// pass, labels that changed through a neighbour) keep their old stamps and do not count as
// fresh. A frame coalesced with a later one into one publication counts with the later frame's
// stamp (its own latency is longer by the frames between).
// The octree's heartbeat gives frames_integrated / frames_dropped_buffer_full / frames_received
// (largest values seen).
//   bench_tile_latency [--domain N] [--duration S] [--stages]   (stops on SIGINT/SIGTERM) -> JSON
// Without --stages only the tiles are read (frame_to_tile, the top-level fields).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "terrain/core/command_line.h"
#include "terrain/core/shutdown.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"
#include "terrain_idl/terrain_blocks.h"
#include "terrain_idl/terrain_grid.h"
#include "terrain_idl/terrain_system.h"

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

std::string Stats(const std::vector<double>& v) {
  const double mean = v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  std::ostringstream s;
  s << "{\"n\": " << v.size() << ", \"p50_ms\": " << Percentile(v, 50) << ", \"p90_ms\": " << Percentile(v, 90)
    << ", \"p99_ms\": " << Percentile(v, 99) << ", \"max_ms\": " << Percentile(v, 100) << ", \"mean_ms\": " << mean
    << "}";
  return s.str();
}

double Ms(int64_t ns) { return static_cast<double>(ns) * 1e-6; }

using Key3 = std::tuple<int32_t, int32_t, int32_t>;
using Key2 = std::pair<int32_t, int32_t>;

// Fine-cell rectangle [x0, x1) x [y0, y1) of a region's columns.
struct CellBox {
  int64_t x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  bool Overlaps(const CellBox& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
};

// A fresh region state waiting for its labels and then its labelled tile.
struct Fresh {
  int64_t stamp_ns = 0;
  int64_t features_rx_ns = 0;
  int64_t labels_rx_ns = 0;  // 0: no answer yet
};

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("bench_tile_latency",
                           "Frame-publication-to-grid-tile latency of the running pipeline, per stage (JSON).");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  cli.AddOption("duration", "S", "stop after S seconds (0: at SIGINT/SIGTERM)", "0");
  cli.AddFlag("stages", "also the stages and frame_to_labelled_tile (subscribes to features, labels, columns and "
                        "heartbeats too)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::transport::TransportOptions options;
  if (cli.Has("domain")) options.set_domain_id(std::stoi(cli.Get("domain")));
  options = terrain::transport::WithEnvironmentOverrides(options);
  if (cli.Has("domain")) options.set_domain_id(std::stoi(cli.Get("domain")));
  const bool stages = cli.Flag("stages");
  terrain::InstallShutdownHandler();
  const int64_t start_ns = NowNs();
  std::mutex mutex;
  std::vector<double> frame_to_tile, frame_to_labelled_tile, frame_to_features, frame_to_columns,
      features_to_labels, labels_to_tile, columns_to_tile;
  uint64_t skipped = 0;
  std::map<Key3, int64_t> features_stamp, columns_stamp;  // newest stamp per region
  std::map<int64_t, int64_t> columns_rx_by_stamp;             // stamp -> newest reception
  std::map<Key3, CellBox> region_cells;                       // from the columns seen
  std::map<std::pair<Key3, uint64_t>, Fresh> fresh;           // (region, map_version)
  std::map<Key2, int64_t> tile_stamp;
  std::map<std::string, uint64_t> octree_counters;

  terrain::transport::Participant participant(options);
  terrain::transport::Subscriber<terrain::msg::grid::GridTile> tiles(
      participant, terrain::transport::topics::kGridTiles,
      [&](const terrain::msg::grid::GridTile& t, const terrain::transport::SampleMeta& meta) {
        std::lock_guard<std::mutex> lock(mutex);
        const int64_t stamp = t.header().stamp_ns();
        const int64_t rx = meta.reception_timestamp_ns;
        if (stamp < start_ns) {
          ++skipped;
          return;
        }
        int64_t& previous = tile_stamp[{t.key().x(), t.key().y()}];
        if (stamp > previous) {
          frame_to_tile.push_back(Ms(rx - stamp));
          auto c = columns_rx_by_stamp.find(stamp);
          if (c != columns_rx_by_stamp.end()) columns_to_tile.push_back(Ms(rx - c->second));
          previous = stamp;
        }
        if (!stages) return;
        const CellBox tile{std::llround(t.origin_x() / t.resolution()),
                           std::llround(t.origin_x() / t.resolution()) + t.size_x(),
                           std::llround(t.origin_y() / t.resolution()),
                           std::llround(t.origin_y() / t.resolution()) + t.size_y()};
        for (auto it = fresh.begin(); it != fresh.end();) {
          const Fresh& f = it->second;
          auto cells = region_cells.find(it->first.first);
          if (f.labels_rx_ns > 0 && rx > f.labels_rx_ns && cells != region_cells.end() &&
              cells->second.Overlaps(tile)) {
            frame_to_labelled_tile.push_back(Ms(rx - f.stamp_ns));
            labels_to_tile.push_back(Ms(rx - f.labels_rx_ns));
            it = fresh.erase(it);
          } else {
            ++it;
          }
        }
      });
  std::unique_ptr<terrain::transport::Subscriber<terrain::msg::blocks::BlockFeatureBatch>> features;
  std::unique_ptr<terrain::transport::Subscriber<terrain::msg::blocks::BlockLabelBatch>> labels;
  std::unique_ptr<terrain::transport::Subscriber<terrain::msg::blocks::VoxelColumns>> columns;
  std::unique_ptr<terrain::transport::Subscriber<terrain::msg::system::Heartbeat>> heartbeats;
  if (stages) {
    features = std::make_unique<terrain::transport::Subscriber<terrain::msg::blocks::BlockFeatureBatch>>(
        participant, terrain::transport::topics::kBlockFeatures,
        [&](const terrain::msg::blocks::BlockFeatureBatch& b, const terrain::transport::SampleMeta& meta) {
          std::lock_guard<std::mutex> lock(mutex);
          const int64_t stamp = b.header().stamp_ns();
          if (stamp < start_ns) return;
          const Key3 r{b.region().x(), b.region().y(), b.region().z()};
          int64_t& previous = features_stamp[r];
          if (stamp <= previous) return;  // republished without a newer frame
          previous = stamp;
          frame_to_features.push_back(Ms(meta.reception_timestamp_ns - stamp));
          // A newer state replaces a waiting older one of the region (keep-last 1 per key).
          for (auto it = fresh.begin(); it != fresh.end();) {
            it = it->first.first == r ? fresh.erase(it) : std::next(it);
          }
          fresh[{r, b.map_version()}] = Fresh{stamp, meta.reception_timestamp_ns, 0};
        });
    labels = std::make_unique<terrain::transport::Subscriber<terrain::msg::blocks::BlockLabelBatch>>(
        participant, terrain::transport::topics::kBlockLabels,
        [&](const terrain::msg::blocks::BlockLabelBatch& b, const terrain::transport::SampleMeta& meta) {
          std::lock_guard<std::mutex> lock(mutex);
          auto it = fresh.find({Key3{b.region().x(), b.region().y(), b.region().z()}, b.map_version()});
          if (it == fresh.end() || it->second.labels_rx_ns > 0) return;
          it->second.labels_rx_ns = meta.reception_timestamp_ns;
          features_to_labels.push_back(Ms(meta.reception_timestamp_ns - it->second.features_rx_ns));
        });
    columns = std::make_unique<terrain::transport::Subscriber<terrain::msg::blocks::VoxelColumns>>(
        participant, terrain::transport::topics::kVoxelColumns,
        [&](const terrain::msg::blocks::VoxelColumns& c, const terrain::transport::SampleMeta& meta) {
          std::lock_guard<std::mutex> lock(mutex);
          const Key3 r{c.region().x(), c.region().y(), c.region().z()};
          region_cells[r] = CellBox{c.origin_key_x(), int64_t{c.origin_key_x()} + c.size_x(), c.origin_key_y(),
                                    int64_t{c.origin_key_y()} + c.size_y()};
          const int64_t stamp = c.header().stamp_ns();
          if (stamp < start_ns) return;
          columns_rx_by_stamp[stamp] = meta.reception_timestamp_ns;
          int64_t& previous = columns_stamp[r];
          if (stamp <= previous) return;
          previous = stamp;
          frame_to_columns.push_back(Ms(meta.reception_timestamp_ns - stamp));
        });
    heartbeats = std::make_unique<terrain::transport::Subscriber<terrain::msg::system::Heartbeat>>(
        participant, terrain::transport::topics::kHeartbeat,
        [&](const terrain::msg::system::Heartbeat& h, const terrain::transport::SampleMeta&) {
          if (h.service() != "terrain-octree") return;
          std::lock_guard<std::mutex> lock(mutex);
          for (const auto& counter : h.counters()) {
            uint64_t& v = octree_counters[counter.name()];
            v = std::max<uint64_t>(v, counter.value());
          }
        });
  }
  const double duration = std::stod(cli.Get("duration"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration);
  while (!terrain::ShutdownRequested() && (duration <= 0 || std::chrono::steady_clock::now() < deadline)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::lock_guard<std::mutex> lock(mutex);
  // The original summary fields first (tests/system/robot_workstation_test.sh prints them).
  const double mean = frame_to_tile.empty()
                          ? 0.0
                          : std::accumulate(frame_to_tile.begin(), frame_to_tile.end(), 0.0) / frame_to_tile.size();
  std::cout << "{\"tiles\": " << frame_to_tile.size() << ", \"skipped_older\": " << skipped
            << ", \"p50_ms\": " << Percentile(frame_to_tile, 50) << ", \"p90_ms\": " << Percentile(frame_to_tile, 90)
            << ", \"p99_ms\": " << Percentile(frame_to_tile, 99) << ", \"max_ms\": " << Percentile(frame_to_tile, 100)
            << ", \"mean_ms\": " << mean;
  if (stages) {
    auto counter = [&](const char* name) {
      auto it = octree_counters.find(name);
      return it == octree_counters.end() ? uint64_t{0} : it->second;
    };
    std::cout << ", \"frame_to_labelled_tile\": " << Stats(frame_to_labelled_tile)
              << ", \"labelled_regions_unanswered\": " << fresh.size() << ", \"stages\": {\"frame_to_features\": "
              << Stats(frame_to_features) << ", \"frame_to_columns\": " << Stats(frame_to_columns)
              << ", \"features_to_labels\": " << Stats(features_to_labels)
              << ", \"labels_to_labelled_tile\": " << Stats(labels_to_tile)
              << ", \"columns_to_tile\": " << Stats(columns_to_tile) << ", \"frame_to_tile\": " << Stats(frame_to_tile)
              << "}, \"octree\": {\"frames_received\": " << counter("frames_received")
              << ", \"frames_integrated\": " << counter("frames_integrated")
              << ", \"frames_dropped_buffer_full\": " << counter("frames_dropped_buffer_full")
              << ", \"frames_unpaired\": " << counter("frames_unpaired") << "}";
  }
  std::cout << "}" << std::endl;
  return 0;
}
