// bench_wire: what our IDL types cost on the wire path, against a plain memcpy of the same bytes
// measured in the same run (issue 22: "types cost what their bytes cost"). For a 126-block
// BlockFeatureBatch (one octree region's features, the classifier's input) and a 640 x 480
// RgbdFrame (16-bit depth + RGB8): Fast DDS's generated type support serialising into and
// deserialising from a SerializedPayload_t (the CDR that travels), copying the C++ sample, and
// memcpy of the serialised bytes. Per operation: the median of --rounds rounds [ns] (the
// operations take turns in every round), and the ratio to memcpy. Prints one JSON object.
//   build/bin/bench_wire [--rounds 15] [--iterations 0 (automatic)]
#include <algorithm>
#include <chrono>
#include <cstring>
#include <functional>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <nlohmann/json.hpp>

#include "terrain/core/command_line.h"
#include "terrain_idl/terrain_blocks.h"
#include "terrain_idl/terrain_blocksPubSubTypes.h"
#include "terrain_idl/terrain_sensor.h"
#include "terrain_idl/terrain_sensorPubSubTypes.h"

namespace {

using Clock = std::chrono::steady_clock;

terrain::msg::blocks::BlockFeatureBatch MakeBatch(std::mt19937_64& rng) {
  std::uniform_real_distribution<float> u(0.f, 1.f);
  terrain::msg::blocks::BlockFeatureBatch batch;
  batch.header().frame_id("map");
  batch.block_size(0.18);
  batch.blocks().resize(126);
  for (size_t i = 0; i < batch.blocks().size(); ++i) {
    auto& b = batch.blocks()[i];
    b.key().x(static_cast<int32_t>(i % 8));
    b.key().y(static_cast<int32_t>(i / 8));
    b.point_count(1000);
    b.voxel_count(200);
    b.median_height(u(rng));
    for (float& v : b.mean_rgb()) v = 255.f * u(rng);
    for (float& v : b.hue_histogram()) v = u(rng);
    for (float& v : b.saturation_histogram()) v = u(rng);
  }
  return batch;
}

terrain::msg::sensor::RgbdFrame MakeFrame(std::mt19937_64& rng) {
  terrain::msg::sensor::RgbdFrame frame;
  frame.header().frame_id("camera");
  frame.intrinsics().width(640);
  frame.intrinsics().height(480);
  frame.depth().resize(640 * 480);
  frame.rgb().resize(3 * 640 * 480);
  std::uniform_int_distribution<int> d(0, 8000);
  for (auto& v : frame.depth()) v = static_cast<uint16_t>(d(rng));
  for (auto& v : frame.rgb()) v = static_cast<uint8_t>(d(rng));
  frame.source("sim:campus:1");
  return frame;
}

// Per operation, the median over `rounds` of the mean time of one call in a round of
// iterations[k] calls [ns]. The operations take turns within every round, so a change of clock
// speed or load during the run shifts them all alike.
std::vector<double> MedianNs(int rounds, const std::vector<int>& iterations,
                             const std::vector<std::function<void()>>& ops) {
  std::vector<std::vector<double>> per_call(ops.size());
  for (int r = 0; r < rounds; ++r) {
    for (size_t k = 0; k < ops.size(); ++k) {
      const auto t0 = Clock::now();
      for (int i = 0; i < iterations[k]; ++i) ops[k]();
      per_call[k].push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / iterations[k]);
    }
  }
  std::vector<double> medians;
  for (auto& v : per_call) {
    std::sort(v.begin(), v.end());
    medians.push_back(v[v.size() / 2]);
  }
  return medians;
}

// Enough iterations for a round of about 20 ms (at least 1).
int Iterations(const std::function<void()>& op) {
  const auto t0 = Clock::now();
  op();
  const double ns = std::max(1.0, std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
  return std::max(1, static_cast<int>(2e7 / ns));
}

template <typename T, typename PubSub>
nlohmann::ordered_json Measure(const T& sample, int rounds, int fixed_iterations) {
  PubSub type;
  const uint32_t size = type.getSerializedSizeProvider(const_cast<T*>(&sample))();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
  if (!type.serialize(const_cast<T*>(&sample), &payload)) throw std::runtime_error("serialize failed");
  std::vector<unsigned char> buffer(payload.length);
  T out;
  T copy;
  auto serialize = [&] {
    payload.length = 0;
    payload.pos = 0;
    type.serialize(const_cast<T*>(&sample), &payload);
  };
  auto deserialize = [&] {
    payload.pos = 0;
    type.deserialize(&payload, &out);
  };
  auto copy_sample = [&] { copy = sample; };
  auto memcpy_bytes = [&] { std::memcpy(buffer.data(), payload.data, payload.length); };
  const std::vector<std::function<void()>> ops = {memcpy_bytes, serialize, deserialize, copy_sample};
  std::vector<int> iterations;
  for (const auto& op : ops) iterations.push_back(fixed_iterations > 0 ? fixed_iterations : Iterations(op));
  const std::vector<double> ns = MedianNs(rounds, iterations, ops);
  const double memcpy_ns = ns[0], serialize_ns = ns[1], deserialize_ns = ns[2], copy_ns = ns[3];
  if (!(out == sample)) throw std::runtime_error("the deserialised sample differs");
  return {{"cdr_bytes", payload.length},
          {"memcpy_ns", memcpy_ns},
          {"serialize_ns", serialize_ns},
          {"deserialize_ns", deserialize_ns},
          {"copy_sample_ns", copy_ns},
          {"serialize_vs_memcpy", serialize_ns / memcpy_ns},
          {"deserialize_vs_memcpy", deserialize_ns / memcpy_ns},
          {"copy_sample_vs_memcpy", copy_ns / memcpy_ns}};
}

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("bench_wire", "Serialisation cost of the IDL types against memcpy of their bytes (JSON).");
  cli.AddOption("rounds", "N", "rounds per operation (the median is reported)", "15");
  cli.AddOption("iterations", "N", "calls per round; 0: about 20 ms per round", "0");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const int rounds = static_cast<int>(cli.GetInt("rounds"));
  const int iterations = static_cast<int>(cli.GetInt("iterations"));
  if (rounds < 1 || iterations < 0) {
    std::cerr << "bench_wire: --rounds must be >= 1 and --iterations >= 0\n";
    return 2;
  }
  std::mt19937_64 rng(5);
  nlohmann::ordered_json out;
  out["block_feature_batch_126"] =
      Measure<terrain::msg::blocks::BlockFeatureBatch, terrain::msg::blocks::BlockFeatureBatchPubSubType>(
          MakeBatch(rng), rounds, iterations);
  out["rgbd_frame_640x480"] = Measure<terrain::msg::sensor::RgbdFrame, terrain::msg::sensor::RgbdFramePubSubType>(
      MakeFrame(rng), rounds, iterations);
  std::cout << out.dump(2) << std::endl;
  return 0;
}
