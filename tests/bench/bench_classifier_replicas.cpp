// Throughput of terrain-classifier over real DDS with 1 and 2 replicas: a seeded
// synthetic 20 m x 20 m map (111 x 111 blocks of 18 cm x 2 layers, regions of 8^3 blocks)
// is published as BlockFeatureBatch samples; replicas run as separate processes; the time
// from the first feature sample until every region is answered gives blocks/s. Prints JSON.
// The baseline, measured in the same run on the same map and model: the library's
// ClassifyMap (what `terrain classify` runs; one thread, wall time, best of --repeats), and
// "service_vs_library" = the replicas' blocks/s (first answer) over the library's (and the same
// ratio of CPU seconds, which a loaded machine disturbs less). Each
// replica process's CPU during the run (utime + stime from /proc/PID/stat from the first
// feature sample until it is stopped, so without start-up and model loading [s]) is reported
// beside its time, and its work counters from its last heartbeat (CRF runs and messages; the
// library's CRF messages for comparison).
//   bench_classifier_replicas [--method rt_crf] [--trees 200] [--domain 79]
// TERRAIN_BIN_DIR must point at the directory of terrain-classifier (default build/bin).
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <numeric>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "terrain/classifier/model.h"
#include "terrain/classifier/synthetic.h"
#include "terrain/classifier_node/conversions.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"

