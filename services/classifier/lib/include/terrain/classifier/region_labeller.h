#pragma once
// The classifier service's incremental labelling of a map that arrives region by region, free
// of DDS (the node feeds it decoded batches and publishes what it returns).
//
//  - Regions: the latest complete state of each region (its blocks), with the classifier's
//    probabilities per block, computed once per state.
//  - Own and halo: the caller says which shards it owns (IsOwnFn). Own regions take part whole;
//    of the others (rt_crf with halo_blocks > 0) only the blocks within halo_blocks (per axis)
//    of an own region take part, read-only: labels at shard borders see the same neighbours as
//    with one replica. Only own regions are returned for publication.
//  - CRF (rt_crf): every change is inferred incrementally (CrfField::Update over the changed
//    blocks; while more input already waits, up to crf_coalesce_max_s, the update waits for it
//    and runs once over the union); once the input has been quiet for settle_s the whole field is inferred from
//    scratch (CrfField::InferAll, as the offline ClassifyMap) and the regions whose labels it
//    changed are returned again, so the settled labels do not depend on arrival order (with
//    republish_probability_changes also those whose probabilities moved). A block that leaves the field
//    (a region that lost blocks, a shard handed back) rebuilds it.
//  - Publication: Process returns the own regions whose labels (or, after a full inference with
//    republish_probability_changes, probabilities) differ from what was last published; MarkPublished records a successful
//    publication (a failed one is returned again with the next change).
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "services/classifier/lib/classifier_options.pb.h"
#include "terrain/classifier/crf.h"
#include "terrain/classifier/features.h"
#include "terrain/classifier/model.h"
#include "terrain/map_types/keys.h"

namespace terrain {
namespace classifier {

// One region's complete current state, as received (samples sorted by BlockKeyLess).
struct RegionBatch {
  map_types::RegionKey region;
  uint32_t shard = 0;
  uint64_t map_version = 0;
  int64_t stamp_ns = 0;  // the batch's header stamp (newest frame in it) [ns], the labels carry it on
  std::vector<BlockSample> samples;
};

// The labels of one own region to publish.
struct RegionLabels {
  map_types::RegionKey region;
  uint32_t shard = 0;
  uint64_t map_version = 0;
  int64_t stamp_ns = 0;         // the stamp of the features these labels answer [ns]
  std::vector<BlockKey> keys;   // the region's blocks, sorted by BlockKeyLess
  std::vector<uint8_t> labels;  // per key
  cv::Mat probabilities;        // keys x classes CV_32F (rt_crf: the CRF's marginals)
};

struct RegionLabellerOptions {
  std::string method = kMethodRtCrf;  // kMethodSvm | kMethodRt | kMethodRtCrf
  int region_size_blocks = 8;         // blocks per region edge (the octree's), >= 1
  int halo_blocks = 0;                // CRF halo of other shards' blocks (per axis), >= 0
  double settle_s = 1.0;              // quiet time before the full inference [s], >= 0
  // After a full inference, also regions whose labels are unchanged but whose probabilities
  // moved (by > 1e-5) are returned; false: only regions with a changed label (or a new state).
  bool republish_probability_changes = false;
  // rt_crf: Process defers the incremental CRF while `backlog` says more input waits, but a
  // change waits at most this long [s]; 0: never defers. >= 0.
  double crf_coalesce_max_s = 0.0;
  CrfOptions crf;                     // inference options (rt_crf)
};

class RegionLabeller {
 public:
  using IsOwnFn = std::function<bool(uint32_t shard)>;
  enum class OfferStatus { kAccepted = 0, kDuplicate };

  struct Step {
    std::vector<RegionLabels> to_publish;  // own regions whose labels changed
    size_t blocks_classified = 0;          // classifier rows computed in this step
    bool ran = false;                      // anything to do (new input, rebuild, settle)
    bool full_inference = false;           // rt_crf: InferAll ran (rebuild, settled, or an update of every block)
    bool crf_deferred = false;             // rt_crf: the CRF waits for the backlog (nothing published)
    InferenceStats crf;                    // rt_crf: the inference of this step
    size_t crf_blocks = 0;                 // rt_crf: blocks in the field
  };

