#pragma once
// LatencyProbe: reads the pipeline's stamped topics on a Bus (a DDS Participant, or an
// InProcessBus in tests) and feeds a PipelineLatency (pipeline_latency.h); used by
// `terrain latency` (a live per-stage table, or JSON at the end of a run).
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "terrain/latency/pipeline_latency.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/subscriber.h"
#include "terrain_idl/terrain_blocks.h"
#include "terrain_idl/terrain_grid.h"
#include "terrain_idl/terrain_system.h"

namespace terrain {
namespace latency {

struct ProbeOptions {
  // Also read features, labels, columns and the octree's heartbeats (every stage and
  // frame -> labelled tile); without it only the grid tiles (frame -> tile).
  bool stages = true;
  // Latencies older than this behind the newest are forgotten; 0 keeps all [ns].
  int64_t retention_ns = 0;
};

class LatencyProbe {
 public:
  // Samples stamped before the probe's construction are skipped.
  LatencyProbe(transport::Bus& bus, const ProbeOptions& options);
  LatencyProbe(const LatencyProbe&) = delete;
  LatencyProbe& operator=(const LatencyProbe&) = delete;
  ~LatencyProbe() = default;

  // See PipelineLatency::Summarise.
  LatencySummary Summarise(int64_t since_rx_ns = 0) const;
  // terrain-octree's frame counters from its heartbeats (the largest value seen of each).
  std::map<std::string, uint64_t> OctreeCounters() const;

 private:
  ProbeOptions options_;
  mutable std::mutex mutex_;
  PipelineLatency trace_;
  std::map<std::string, uint64_t> octree_counters_;
  // Declared last: destroyed first, so no callback runs on a half-destroyed probe.
  std::unique_ptr<transport::Subscriber<msg::grid::GridTile>> tiles_;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockFeatureBatch>> features_;
  std::unique_ptr<transport::Subscriber<msg::blocks::BlockLabelBatch>> labels_;
  std::unique_ptr<transport::Subscriber<msg::blocks::VoxelColumns>> columns_;
  std::unique_ptr<transport::Subscriber<msg::system::Heartbeat>> heartbeats_;
};

// The JSON line of `terrain latency --json`: the frame -> tile fields at
// the top level ("tiles", "skipped_older", "p50_ms", ...); with `stages` also
// "frame_to_labelled_tile", "labelled_regions_unanswered", "stages" {...} and "octree" {...}.
std::string SummaryJson(const LatencySummary& summary, const std::map<std::string, uint64_t>& octree_counters,
                        bool stages);

}  // namespace latency
}  // namespace terrain