namespace {

namespace tc = terrain::classifier;
using Clock = std::chrono::steady_clock;
using terrain::classifier_node::RegionKeyLess;

tc::SyntheticMapOptions MapOptions(uint64_t seed, int n, int layers) {
  tc::SyntheticMapOptions o;
  o.seed = seed;
  o.nx = n;
  o.ny = n;
  o.layers = layers;
  o.patches = n * n / 40;
  return o;
}

struct Run {
  double first_answer_s = 0;  // until every region has a label batch [s]
  double settled_s = 0;       // until the last label batch (CRF settled) [s]
  size_t label_samples = 0;
  std::vector<double> cpu_s;  // per replica process: utime + stime until it was stopped [s]
  nlohmann::json work;        // per replica process: its work counters at the end
};


}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("bench_classifier_replicas",
                           "Blocks/s of terrain-classifier with 1 and 2 replicas over DDS (JSON).");
  cli.AddOption("method", "NAME", "svm, rt or rt_crf", "rt_crf");
  cli.AddOption("trees", "N", "Random Trees of the model", "200");
  cli.AddOption("domain", "ID", "DDS domain", "79");
  cli.AddOption("repeats", "N", "runs per replica count (the best is reported)", "2");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::log::SetLevel(terrain::log::Level::kWarn);
  const std::string method = cli.Get("method");
  const int domain = static_cast<int>(cli.GetInt("domain"));

  tc::ClassifierOptions options;
  options.set_seed(7);
  options.mutable_random_trees()->set_trees(static_cast<int>(cli.GetInt("trees")));
  options.set_svm_max_samples(3000);
  options.set_progress_period(0);
  const std::vector<std::vector<tc::BlockSample>> training = {
      tc::MakeSyntheticMap(MapOptions(11, 40, 2)), tc::MakeSyntheticMap(MapOptions(12, 40, 2))};
  const tc::TerrainModel model = tc::TrainModel(training, options);
  const std::string model_dir =
      (std::filesystem::temp_directory_path() / ("bench_classifier_replicas_" + std::to_string(::getpid()))).string();
  tc::SaveModel(model, model_dir);

  const std::vector<tc::BlockSample> map = tc::MakeSyntheticMap(MapOptions(99, 111, 2));
  auto batches = terrain::classifier_node::ToBatches(map, 8, 1, 0.18, 0);
  const double blocks = static_cast<double>(map.size());

  // The library baseline: the whole map at once, as `terrain classify` does.
  double library_s = 0, library_cpu_s = 0;
  tc::InferenceStats library_crf;
  for (int repeat = 0; repeat < cli.GetInt("repeats"); ++repeat) {
    const double cpu0 = terrain::testing::ProcessCpuSeconds(static_cast<int>(::getpid()));
    const auto t0 = Clock::now();
    const tc::MapClassification c = tc::ClassifyMap(model, map, method, model.options.crf());
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cpu = terrain::testing::ProcessCpuSeconds(static_cast<int>(::getpid())) - cpu0;
    if (c.labels.size() != map.size()) {
      std::cerr << "ClassifyMap labelled " << c.labels.size() << " of " << map.size() << " blocks\n";
      return 1;
    }
    library_crf = c.crf;
    if (library_s == 0 || s < library_s) library_s = s;
    if (library_cpu_s == 0 || cpu < library_cpu_s) library_cpu_s = cpu;
  }

  terrain::transport::TransportOptions transport;
  transport.set_domain_id(domain);
  terrain::transport::Participant participant(transport);
  std::mutex mutex;
  uint64_t version = 0;
  std::set<std::pair<int, std::pair<int, int>>> answered;
  Clock::time_point last_label;
  size_t label_samples = 0;
  terrain::transport::Subscriber<terrain::msg::blocks::BlockLabelBatch> labels(
      participant, terrain::transport::topics::kBlockLabels,
      [&](const terrain::msg::blocks::BlockLabelBatch& b, const terrain::transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        if (b.map_version() != version) return;
        answered.insert({b.region().x(), {b.region().y(), b.region().z()}});
        last_label = Clock::now();
        ++label_samples;
      });

  // The replicas' work counters (heartbeats, latest per process): CRF runs and messages.
  std::map<uint32_t, std::map<std::string, uint64_t>> counters_by_pid;
  terrain::transport::Subscriber<terrain::msg::system::Heartbeat> heartbeats(
      participant, terrain::transport::topics::kHeartbeat,
      [&](const terrain::msg::system::Heartbeat& h, const terrain::transport::SampleMeta&) {
        if (h.service() != "terrain-classifier") return;
        std::lock_guard<std::mutex> lock(mutex);
        auto& c = counters_by_pid[h.pid()];
        for (const auto& counter : h.counters()) c[counter.name()] = counter.value();
      });
  const std::vector<std::string> work_counters = {
      "crf_runs_incremental", "crf_runs_full", "crf_updates_deferred", "crf_messages", "crf_messages_full",
      "crf_nodes_inferred", "blocks_read_out"};

  nlohmann::json out;
  out["map"] = {{"blocks", map.size()}, {"regions", batches.size()}, {"size_m", 111 * 0.18}};
  out["method"] = method;
  out["trees"] = options.random_trees().trees();
  out["hardware_threads"] = std::thread::hardware_concurrency();
  out["library"] = {{"classify_map_s", library_s},
                    {"classify_map_cpu_s", library_cpu_s},
                    {"blocks_per_s", blocks / library_s},
                    {"crf_sweeps", library_crf.sweeps},
                    {"crf_messages", library_crf.messages},
                    {"crf_messages_per_block", static_cast<double>(library_crf.messages) / blocks}};
  for (int replicas : {1, 2}) {
    Run best;
    for (int repeat = 0; repeat < cli.GetInt("repeats"); ++repeat) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        version = static_cast<uint64_t>(100 * replicas + repeat);
        answered.clear();
        label_samples = 0;
      }
      // A new writer per run: transient-local durability would otherwise replay the previous
      // run's map to the new replicas, which were still classifying it when the timed run began.
      terrain::transport::Publisher<terrain::msg::blocks::BlockFeatureBatch> features(
          participant, terrain::transport::topics::kBlockFeatures, "map_state");
      std::vector<std::unique_ptr<terrain::testing::ChildProcess>> children;
      for (int i = 0; i < replicas; ++i) {
        children.push_back(std::make_unique<terrain::testing::ChildProcess>(std::vector<std::string>{
            terrain::testing::BinDir() + "/terrain-classifier", "--domain", std::to_string(domain),
            "--model", model_dir, "--method", method, "--replica-index", std::to_string(i),
            "--replica-count", std::to_string(replicas), "--log-level", "warn"}));
      }
      // One feature reader per replica (filtered on its shards, or unfiltered with the CRF halo).
      const size_t readers = static_cast<size_t>(replicas);
      if (!features.WaitForSubscribers(readers, std::chrono::seconds(30))) {
        std::cerr << "replicas did not start: " << children[0]->ErrorOutput() << "\n";
        return 1;
      }
      std::this_thread::sleep_for(std::chrono::seconds(1));
      std::vector<double> cpu_at_start;  // start-up and model loading are not the run's work
      for (const auto& child : children) cpu_at_start.push_back(terrain::testing::ProcessCpuSeconds(child->pid()));
      const auto start = Clock::now();
      for (auto& [region, batch] : batches) {
        batch.map_version(version);
        features.Write(batch);
      }
      Run run;
      const auto deadline = start + std::chrono::seconds(300);
      while (Clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        std::lock_guard<std::mutex> lock(mutex);
        if (run.first_answer_s == 0 && answered.size() == batches.size()) {
          run.first_answer_s = std::chrono::duration<double>(Clock::now() - start).count();
        }
        if (run.first_answer_s > 0 && Clock::now() - last_label > std::chrono::seconds(2)) {
          run.settled_s = std::chrono::duration<double>(last_label - start).count();
          run.label_samples = label_samples;
          break;
        }
      }
      for (size_t i = 0; i < children.size(); ++i) {
        run.cpu_s.push_back(terrain::testing::ProcessCpuSeconds(children[i]->pid()) - cpu_at_start[i]);
        std::lock_guard<std::mutex> lock(mutex);
        nlohmann::json w = nlohmann::json::object();
        const auto& c = counters_by_pid[static_cast<uint32_t>(children[i]->pid())];
        for (const std::string& name : work_counters) {
          const auto it = c.find(name);
          w[name] = it == c.end() ? 0 : it->second;
        }
        w["crf_messages_per_block"] = static_cast<double>(w["crf_messages"].get<uint64_t>()) / blocks;
        run.work.push_back(w);
      }
      children.clear();  // SIGTERM
      if (run.first_answer_s == 0) {
        std::cerr << "not every region answered\n";
        return 1;
      }
      if (best.first_answer_s == 0 || run.settled_s < best.settled_s) best = run;
    }
    out["replicas_" + std::to_string(replicas)] = {
        {"all_regions_answered_s", best.first_answer_s},
        {"settled_s", best.settled_s},
        {"blocks_per_s_first_answer", blocks / best.first_answer_s},
        {"blocks_per_s_settled", blocks / best.settled_s},
        {"service_vs_library", library_s / best.first_answer_s},
        {"replica_cpu_s", best.cpu_s},
        // The library's CPU seconds over the replicas' together: < 1 when the service spends more
        // CPU on the map than the library (decoding, halo, incremental and settle passes).
        {"service_cpu_vs_library", library_cpu_s / std::accumulate(best.cpu_s.begin(), best.cpu_s.end(), 0.0)},
        {"label_samples", best.label_samples},
        {"replica_work", best.work}};
  }
  std::filesystem::remove_all(model_dir);
  std::cout << out.dump(2) << "\n";
  return 0;
}
