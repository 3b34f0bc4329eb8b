// Writes the generated seed corpora of the fuzz targets into <out>/<target>/ (what is committed
// under tests/fuzz/corpus/ came from this program; see corpus/README.md):
//   terrain_fuzz_make_seeds OUT_DIR
// Seeds are small on purpose: real data from tests/data cropped to a few pixels / lines, the
// deploy/config files, and wire samples (hand-made valid ones and seeded random ones).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "fuzz_support.h"
#include "terrain/dataset/image_io.h"
#include "terrain/mcap/writer.h"
#include "terrain/testing/random_samples.h"

namespace fs = std::filesystem;
namespace fz = terrain::fuzz;

namespace {

std::string g_out;

void Put(const std::string& target, const std::string& name, const std::string& bytes) {
  const fs::path dir = fs::path(g_out) / target;
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "cannot write %s\n", (dir / name).c_str());
    std::exit(1);
  }
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "cannot read %s\n", path.c_str());
    std::exit(1);
  }
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string FirstLines(const std::string& text, int n) {
  std::istringstream in(text);
  std::string line, out;
  for (int i = 0; i < n && std::getline(in, line); ++i) out += line + "\n";
  return out;
}

template <typename T>
std::string WithSelector(uint8_t selector, const T& sample) {
  return std::string(1, static_cast<char>(selector)) + fz::Serialize(sample);
}

void TumSeeds() {
  const std::string d = fz::SourcePath("tests/data/tum_fr2_2frames/");
  const std::string o = fz::SourcePath("tests/data/open3d_tum_frame/");
  const std::string gt =
      "# timestamp tx ty tz qx qy qz qw\n"
      "0.990000 0.10 0.20 1.50 0.0 0.0 0.0 1.0\n"
      "1.500000 0.20 0.20 1.50 0.0 0.0 0.3826834 0.9238795\n"
      "2.010000 0.30 0.25 1.40 0.0 0.0 0.7071068 0.7071068\n";
  const std::string camera =
      "{\"fx\": 525.0, \"fy\": 525.0, \"cx\": 319.5, \"cy\": 239.5, \"width\": 640, \"height\": 480,"
      " \"depth_scale\": 5000.0}\n";
  const std::string nul(1, '\0');
  Put("tum_dataset_fuzzer", "fr2_two_frames", Slurp(d + "rgb.txt") + nul + Slurp(d + "depth.txt"));
  Put("tum_dataset_fuzzer", "open3d_frame", Slurp(o + "rgb.txt") + nul + Slurp(o + "depth.txt"));
  Put("tum_dataset_fuzzer", "with_groundtruth_camera_nyu",
      Slurp(d + "rgb.txt") + nul + Slurp(d + "depth.txt") + nul + gt + nul + camera + nul +
          FirstLines(Slurp(fz::SourcePath("tests/data/nyu_dining_5frames/pose.txt")), 3));
}

void TrajectorySeeds() {
  Put("trajectory_fuzzer", "tum",
      "# ground truth trajectory\n"
      "1305031102.175304 1.3405 0.6266 1.6575 0.6574 0.6126 -0.2949 -0.3248\n"
      "1305031102.211214 1.3303 0.6256 1.6464 0.6579 0.6161 -0.2932 -0.3189\n"
      "1305031102.243211 1.3160 0.6254 1.6302 0.6609 0.6199 -0.2893 -0.3086\n"
      "1305031102.275326 1.3066 0.6239 1.6197 0.6624 0.6224 -0.2882 -0.3024\n");
  Put("trajectory_fuzzer", "orbslam2_live",
      "0.000000000 0 0 0 0 0 0 1\n"
      "0.033333333,0.01,0,0.002,0,0.0099998,0,0.99995\n"
      "LOST 0.066666667\n"
      "lost 0.07\n"
      "1e-1 0.05 0 0.01 0 0 0 1\n"
      "0.1333333333 0.06 0 0.01 0 0 0 1\n");
}

