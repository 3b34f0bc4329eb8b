#pragma once
// PipelineLatency: the latency trace of the mapping pipeline, from a frame's publication to the
// grid tile that contains it, and per stage. Knows nothing of DDS: LatencyProbe
// (latency_probe.h) feeds it the samples it reads; tests feed it directly.
//
// Every stage stamps what it publishes with the publication time of the newest frame in it (the
// frame's DDS source timestamp): terrain-octree its BlockFeatureBatch and VoxelColumns of a
// region, terrain-classifier its BlockLabelBatch (the stamp of the features it answers),
// terrain-grid its tiles (the newest stamp of the columns that changed them). Latency =
// reception time - stamp, so both clocks must agree: same host, or hosts synchronised
// (chrony / PTP). Samples stamped before `ignore_before_ns` (transient-local history from
// before the trace started) are skipped.
//
// Stages (Stage; every figure in ms):
//   kFrameToTile           a tile whose stamp is newer than that tile's previous one (a frame's
//                          geometry reached the grid)
//   kFrameToLabelledTile   per fresh region state (features of a region stamped newer than its
//                          previous features): the first tile covering that region received
//                          after the classifier's first answer to those features (labels ->
//                          octree -> columns -> grid), minus the features' stamp
//   kFrameToFeatures / kFrameToColumns: fresh features / columns of a region - stamp
//   kFeaturesToLabels      first label batch answering fresh features (region, map_version) -
//                          reception of those features
//   kLabelsToLabelledTile  that tile's reception - the label batch's reception
//   kColumnsToTile         fresh tile reception - reception of the newest columns with its stamp
// Samples republished without a newer frame (a ground-plane change, the CRF's settle pass,
// labels that changed through a neighbour) keep their old stamps and do not count as fresh. A
// frame coalesced with a later one into one publication counts with the later frame's stamp.
//
// Not thread-safe: one caller at a time (LatencyProbe holds a mutex).
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <tuple>
#include <utility>

namespace terrain {
namespace latency {

enum class Stage {
  kFrameToFeatures,
  kFrameToColumns,
  kFeaturesToLabels,
  kLabelsToLabelledTile,
  kColumnsToTile,
  kFrameToTile,
  kFrameToLabelledTile,
};
constexpr int kStageCount = 7;

// snake_case name of a stage, as in the JSON: "frame_to_features", ...
const char* StageName(Stage stage);

// A region of the octree's blocks (BlockFeatureBatch.region, VoxelColumns.region).
using RegionId = std::tuple<int32_t, int32_t, int32_t>;
// A grid tile (GridTile.key).
using TileId = std::pair<int32_t, int32_t>;

// Fine-cell rectangle [x0, x1) x [y0, y1) [grid cells, the grid's integer cell keys].
struct CellBox {
  int64_t x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  bool Overlaps(const CellBox& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
};

// Distribution of one stage's latencies (nearest-rank percentiles; all 0 when count is 0).
struct StageStats {
  size_t count = 0;
  double p50_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0, mean_ms = 0;  // [ms]
};

struct LatencySummary {
  std::array<StageStats, kStageCount> stages;
  uint64_t tiles_skipped_older = 0;  // tiles stamped before the trace started
  size_t regions_unanswered = 0;     // fresh region states still waiting for labels or a tile

  const StageStats& operator[](Stage s) const { return stages[static_cast<size_t>(s)]; }
};

class PipelineLatency {
 public:
  // ignore_before_ns: samples stamped earlier are skipped [ns since the epoch].
  // retention_ns: latencies and bookkeeping received more than this before the newest reception
  // are forgotten, so a live trace runs for days in bounded memory; 0 keeps everything [ns].
  // Throws std::invalid_argument for a negative retention.
  explicit PipelineLatency(int64_t ignore_before_ns, int64_t retention_ns = 0);

  // A region's features: stamped `stamp_ns`, octree version `map_version`, received `rx_ns` [ns].
  void OnFeatures(const RegionId& region, uint64_t map_version, int64_t stamp_ns, int64_t rx_ns);
  // A label batch answering the features (region, map_version), received `rx_ns` [ns].
  void OnLabels(const RegionId& region, uint64_t map_version, int64_t rx_ns);
  // A region's voxel columns, covering `cells`, stamped `stamp_ns`, received `rx_ns` [ns].
  void OnColumns(const RegionId& region, const CellBox& cells, int64_t stamp_ns, int64_t rx_ns);
  // A grid tile covering `cells`, stamped `stamp_ns`, received `rx_ns` [ns].
  void OnTile(const TileId& tile, const CellBox& cells, int64_t stamp_ns, int64_t rx_ns);

  // The stages over the latencies received at or after `since_rx_ns` (0: all retained) [ns].
  LatencySummary Summarise(int64_t since_rx_ns = 0) const;

 private:
  struct Fresh {  // a fresh region state waiting for its labels and then its labelled tile
    int64_t stamp_ns = 0;
    int64_t features_rx_ns = 0;
    int64_t labels_rx_ns = 0;  // 0: no answer yet
  };
  struct Sample {
    int64_t rx_ns;
    double latency_ms;
  };
  void Add(Stage stage, int64_t rx_ns, double latency_ms);
  void Forget(int64_t newest_rx_ns);

  int64_t ignore_before_ns_;
  int64_t retention_ns_;
  std::array<std::deque<Sample>, kStageCount> samples_;
  uint64_t tiles_skipped_older_ = 0;
  std::map<RegionId, int64_t> features_stamp_, columns_stamp_;  // newest stamp per region
  std::map<int64_t, int64_t> columns_rx_by_stamp_;              // stamp -> newest reception
  std::map<RegionId, CellBox> region_cells_;                    // from the columns seen
  std::map<std::pair<RegionId, uint64_t>, Fresh> fresh_;        // (region, map_version)
  std::map<TileId, int64_t> tile_stamp_;
};

}  // namespace latency
}  // namespace terrain
