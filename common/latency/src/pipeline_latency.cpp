#include "terrain/latency/pipeline_latency.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

namespace terrain {
namespace latency {

namespace {

double Ms(int64_t ns) { return static_cast<double>(ns) * 1e-6; }

// Nearest-rank percentile of sorted values.
double Percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  const size_t rank = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(sorted.size())));
  return sorted[std::min(rank == 0 ? 0 : rank - 1, sorted.size() - 1)];
}

}  // namespace

const char* StageName(Stage stage) {
  switch (stage) {
    case Stage::kFrameToFeatures:
      return "frame_to_features";
    case Stage::kFrameToColumns:
      return "frame_to_columns";
    case Stage::kFeaturesToLabels:
      return "features_to_labels";
    case Stage::kLabelsToLabelledTile:
      return "labels_to_labelled_tile";
    case Stage::kColumnsToTile:
      return "columns_to_tile";
    case Stage::kFrameToTile:
      return "frame_to_tile";
    case Stage::kFrameToLabelledTile:
      return "frame_to_labelled_tile";
  }
  return "unknown";
}

PipelineLatency::PipelineLatency(int64_t ignore_before_ns, int64_t retention_ns)
    : ignore_before_ns_(ignore_before_ns), retention_ns_(retention_ns) {
  if (retention_ns < 0) {
    throw std::invalid_argument("PipelineLatency: retention must be >= 0 ns, got " + std::to_string(retention_ns));
  }
}

void PipelineLatency::Add(Stage stage, int64_t rx_ns, double latency_ms) {
  samples_[static_cast<size_t>(stage)].push_back(Sample{rx_ns, latency_ms});
  Forget(rx_ns);
}

void PipelineLatency::Forget(int64_t newest_rx_ns) {
  if (retention_ns_ == 0) return;
  const int64_t horizon = newest_rx_ns - retention_ns_;
  for (auto& stage : samples_) {
    while (!stage.empty() && stage.front().rx_ns < horizon) stage.pop_front();
  }
  for (auto it = columns_rx_by_stamp_.begin(); it != columns_rx_by_stamp_.end();) {
    it = it->second < horizon ? columns_rx_by_stamp_.erase(it) : std::next(it);
  }
  for (auto it = fresh_.begin(); it != fresh_.end();) {
    it = it->second.features_rx_ns < horizon ? fresh_.erase(it) : std::next(it);
  }
}

void PipelineLatency::OnFeatures(const RegionId& region, uint64_t map_version, int64_t stamp_ns, int64_t rx_ns) {
  if (stamp_ns < ignore_before_ns_) return;
  int64_t& previous = features_stamp_[region];
  if (stamp_ns <= previous) return;  // republished without a newer frame
  previous = stamp_ns;
  // A newer state replaces a waiting older one of the region (keep-last 1 per key).
  for (auto it = fresh_.begin(); it != fresh_.end();) {
    it = it->first.first == region ? fresh_.erase(it) : std::next(it);
  }
  fresh_[{region, map_version}] = Fresh{stamp_ns, rx_ns, 0};
  Add(Stage::kFrameToFeatures, rx_ns, Ms(rx_ns - stamp_ns));
}

void PipelineLatency::OnLabels(const RegionId& region, uint64_t map_version, int64_t rx_ns) {
  auto it = fresh_.find({region, map_version});
  if (it == fresh_.end() || it->second.labels_rx_ns > 0) return;
  it->second.labels_rx_ns = rx_ns;
  Add(Stage::kFeaturesToLabels, rx_ns, Ms(rx_ns - it->second.features_rx_ns));
}

void PipelineLatency::OnColumns(const RegionId& region, const CellBox& cells, int64_t stamp_ns, int64_t rx_ns) {
  region_cells_[region] = cells;
  if (stamp_ns < ignore_before_ns_) return;
  columns_rx_by_stamp_[stamp_ns] = rx_ns;
  int64_t& previous = columns_stamp_[region];
  if (stamp_ns <= previous) return;
  previous = stamp_ns;
  Add(Stage::kFrameToColumns, rx_ns, Ms(rx_ns - stamp_ns));
}

void PipelineLatency::OnTile(const TileId& tile, const CellBox& cells, int64_t stamp_ns, int64_t rx_ns) {
  if (stamp_ns < ignore_before_ns_) {
    ++tiles_skipped_older_;
    return;
  }
  int64_t& previous = tile_stamp_[tile];
  if (stamp_ns > previous) {
    Add(Stage::kFrameToTile, rx_ns, Ms(rx_ns - stamp_ns));
    auto c = columns_rx_by_stamp_.find(stamp_ns);
    if (c != columns_rx_by_stamp_.end()) Add(Stage::kColumnsToTile, rx_ns, Ms(rx_ns - c->second));
    previous = stamp_ns;
  }
  for (auto it = fresh_.begin(); it != fresh_.end();) {
    const Fresh& f = it->second;
    auto region = region_cells_.find(it->first.first);
    if (f.labels_rx_ns > 0 && rx_ns > f.labels_rx_ns && region != region_cells_.end() &&
        region->second.Overlaps(cells)) {
      Add(Stage::kFrameToLabelledTile, rx_ns, Ms(rx_ns - f.stamp_ns));
      Add(Stage::kLabelsToLabelledTile, rx_ns, Ms(rx_ns - f.labels_rx_ns));
      it = fresh_.erase(it);
    } else {
      ++it;
    }
  }
}

LatencySummary PipelineLatency::Summarise(int64_t since_rx_ns) const {
  LatencySummary summary;
  summary.tiles_skipped_older = tiles_skipped_older_;
  summary.regions_unanswered = fresh_.size();
  for (size_t s = 0; s < samples_.size(); ++s) {
    std::vector<double> v;
    for (const Sample& sample : samples_[s]) {
      if (sample.rx_ns >= since_rx_ns) v.push_back(sample.latency_ms);
    }
    StageStats& stats = summary.stages[s];
    stats.count = v.size();
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    stats.p50_ms = Percentile(v, 50);
    stats.p90_ms = Percentile(v, 90);
    stats.p99_ms = Percentile(v, 99);
    stats.max_ms = v.back();
    stats.mean_ms = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  }
  return summary;
}

}  // namespace latency
}  // namespace terrain