void ImageSeeds() {
  const cv::Rect crop(300, 200, 8, 6);
  const std::string tum = fz::SourcePath("tests/data/tum_fr2_2frames/");
  const std::string nyu = fz::SourcePath("tests/data/nyu_dining_5frames/");
  const std::string tmp = fz::ScratchDirectory() + "/";
  const cv::Mat depth = cv::imread(tum + "1_depth.png", cv::IMREAD_UNCHANGED)(crop).clone();
  const cv::Mat colour = cv::imread(tum + "1.png", cv::IMREAD_UNCHANGED)(crop).clone();
  cv::imwrite(tmp + "depth.png", depth);
  cv::imwrite(tmp + "colour.png", colour);
  cv::Mat grey;
  cv::extractChannel(colour, grey, 0);
  cv::imwrite(tmp + "labels.png", grey / 32);
  terrain::dataset::DepthImage pgm = terrain::dataset::ReadDepth(nyu + "depth/1.pgm", terrain::dataset::DatasetOptions::AUTO);
  terrain::dataset::DepthImage small;
  small.width = crop.width;
  small.height = crop.height;
  for (int r = 0; r < crop.height; ++r) {
    for (int c = 0; c < crop.width; ++c) {
      small.data.push_back(pgm.data[static_cast<size_t>(crop.y + r) * pgm.width + crop.x + c]);
    }
  }
  terrain::dataset::WriteDepth(tmp + "depth.pgm", small, terrain::dataset::DatasetOptions::PGM16_BE);
  for (const char* name : {"depth.png", "colour.png", "labels.png", "depth.pgm"}) {
    Put("image_fuzzer", name, Slurp(tmp + name));
  }
}

void ConfigSeeds() {
  const char* files[] = {"ingest", "grid", "pose_bridge", "planner", "octree", "classifier", "recorder"};
  for (uint8_t i = 0; i < 7; ++i) {
    Put("config_fuzzer", files[i],
        std::string(1, static_cast<char>(i)) + Slurp(fz::SourcePath(std::string("deploy/config/") + files[i] + ".pbtxt")));
  }
  Put("config_fuzzer", "robot_messor2", std::string(1, '\7') + Slurp(fz::SourcePath("deploy/robots/messor2.pbtxt")));
}

void McapSeeds() {
  const std::string tmp = fz::ScratchDirectory() + "/seed.mcap";
  const terrain::mcap::Compression kinds[] = {terrain::mcap::Compression::kNone, terrain::mcap::Compression::kZstd,
                                              terrain::mcap::Compression::kLz4};
  const char* names[] = {"none", "zstd", "lz4"};
  for (int k = 0; k < 3; ++k) {
    terrain::mcap::WriterOptions options;
    options.compression = kinds[k];
    options.chunk_size = 96;  // [bytes]: several chunks in a small file
    {
      terrain::mcap::Writer writer(tmp, options);
      const uint16_t schema = writer.AddSchema("terrain::msg::plan::PlanCancel", "omgidl",
                                               "struct PlanCancel { string request_id; };");
      const uint16_t a = writer.AddChannel(schema, "terrain/plan_cancel", "cdr", {{"qos_profile", "request_reply"}});
      const uint16_t b = writer.AddChannel(0, "terrain/raw", "cdr", {});
      for (uint32_t i = 0; i < 6; ++i) {
        const std::string payload = "\x00\x01\x00\x00payload-" + std::to_string(i);
        writer.Write({i % 2 == 0 ? a : b, i, 1000u + 10u * i, 1000u + 10u * i,
                      reinterpret_cast<const uint8_t*>(payload.data()), payload.size()});
      }
      writer.Close();
    }
    const std::string bytes = Slurp(tmp);
    Put("mcap_fuzzer", names[k], bytes);
    Put("mcap_fuzzer", std::string(names[k]) + "_cut", bytes.substr(0, bytes.size() * 2 / 3));
  }
}