  // What the labeller did since it was made (diagnostics: the node's heartbeat counters,
  // bench_classifier_replicas). A block counts once per inference that included it.
  struct Totals {
    uint64_t incremental_runs = 0;      // rt_crf: CrfField::Update calls
    uint64_t full_runs = 0;             // rt_crf: full inferences (rebuild, settle, every block changed)
    uint64_t deferred = 0;              // rt_crf: cycles whose CRF waited for the backlog
    uint64_t messages = 0;              // rt_crf: BP messages computed, all runs
    uint64_t messages_full = 0;         // rt_crf: of those, in full inferences
    uint64_t nodes_inferred = 0;        // rt_crf: blocks re-inferred, summed over runs
    uint64_t blocks_read_out = 0;       // blocks whose labels were read for the publication check
  };

  // `model` must outlive the labeller and hold `options.method`'s classifier. Throws
  // std::invalid_argument for an unknown method or a region size < 1.
  RegionLabeller(const TerrainModel& model, RegionLabellerOptions options);
  ~RegionLabeller();
  RegionLabeller(const RegionLabeller&) = delete;
  RegionLabeller& operator=(const RegionLabeller&) = delete;

  // Stores the batch as its region's state; kDuplicate (ignored) for the same map_version,
  // shard and block count as held (a transient-local replay).
  OfferStatus Offer(RegionBatch batch);
  // The next Process rebuilds the field and infers it whole (ownership changed).
  void RequestRebuild() { full_rebuild_ = true; }
  // Classifies new blocks, infers, and returns the own regions to publish. Throws what the
  // classifier or the CRF throw (the state is then as before the call, the input kept).
  // `backlog` (optional, rt_crf): asked after the new blocks were classified; true when more
  // input is already waiting, so that the CRF update can wait for it (crf_coalesce_max_s).
  using BacklogFn = std::function<bool()>;
  Step Process(std::chrono::steady_clock::time_point now, const IsOwnFn& is_own,
               const BacklogFn& backlog = nullptr);
  // Records that `labels` (returned by Process) was published.
  void MarkPublished(const RegionLabels& labels);

  size_t region_count() const { return regions_.size(); }
  const Totals& totals() const { return totals_; }
  size_t CountRegions(const IsOwnFn& is_own) const;

 private:
  struct Region {
    uint32_t shard = 0;
    uint64_t map_version = 0;
    int64_t stamp_ns = 0;              // [ns], RegionBatch::stamp_ns
    std::vector<BlockSample> samples;  // sorted by key
    cv::Mat probabilities;             // samples x classes, classifier output
    std::vector<float> no_class;       // per sample: P(no known class), rt_crf with a detector
    std::vector<uint8_t> computed;     // per sample: probabilities row valid
    std::vector<uint8_t> in_field;     // per sample: in the CRF field
    bool new_state = true;             // accepted by Offer, not yet checked for publication
    bool publication_pending = false;  // returned by Process, MarkPublished not yet called
    bool published = false;
    uint64_t published_version = 0;
    std::vector<uint8_t> published_labels;
    cv::Mat published_probabilities;
  };

  std::set<map_types::RegionKey> OwnRegions(const IsOwnFn& is_own) const;
  // Which samples of a region take part (own: all; halo: near one of the `own` regions).
  std::vector<uint8_t> Wanted(const Region& region, const map_types::RegionKey& key,
                              bool own_region, const std::set<map_types::RegionKey>& own) const;
  size_t Classify(const std::vector<std::pair<Region*, size_t>>& rows);
  // The own regions to publish; only those with a new state, a pending publication, a block
  // in `relabelled` (or all, check_all) are read out and compared.
  std::vector<RegionLabels> Changed(bool full_inference, bool check_all,
                                    const std::set<map_types::RegionKey>& relabelled,
                                    const IsOwnFn& is_own);

  const TerrainModel& model_;
  RegionLabellerOptions options_;
  const Classifier* classifier_;
  std::map<map_types::RegionKey, Region> regions_;
  std::unique_ptr<CrfField> field_;
  bool changed_ = false;  // input accepted since the last Process
  bool full_rebuild_ = true;
  bool settle_pending_ = false;
  std::vector<BlockKey> deferred_keys_;  // upserted, not yet inferred (the CRF waits)
  std::chrono::steady_clock::time_point deferred_since_;
  std::chrono::steady_clock::time_point last_change_;
  Totals totals_;
};

}  // namespace classifier
}  // namespace terrain
