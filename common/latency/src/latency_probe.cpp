#include "terrain/latency/latency_probe.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>
#include <sstream>

#include "terrain/transport/topics.h"

namespace terrain {
namespace latency {

namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string StatsJson(const StageStats& s) {
  std::ostringstream out;
  out << "{\"n\": " << s.count << ", \"p50_ms\": " << s.p50_ms << ", \"p90_ms\": " << s.p90_ms
      << ", \"p99_ms\": " << s.p99_ms << ", \"max_ms\": " << s.max_ms << ", \"mean_ms\": " << s.mean_ms << "}";
  return out.str();
}

}  // namespace

LatencyProbe::LatencyProbe(transport::Bus& bus, const ProbeOptions& options)
    : options_(options), trace_(NowNs(), options.retention_ns) {
  tiles_ = std::make_unique<transport::Subscriber<msg::grid::GridTile>>(
      bus, transport::topics::kGridTiles, [this](const msg::grid::GridTile& t, const transport::SampleMeta& meta) {
        const int64_t x0 = std::llround(t.origin_x() / t.resolution());
        const int64_t y0 = std::llround(t.origin_y() / t.resolution());
        std::lock_guard<std::mutex> lock(mutex_);
        trace_.OnTile({t.key().x(), t.key().y()}, CellBox{x0, x0 + t.size_x(), y0, y0 + t.size_y()},
                      t.header().stamp_ns(), meta.reception_timestamp_ns);
      });
  if (!options_.stages) return;
  features_ = std::make_unique<transport::Subscriber<msg::blocks::BlockFeatureBatch>>(
      bus, transport::topics::kBlockFeatures,
      [this](const msg::blocks::BlockFeatureBatch& b, const transport::SampleMeta& meta) {
        std::lock_guard<std::mutex> lock(mutex_);
        trace_.OnFeatures({b.region().x(), b.region().y(), b.region().z()}, b.map_version(), b.header().stamp_ns(),
                          meta.reception_timestamp_ns);
      });
  labels_ = std::make_unique<transport::Subscriber<msg::blocks::BlockLabelBatch>>(
      bus, transport::topics::kBlockLabels,
      [this](const msg::blocks::BlockLabelBatch& b, const transport::SampleMeta& meta) {
        std::lock_guard<std::mutex> lock(mutex_);
        trace_.OnLabels({b.region().x(), b.region().y(), b.region().z()}, b.map_version(),
                        meta.reception_timestamp_ns);
      });
  columns_ = std::make_unique<transport::Subscriber<msg::blocks::VoxelColumns>>(
      bus, transport::topics::kVoxelColumns,
      [this](const msg::blocks::VoxelColumns& c, const transport::SampleMeta& meta) {
        const CellBox cells{c.origin_key_x(), int64_t{c.origin_key_x()} + c.size_x(), c.origin_key_y(),
                            int64_t{c.origin_key_y()} + c.size_y()};
        std::lock_guard<std::mutex> lock(mutex_);
        trace_.OnColumns({c.region().x(), c.region().y(), c.region().z()}, cells, c.header().stamp_ns(),
                         meta.reception_timestamp_ns);
      });
  heartbeats_ = std::make_unique<transport::Subscriber<msg::system::Heartbeat>>(
      bus, transport::topics::kHeartbeat, [this](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
        if (h.service() != "terrain-octree") return;
        std::lock_guard<std::mutex> lock(mutex_);
        for (const auto& counter : h.counters()) {
          uint64_t& v = octree_counters_[counter.name()];
          v = std::max<uint64_t>(v, counter.value());
        }
      });
}

LatencySummary LatencyProbe::Summarise(int64_t since_rx_ns) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return trace_.Summarise(since_rx_ns);
}

std::map<std::string, uint64_t> LatencyProbe::OctreeCounters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return octree_counters_;
}

std::string SummaryJson(const LatencySummary& summary, const std::map<std::string, uint64_t>& octree_counters,
                        bool stages) {
  const StageStats& tiles = summary[Stage::kFrameToTile];
  std::ostringstream out;
  out << "{\"tiles\": " << tiles.count << ", \"skipped_older\": " << summary.tiles_skipped_older
      << ", \"p50_ms\": " << tiles.p50_ms << ", \"p90_ms\": " << tiles.p90_ms << ", \"p99_ms\": " << tiles.p99_ms
      << ", \"max_ms\": " << tiles.max_ms << ", \"mean_ms\": " << tiles.mean_ms;
  if (stages) {
    auto counter = [&](const char* name) {
      auto it = octree_counters.find(name);
      return it == octree_counters.end() ? uint64_t{0} : it->second;
    };
    out << ", \"frame_to_labelled_tile\": " << StatsJson(summary[Stage::kFrameToLabelledTile])
        << ", \"labelled_regions_unanswered\": " << summary.regions_unanswered << ", \"stages\": {";
    const Stage order[] = {Stage::kFrameToFeatures, Stage::kFrameToColumns, Stage::kFeaturesToLabels,
                           Stage::kLabelsToLabelledTile, Stage::kColumnsToTile, Stage::kFrameToTile};
    for (size_t i = 0; i < std::size(order); ++i) {
      out << (i ? ", " : "") << "\"" << StageName(order[i]) << "\": " << StatsJson(summary[order[i]]);
    }
    out << "}, \"octree\": {\"frames_received\": " << counter("frames_received")
        << ", \"frames_integrated\": " << counter("frames_integrated")
        << ", \"frames_dropped_buffer_full\": " << counter("frames_dropped_buffer_full")
        << ", \"frames_unpaired\": " << counter("frames_unpaired")
        << ", \"frames_skipped_interval\": " << counter("frames_skipped_interval") << "}";
  }
  out << "}";
  return out.str();
}

}  // namespace latency
}  // namespace terrain