void DdsSeeds() {
  terrain::testing::Rng rng(20240601);
  // Sensor: a valid 4x3 frame and pose, and random ones.
  terrain::msg::sensor::RgbdFrame frame;
  terrain::testing::Fill(&frame, rng, 4, 3);
  Put("dds_sensor_fuzzer", "frame_random", WithSelector(0, frame));
  auto& k = frame.intrinsics();
  k.fx(3.0); k.fy(3.0); k.cx(1.5); k.cy(1.0); k.width(4); k.height(3);
  k.depth_scale(1000.0); k.min_depth(0.1); k.max_depth(5.0);
  frame.header().stamp_ns(1'016'000'000LL);
  for (auto& d : frame.depth()) d = static_cast<uint16_t>(500 + d % 2000);
  Put("dds_sensor_fuzzer", "frame_valid", WithSelector(0, frame));
  terrain::msg::slam::CameraPose pose;
  terrain::testing::Fill(&pose, rng);
  Put("dds_sensor_fuzzer", "pose_random", WithSelector(1, pose));
  pose.state(terrain::msg::slam::TRACKING);
  pose.camera_to_map().orientation().x(0); pose.camera_to_map().orientation().y(0);
  pose.camera_to_map().orientation().z(0); pose.camera_to_map().orientation().w(1);
  Put("dds_sensor_fuzzer", "pose_tracking", WithSelector(1, pose));

  // Blocks.
  terrain::msg::blocks::BlockFeatureBatch features;
  terrain::testing::Fill(&features, rng, 2);
  Put("dds_blocks_fuzzer", "features_random", WithSelector(0, features));
  features.header().frame_id("map");
  features.block_size(0.18);
  features.shard(3);
  features.region().x(0); features.region().y(0); features.region().z(0);
  for (int i = 0; i < 2; ++i) {
    auto& b = features.blocks()[static_cast<size_t>(i)];
    b.key().x(i); b.key().y(0); b.key().z(0);
    b.voxel_count(10); b.point_count(40);
    b.mean_rgb({100.0f, 120.0f, 90.0f});
    std::array<float, 32> h{};
    h[static_cast<size_t>(i)] = 1.0f;
    b.hue_histogram(h);
    b.saturation_histogram(h);
  }
  Put("dds_blocks_fuzzer", "features_region0", WithSelector(0, features));
  terrain::msg::blocks::BlockLabelBatch labels;
  terrain::testing::Fill(&labels, rng, 2);
  Put("dds_blocks_fuzzer", "labels_random", WithSelector(1, labels));

  // Grid.
  terrain::msg::blocks::VoxelColumns columns;
  terrain::testing::Fill(&columns, rng);
  Put("dds_grid_fuzzer", "columns_random", WithSelector(0, columns));
  columns.resolution(0.015); columns.origin_key_x(0); columns.origin_key_y(0);
  columns.size_x(2); columns.size_y(1);
  columns.column_start({0, 2, 3});
  columns.z_index({1, 4, 2});
  columns.labels({3, 3, 1});
  columns.elevations({0.021f, 0.068f, 0.037f});
  columns.ground_plane().normal().x(0); columns.ground_plane().normal().y(0); columns.ground_plane().normal().z(1);
  columns.ground_plane().offset(0);
  columns.map_version(7);
  Put("dds_grid_fuzzer", "columns_valid", WithSelector(0, columns));
  terrain::msg::grid::GridTile tile;
  terrain::testing::Fill(&tile, rng, 4);
  Put("dds_grid_fuzzer", "tile_random", WithSelector(1, tile));
  terrain::msg::grid::GridQueryRequest query;
  terrain::testing::Fill(&query, rng);
  query.level(terrain::msg::grid::FINE);
  query.min_x(-0.1); query.min_y(-0.1); query.max_x(0.1); query.max_y(0.1);
  Put("dds_grid_fuzzer", "query_fine", WithSelector(2, query));
  query.level(terrain::msg::grid::COARSE);
  Put("dds_grid_fuzzer", "query_coarse", WithSelector(2, query));
  terrain::msg::grid::GridQueryReply reply;
  terrain::testing::Fill(&reply, rng);
  Put("dds_grid_fuzzer", "reply_random", WithSelector(3, reply));

  // Plan.
  terrain::msg::plan::PlanRequest request;
  terrain::testing::Fill(&request, rng);
  Put("dds_plan_fuzzer", "request_random", WithSelector(0, request));
  request.request_id("A");
  request.start().x(0.2); request.start().y(0.6); request.start().yaw(0);
  request.goal().x(1.0); request.goal().y(0.6); request.goal().yaw(0);
  request.class_weights().clear();
  terrain::msg::plan::ClassWeight w;
  w.class_id(1);
  w.weight(2.5);
  request.class_weights().push_back(w);
  request.options().full_plan(false);
  request.options().time_limit_s(0.5);
  Put("dds_plan_fuzzer", "request_astar", WithSelector(0, request));
  request.options().full_plan(true);
  Put("dds_plan_fuzzer", "request_full", WithSelector(0, request));
  terrain::msg::plan::PlanResult result;
  terrain::testing::Fill(&result, rng, 2);
  Put("dds_plan_fuzzer", "result_random", WithSelector(1, result));
  terrain::msg::plan::PlanCancel cancel;
  terrain::testing::Fill(&cancel, rng);
  Put("dds_plan_fuzzer", "cancel_random", WithSelector(2, cancel));
  terrain::msg::plan::PlanProgress progress;
  terrain::testing::Fill(&progress, rng);
  Put("dds_plan_fuzzer", "progress_random", WithSelector(3, progress));
  terrain::msg::system::Heartbeat heartbeat;
  terrain::testing::Fill(&heartbeat, rng);
  Put("dds_plan_fuzzer", "heartbeat_random", WithSelector(4, heartbeat));

  // Structured plan queries: seeded random bytes.
  for (int i = 0; i < 4; ++i) {
    std::string bytes(48, '\0');
    for (auto& c : bytes) c = static_cast<char>(rng() & 0xff);
    Put("plan_request_fuzzer", "random_" + std::to_string(i), bytes);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  g_out = argv[1];
  TumSeeds();
  TrajectorySeeds();
  ImageSeeds();
  ConfigSeeds();
  McapSeeds();
  DdsSeeds();
  return 0;
}
