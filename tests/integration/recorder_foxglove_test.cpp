// terrain-recorder's Foxglove channels over real DDS (its own domain): terrain-recorder-peer
// publishes a short synthetic run of the pipeline's outputs (recorder_demo.h); two recorders
// record it, one raw, one with --foxglove. The derived channels decode (protobuf against the
// vendored schemas and against the FileDescriptorSets stored in the file) to the published
// values; `convert` of the raw file gives the same derived messages without DDS and never
// touches its input; replay publishes only the recorded topics; the MCAP project's reader with
// protobufjs (node) decodes a foxglove.Grid and a foxglove.SceneUpdate.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <nlohmann/json.hpp>

#include "foxglove/FrameTransform.pb.h"
#include "foxglove/Grid.pb.h"
#include "foxglove/Log.pb.h"
#include "foxglove/RawImage.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "mcap_node_dir.h"
#include "recorder_demo.h"
#include "terrain/mcap/reader.h"
#include "terrain/mcap/writer.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/raw_topic.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;

constexpr uint64_t kSeed = 135;
constexpr uint64_t kRounds = 20;
constexpr double kCameraHz = 5;  // [Hz] of recorded time
const std::vector<std::string> kTopics = {"terrain/frames", "terrain/camera_pose",
                                          "terrain/grid_tiles", "terrain/plan_result",
                                          "terrain/heartbeat"};
const std::vector<std::string> kDerived = {"/grid", "/grid_coarse", "/plan",
                                           "/tf",   "/camera",      "/log"};

std::string Recorder() { return testing::BinDir() + "/terrain-recorder"; }
std::string Peer() { return testing::BinDir() + "/../tests/terrain-recorder-peer"; }
std::string Domain() { return std::to_string(testing::TestDomain()); }

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& i : items) out += (out.empty() ? "" : ",") + i;
  return out;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

uint64_t FileSize(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 ? static_cast<uint64_t>(st.st_size) : 0;
}

bool Exists(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0;
}

template <typename T>
T Decode(const std::string& bytes) {
  typename transport::DdsType<T>::PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<uint32_t>(bytes.size());
  T sample;
  EXPECT_TRUE(type.deserialize(&payload, &sample));
  return sample;
}

struct Message {
  uint32_t sequence = 0;
  uint64_t log_time = 0;
  std::string payload;
};

struct Recording {
  std::map<std::string, mcap::Channel> channels;  // by topic
  std::map<std::string, mcap::Schema> schemas;    // by topic
  std::map<std::string, std::vector<Message>> messages;
};

Recording Read(const std::string& path) {
  mcap::Reader reader(path);
  reader.Validate();  // every record, every CRC
  Recording r;
  for (const auto& [id, c] : reader.summary().channels) {
    r.channels[c.topic] = c;
    if (c.schema_id != 0) r.schemas[c.topic] = reader.summary().schemas.at(c.schema_id);
  }
  reader.ReadMessages([&](const mcap::Channel& c, const mcap::MessageView& m) {
    r.messages[c.topic].push_back(
        {m.sequence, m.log_time, std::string(reinterpret_cast<const char*>(m.data), m.size)});
    return true;
  });
  return r;
}

bool SameBits(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, 4) == 0;
}

// The tile the Grid shows must be DemoTile(i) cell for cell (elevation bits, class, colour set).
void ExpectDemoGrid(const foxglove::Grid& g) {
  const auto i = static_cast<uint64_t>(
      std::lround(g.pose().position().x() / (testing::kDemoTileCells * testing::kDemoResolution)));
  ASSERT_LT(i, kRounds);
  EXPECT_EQ(g.frame_id(), "map");
  EXPECT_EQ(g.column_count(), testing::kDemoTileCells);
  EXPECT_EQ(g.cell_stride(), 9u);
  EXPECT_EQ(g.row_stride(), 9u * testing::kDemoTileCells);
  EXPECT_DOUBLE_EQ(g.cell_size().x(), testing::kDemoResolution);
  EXPECT_EQ(g.timestamp().seconds() * 1000000000ll + g.timestamp().nanos(), testing::DemoStamp(i));
  ASSERT_EQ(g.data().size(), 9u * testing::kDemoTileCells * testing::kDemoTileCells);
  int wrong = 0;
  for (uint32_t cy = 0; cy < testing::kDemoTileCells; ++cy) {
    for (uint32_t cx = 0; cx < testing::kDemoTileCells; ++cx) {
      const char* cell = g.data().data() + 9 * (cy * testing::kDemoTileCells + cx);
      float h;
      std::memcpy(&h, cell, 4);
      const uint8_t label = static_cast<uint8_t>(cell[4]), alpha = static_cast<uint8_t>(cell[8]);
      const uint8_t want = testing::DemoLabel(i, cx, cy);
      if (!SameBits(h, testing::DemoHeight(i, cx, cy)) || label != want ||
          alpha != (want == 255 ? 0 : 255))
        ++wrong;
    }
  }
  EXPECT_EQ(wrong, 0) << "tile " << i;
}

// The whole-map coarse Grid after all kRounds tiles: 6 x 6 fine cells per coarse cell from the
// map origin, the known fraction and the max known height of each coarse cell as computed here
// from DemoHeight (the map is kRounds x 1 tiles).
void ExpectWholeDemoMap(const foxglove::Grid& g) {
  constexpr uint32_t kFactor = 6;
  const uint32_t fine_x = static_cast<uint32_t>(kRounds) * testing::kDemoTileCells;
  const uint32_t fine_y = testing::kDemoTileCells;
  const uint32_t cols = (fine_x + kFactor - 1) / kFactor, rows = (fine_y + kFactor - 1) / kFactor;
  EXPECT_EQ(g.frame_id(), "map");
  EXPECT_NEAR(g.pose().position().x(), 0.0, 1e-9);
  EXPECT_NEAR(g.pose().position().y(), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(g.cell_size().x(), kFactor * testing::kDemoResolution);
  ASSERT_EQ(g.column_count(), cols);
  ASSERT_GT(g.cell_stride(), 10u);
  ASSERT_EQ(g.data().size(), static_cast<size_t>(g.cell_stride()) * cols * rows);
  EXPECT_EQ(g.timestamp().seconds() * 1000000000ll + g.timestamp().nanos(),
            testing::DemoStamp(kRounds - 1));
  int wrong = 0;
  for (uint32_t cy = 0; cy < rows; ++cy) {
    for (uint32_t cx = 0; cx < cols; ++cx) {
      int known = 0;
      float max_h = -std::numeric_limits<float>::infinity();
      for (uint32_t y = cy * kFactor; y < std::min(fine_y, (cy + 1) * kFactor); ++y) {
        for (uint32_t x = cx * kFactor; x < std::min(fine_x, (cx + 1) * kFactor); ++x) {
          const float h =
              testing::DemoHeight(x / testing::kDemoTileCells, x % testing::kDemoTileCells, y);
          if (std::isnan(h)) continue;
          ++known;
          max_h = std::max(max_h, h);
        }
      }
      const char* cell = g.data().data() + g.cell_stride() * (cy * cols + cx);
      float h;
      std::memcpy(&h, cell, 4);
      const int known_byte = static_cast<uint8_t>(cell[9]);
      const int want_byte = static_cast<int>(std::lround(known / 36.0 * 255.0));
      if (known_byte != want_byte || (known > 0 ? h != max_h : !std::isnan(h))) {
        if (wrong++ < 3) {
          ADD_FAILURE() << "coarse cell (" << cx << ", " << cy << "): known " << known_byte
                        << " (want " << want_byte << "), height " << h << " (want " << max_h << ")";
        }
      }
    }
  }
  EXPECT_EQ(wrong, 0);
}

class RecorderFoxgloveTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const char* tmp = std::getenv("TEST_TMPDIR");
    dir_ = tmp != nullptr ? tmp : "/tmp/terrain_recorder_foxglove_test_" + std::to_string(getpid());
    std::string out, err;
    ASSERT_EQ(testing::RunCommand(
                  {"/bin/sh", "-c", "mkdir -p '" + dir_ + "' && rm -f '" + dir_ + "'/*.mcap*"},
                  &out, &err),
              0)
        << err;
    raw_ = dir_ + "/demo_raw.mcap";
    live_ = dir_ + "/demo_foxglove.mcap";
    converted_ = dir_ + "/demo_converted.mcap";
    const std::vector<std::string> common = {"--domain",    Domain(),       "--topics",
                                             Join(kTopics), "--chunk-size", "0.05"};
    std::vector<std::string> raw_args = {Recorder(), "record", "--out", raw_};
    raw_args.insert(raw_args.end(), common.begin(), common.end());
    std::vector<std::string> live_args = {Recorder(),
                                          "record",
                                          "--out",
                                          live_,
                                          "--foxglove",
                                          "--foxglove-camera",
                                          std::to_string(kCameraHz)};
    live_args.insert(live_args.end(), common.begin(), common.end());
    ChildProcess raw(raw_args);
    ChildProcess live(live_args);
    ASSERT_TRUE(raw.WaitForOutput("RECORDING", 30s)) << raw.ErrorOutput();
    ASSERT_TRUE(live.WaitForOutput("RECORDING", 30s)) << live.ErrorOutput();
    EXPECT_NE(live.Output().find("+ Foxglove channels"), std::string::npos) << live.Output();
    const auto start = std::chrono::steady_clock::now();
    ChildProcess peer({Peer(), "demo", "--domain", Domain(), "--seed", std::to_string(kSeed),
                       "--count", std::to_string(kRounds), "--period-ms", "20", "--subscribers",
                       "2"});
    ASSERT_TRUE(peer.WaitForOutput("DONE", 90s)) << peer.Output() << peer.ErrorOutput();
    std::this_thread::sleep_for(500ms);
    raw.Signal(SIGINT);
    live.Signal(SIGINT);
    ASSERT_EQ(raw.Wait(30s), 0) << raw.Output() << raw.ErrorOutput();
    ASSERT_EQ(live.Wait(30s), 0) << live.Output() << live.ErrorOutput();
    live_output_ = live.Output();
    std::cout << "recorded in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
              << " s\n"
              << live_output_;
    ASSERT_EQ(testing::RunCommand({Recorder(), "convert", raw_, converted_, "--foxglove-camera",
                                   std::to_string(kCameraHz)},
                                  &convert_output_, &err),
              0)
        << convert_output_ << err;
    std::cout << convert_output_;
  }

  static std::string dir_, raw_, live_, converted_, live_output_, convert_output_;
};
std::string RecorderFoxgloveTest::dir_;
std::string RecorderFoxgloveTest::raw_;
std::string RecorderFoxgloveTest::live_;
std::string RecorderFoxgloveTest::converted_;
std::string RecorderFoxgloveTest::live_output_;
std::string RecorderFoxgloveTest::convert_output_;

TEST_F(RecorderFoxgloveTest, RecordFoxgloveWritesDecodableDerivedChannels) {
  const Recording r = Read(live_);
  // The raw channels as always.
  for (const auto& topic : kTopics) {
    ASSERT_TRUE(r.channels.count(topic)) << topic;
    EXPECT_EQ(r.channels.at(topic).message_encoding, "cdr");
    EXPECT_EQ(r.schemas.at(topic).encoding, "omgidl");
    EXPECT_EQ(r.channels.at(topic).metadata.count("terrain_derived"), 0u);
  }
  ASSERT_EQ(r.messages.at("terrain/grid_tiles").size(), kRounds);
  ASSERT_EQ(r.messages.at("terrain/plan_result").size(), 2u);
  const std::map<std::string, std::pair<std::string, std::string>> derived = {
      {"/grid", {"foxglove.Grid", "terrain/grid_tiles"}},
      {"/grid_coarse", {"foxglove.Grid", "terrain/grid_tiles"}},
      {"/plan", {"foxglove.SceneUpdate", "terrain/plan_result"}},
      {"/tf", {"foxglove.FrameTransform", "terrain/camera_pose"}},
      {"/camera", {"foxglove.RawImage", "terrain/frames"}},
      {"/log", {"foxglove.Log", "terrain/heartbeat"}}};
  for (const auto& [topic, what] : derived) {
    ASSERT_TRUE(r.channels.count(topic)) << topic;
    const mcap::Channel& c = r.channels.at(topic);
    EXPECT_EQ(c.message_encoding, "protobuf") << topic;
    EXPECT_EQ(r.schemas.at(topic).encoding, "protobuf") << topic;
    EXPECT_EQ(r.schemas.at(topic).name, what.first) << topic;
    EXPECT_EQ(c.metadata.at("terrain_derived"), "foxglove") << topic;
    EXPECT_EQ(c.metadata.at("derived_from"), what.second) << topic;
    // The stored FileDescriptorSet builds in a fresh pool and decodes every message.
    google::protobuf::FileDescriptorSet set;
    ASSERT_TRUE(set.ParseFromString(r.schemas.at(topic).data)) << topic;
    google::protobuf::DescriptorPool pool;
    for (const auto& file : set.file()) ASSERT_NE(pool.BuildFile(file), nullptr) << file.name();
    const google::protobuf::Descriptor* type = pool.FindMessageTypeByName(what.first);
    ASSERT_NE(type, nullptr) << what.first;
    google::protobuf::DynamicMessageFactory factory(&pool);
    for (const Message& m : r.messages.at(topic)) {
      std::unique_ptr<google::protobuf::Message> dynamic(factory.GetPrototype(type)->New());
      ASSERT_TRUE(dynamic->ParseFromString(m.payload)) << topic;
      EXPECT_EQ(dynamic->SerializeAsString(), m.payload)
          << topic << ": fields the stored schema does not know";
    }
  }

  // /grid: one Grid per recorded tile, cell for cell the published tile, right after it.
  ASSERT_EQ(r.messages.at("/grid").size(), kRounds);
  for (size_t k = 0; k < kRounds; ++k) {
    foxglove::Grid g;
    ASSERT_TRUE(g.ParseFromString(r.messages.at("/grid")[k].payload));
    ExpectDemoGrid(g);
    EXPECT_EQ(r.messages.at("/grid")[k].log_time, r.messages.at("terrain/grid_tiles")[k].log_time);
  }
  // /grid_coarse: the whole map after the first tile, then at most once per second of recorded
  // time, and after the last tile (the recording's end): that one is all kRounds tiles.
  {
    const auto& coarse = r.messages.at("/grid_coarse");
    const auto& tiles = r.messages.at("terrain/grid_tiles");
    ASSERT_GE(coarse.size(), 2u);
    EXPECT_EQ(coarse.front().log_time, tiles.front().log_time);
    EXPECT_EQ(coarse.back().log_time, tiles.back().log_time);
    for (size_t k = 1; k + 1 < coarse.size(); ++k) {
      EXPECT_GE(coarse[k].log_time - coarse[k - 1].log_time, 1000000000u) << k;
    }
    foxglove::Grid first, last;
    ASSERT_TRUE(first.ParseFromString(coarse.front().payload));
    EXPECT_EQ(first.column_count(), (testing::kDemoTileCells + 5) / 6);  // tile 0 only
    ASSERT_TRUE(last.ParseFromString(coarse.back().payload));
    ExpectWholeDemoMap(last);
  }
  // /plan: one SceneUpdate per plan, entity plan/<id> with the path, bodies and footholds.
  ASSERT_EQ(r.messages.at("/plan").size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    foxglove::SceneUpdate s;
    ASSERT_TRUE(s.ParseFromString(r.messages.at("/plan")[k].payload));
    ASSERT_EQ(s.entities_size(), 1);
    const auto& e = s.entities(0);
    EXPECT_EQ(e.id(), "plan/demo-" + std::to_string(k + 1));
    EXPECT_EQ(e.frame_id(), "map");
    ASSERT_EQ(e.lines_size(), 1);
    ASSERT_EQ(e.lines(0).points_size(), 5);
    EXPECT_DOUBLE_EQ(e.lines(0).points(4).x(), 0.2 + 0.3 * 4);
    EXPECT_EQ(e.cubes_size(), 3);
    EXPECT_EQ(e.spheres_size(), 18);
    // Support colours: leg 0 of state 0 supports (green), leg 1 swings (orange).
    EXPECT_GT(e.spheres(0).color().g(), 0.7);
    EXPECT_GT(e.spheres(1).color().r(), 0.9);
    ASSERT_EQ(e.texts_size(), 1);
    EXPECT_NE(e.texts(0).text().find("demo-" + std::to_string(k + 1) + " (rev 0): ok, 1.20 m"),
              std::string::npos)
        << e.texts(0).text();
  }
  // /tf: a transform per TRACKING pose recorded, none for LOST ones.
  size_t tracking = 0;
  for (const Message& m : r.messages.at("terrain/camera_pose")) {
    const auto pose = Decode<msg::slam::CameraPose>(m.payload);
    if (pose.state() == msg::slam::TRACKING) ++tracking;
  }
  EXPECT_GT(tracking, 0u);
  ASSERT_EQ(r.messages.at("/tf").size(), tracking);
  foxglove::FrameTransform tf;
  ASSERT_TRUE(tf.ParseFromString(r.messages.at("/tf")[1].payload));
  EXPECT_EQ(tf.parent_frame_id(), "map");
  EXPECT_EQ(tf.child_frame_id(), "camera");
  EXPECT_DOUBLE_EQ(tf.translation().x(), 0.1);  // round 1
  EXPECT_DOUBLE_EQ(tf.translation().z(), 0.4);
  // /camera: downscaled (32 x 24 -> 8 x 6 at the default scale 0.25), at most kCameraHz.
  const size_t frames = r.messages.at("terrain/frames").size();
  const size_t images = r.messages.at("/camera").size();
  EXPECT_GE(images, 1u);
  EXPECT_LT(images, frames);
  const auto& fr = r.messages.at("terrain/frames");
  const double seconds = static_cast<double>(fr.back().log_time - fr.front().log_time) * 1e-9;
  EXPECT_LE(images, static_cast<size_t>(std::floor(seconds * kCameraHz)) + 1) << seconds << " s";
  foxglove::RawImage image;
  ASSERT_TRUE(image.ParseFromString(r.messages.at("/camera")[0].payload));
  EXPECT_EQ(image.width(), 8u);
  EXPECT_EQ(image.height(), 6u);
  EXPECT_EQ(image.encoding(), "rgb8");
  EXPECT_EQ(image.data().size(), 8u * 6u * 3u);
  // /log: the grid service appearing, and its error when it turned degraded.
  bool appeared = false, error = false;
  for (const Message& m : r.messages.at("/log")) {
    foxglove::Log line;
    ASSERT_TRUE(line.ParseFromString(m.payload));
    if (line.name() != "terrain-grid") continue;
    if (line.level() == foxglove::Log::INFO) appeared = true;
    if (line.message().find(testing::kDemoError) != std::string::npos) error = true;
  }
  EXPECT_TRUE(appeared);
  EXPECT_TRUE(error);
  // The record statistics name the derived channels too.
  EXPECT_NE(live_output_.find("/grid"), std::string::npos) << live_output_;
  EXPECT_NE(live_output_.find("dropped 0 (queue full or write error)"), std::string::npos)
      << live_output_;
}

TEST_F(RecorderFoxgloveTest, ConvertAddsTheSameChannelsToARawRecordingWithoutDds) {
  const Recording raw = Read(raw_);
  const Recording live = Read(live_);
  const Recording converted = Read(converted_);
  for (const auto& topic : kDerived) EXPECT_EQ(raw.channels.count(topic), 0u) << topic;
  // Raw channels copied unchanged: metadata, schema, every message with its sequence and time.
  for (const auto& topic : kTopics) {
    ASSERT_TRUE(converted.channels.count(topic)) << topic;
    EXPECT_EQ(converted.channels.at(topic).metadata, raw.channels.at(topic).metadata) << topic;
    EXPECT_EQ(converted.schemas.at(topic).data, raw.schemas.at(topic).data) << topic;
    const auto& a = raw.messages.at(topic);
    const auto& b = converted.messages.at(topic);
    ASSERT_EQ(a.size(), b.size()) << topic;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].payload, b[i].payload) << topic << " " << i;
      EXPECT_EQ(a[i].sequence, b[i].sequence) << topic << " " << i;
      EXPECT_EQ(a[i].log_time, b[i].log_time) << topic << " " << i;
    }
  }
  // The same derived messages as the live --foxglove recording (the same samples, the same
  // conversions): grids, plans, and, where both recorders got the same poses, transforms.
  for (const auto& topic : {"/grid", "/grid_coarse", "/plan"}) {
    ASSERT_TRUE(converted.channels.count(topic)) << topic;
    EXPECT_EQ(converted.channels.at(topic).metadata, live.channels.at(topic).metadata) << topic;
    EXPECT_EQ(converted.schemas.at(topic).data, live.schemas.at(topic).data) << topic;
    const auto& a = live.messages.at(topic);
    const auto& b = converted.messages.at(topic);
    ASSERT_EQ(a.size(), b.size()) << topic;
    for (size_t i = 0; i < a.size(); ++i)
      EXPECT_EQ(a[i].payload, b[i].payload) << topic << " " << i;
  }
  if (raw.messages.at("terrain/camera_pose").size() ==
      live.messages.at("terrain/camera_pose").size()) {
    ASSERT_EQ(converted.messages.at("/tf").size(), live.messages.at("/tf").size());
    for (size_t i = 0; i < live.messages.at("/tf").size(); ++i) {
      EXPECT_EQ(converted.messages.at("/tf")[i].payload, live.messages.at("/tf")[i].payload) << i;
    }
  }
  for (const Message& m : converted.messages.at("/grid")) {
    foxglove::Grid g;
    ASSERT_TRUE(g.ParseFromString(m.payload));
    ExpectDemoGrid(g);
  }
  EXPECT_NE(convert_output_.find("convert: 100% of " + raw_), std::string::npos) << convert_output_;
  EXPECT_NE(convert_output_.find("/grid " + std::to_string(kRounds)), std::string::npos)
      << convert_output_;
  EXPECT_NE(convert_output_.find("/plan 2"), std::string::npos) << convert_output_;
  foxglove::Grid last_coarse;
  ASSERT_TRUE(last_coarse.ParseFromString(converted.messages.at("/grid_coarse").back().payload));
  ExpectWholeDemoMap(last_coarse);

  // The cost of the derived channels on this recording (zstd chunks), for the README.
  uint64_t raw_bytes = 0, derived_bytes = 0, grid_bytes = 0, tile_bytes = 0;
  for (const auto& topic : kTopics) {
    for (const Message& m : raw.messages.at(topic)) raw_bytes += m.payload.size();
  }
  for (const auto& topic : kDerived) {
    for (const Message& m : converted.messages.at(topic)) derived_bytes += m.payload.size();
  }
  for (const Message& m : converted.messages.at("/grid")) grid_bytes += m.payload.size();
  for (const Message& m : raw.messages.at("terrain/grid_tiles")) tile_bytes += m.payload.size();
  const uint64_t in = FileSize(raw_), out = FileSize(converted_);
  std::cout << "[size] raw file " << in << " B, with the Foxglove channels " << out << " B (+"
            << 100.0 * (static_cast<double>(out) - in) / in << " %); payloads: raw " << raw_bytes
            << " B, derived " << derived_bytes << " B; /grid " << grid_bytes << " B for "
            << tile_bytes << " B of tiles\n";
  RecordProperty("raw_file_bytes", std::to_string(in));
  RecordProperty("converted_file_bytes", std::to_string(out));
  EXPECT_GT(out, in);
}

TEST_F(RecorderFoxgloveTest, ConvertRefusesToOverwriteAndReportsBadInput) {
  const std::string before = ReadBytes(raw_);
  std::string out, err;
  // A missing input.
  EXPECT_EQ(testing::RunCommand({Recorder(), "convert", dir_ + "/missing.mcap", dir_ + "/x.mcap"},
                                &out, &err),
            1);
  EXPECT_NE(err.find("missing.mcap: cannot read the input: No such file or directory"),
            std::string::npos)
      << err;
  // OUT = IN, also through a symbolic link, even with --force.
  EXPECT_EQ(testing::RunCommand({Recorder(), "convert", raw_, raw_, "--force"}, &out, &err), 1);
  EXPECT_NE(err.find("is the input file"), std::string::npos) << err;
  const std::string link = dir_ + "/link.mcap";
  ASSERT_EQ(symlink(raw_.c_str(), link.c_str()), 0);
  EXPECT_EQ(testing::RunCommand({Recorder(), "convert", raw_, link, "--force"}, &out, &err), 1);
  EXPECT_NE(err.find("convert never overwrites its input"), std::string::npos) << err;
  std::remove(link.c_str());
  EXPECT_EQ(ReadBytes(raw_), before) << "the input changed";
  // An existing OUT only with --force.
  const std::string target = dir_ + "/target.mcap";
  { std::ofstream(target) << "keep me"; }
  EXPECT_EQ(testing::RunCommand({Recorder(), "convert", raw_, target, "--quiet"}, &out, &err), 1);
  EXPECT_NE(err.find("target.mcap exists (--force replaces it)"), std::string::npos) << err;
  EXPECT_EQ(ReadBytes(target), "keep me");
  ASSERT_EQ(
      testing::RunCommand({Recorder(), "convert", raw_, target, "--force", "--quiet"}, &out, &err),
      0)
      << err;
  EXPECT_EQ(out.find("convert: "), std::string::npos) << "--quiet: no progress lines\n" << out;
  EXPECT_NO_THROW(Read(target));
  // A truncated input: the reader's error with the hint to recover; no OUT, no partial file.
  const std::string cut = dir_ + "/cut.mcap";
  { std::ofstream(cut, std::ios::binary) << before.substr(0, before.size() * 2 / 3); }
  const std::string cut_out = dir_ + "/cut_out.mcap";
  EXPECT_EQ(testing::RunCommand({Recorder(), "convert", cut, cut_out}, &out, &err), 1);
  EXPECT_NE(err.find("truncated"), std::string::npos) << err;
  EXPECT_NE(err.find("terrain-recorder recover"), std::string::npos) << err;
  EXPECT_FALSE(Exists(cut_out));
  // A damaged chunk in the middle: the error names the file and the chunk; no OUT is left.
  mcap::Reader reader(raw_);
  const auto& chunks = reader.summary().chunk_indexes;
  ASSERT_GE(chunks.size(), 3u);
  const auto& middle = chunks[chunks.size() / 2];
  std::string damaged = before;
  damaged[middle.chunk_start_offset + middle.chunk_length / 2] ^= 0x5a;
  const std::string bad = dir_ + "/bad.mcap", bad_out = dir_ + "/bad_out.mcap";
  { std::ofstream(bad, std::ios::binary) << damaged; }
  EXPECT_EQ(testing::RunCommand({Recorder(), "convert", bad, bad_out}, &out, &err), 1);
  EXPECT_NE(
      err.find("bad.mcap: Chunk record at offset " + std::to_string(middle.chunk_start_offset)),
      std::string::npos)
      << err;
  EXPECT_FALSE(Exists(bad_out));
  std::string listing;
  testing::RunCommand({"/bin/sh", "-c", "ls '" + dir_ + "'"}, &listing, &err);
  EXPECT_EQ(listing.find(".partial-"), std::string::npos) << listing;
  // Converting a file that has the channels already derives them again (not twice).
  const std::string again = dir_ + "/again.mcap";
  ASSERT_EQ(testing::RunCommand({Recorder(), "convert", live_, again, "--quiet"}, &out, &err), 0)
      << err;
  EXPECT_NE(out.find("replaced "), std::string::npos) << out;
  const Recording a = Read(again), l = Read(live_);
  EXPECT_EQ(a.messages.at("/grid").size(), l.messages.at("/grid").size());
  EXPECT_EQ(a.messages.at("/plan").size(), l.messages.at("/plan").size());
  EXPECT_EQ(a.messages.count("/camera"), 0u) << "no --foxglove-camera: no /camera";
  for (const auto& f : {target, cut, bad, again}) std::remove(f.c_str());
}

// Samples that do not convert (a truncated payload, a tile of an unknown class catalogue) are
// counted and named, copied unchanged, and the rest is converted.
TEST_F(RecorderFoxgloveTest, ConvertCountsSamplesItCannotConvert) {
  const Recording raw = Read(raw_);
  const std::string& good = raw.messages.at("terrain/grid_tiles")[0].payload;
  msg::grid::GridTile unknown = testing::DemoTile(1);
  unknown.catalogue("lunar");
  typename transport::DdsType<msg::grid::GridTile>::PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&unknown)());
  ASSERT_TRUE(type.serialize(&unknown, &payload));
  const std::string lunar(reinterpret_cast<const char*>(payload.data), payload.length);
  const std::string in = dir_ + "/odd.mcap", out_path = dir_ + "/odd_out.mcap";
  {
    mcap::Writer writer(in);
    const auto& schema = raw.schemas.at("terrain/grid_tiles");
    const uint16_t channel = writer.AddChannel(
        writer.AddSchema(schema.name, schema.encoding, schema.data), "terrain/grid_tiles", "cdr",
        raw.channels.at("terrain/grid_tiles").metadata);
    const std::vector<std::string> payloads = {good, good.substr(0, good.size() / 2), lunar};
    for (uint32_t i = 0; i < payloads.size(); ++i) {
      writer.Write({channel, i, 1000u + i, 1000u + i,
                    reinterpret_cast<const uint8_t*>(payloads[i].data()), payloads[i].size()});
    }
    writer.Close();
  }
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({Recorder(), "convert", in, out_path, "--quiet"}, &out, &err), 0)
      << err;
  EXPECT_NE(err.find("2 recorded sample(s) could not be converted"), std::string::npos) << err;
  EXPECT_NE(err.find("does not decode as CDR"), std::string::npos) << err;
  EXPECT_NE(err.find("unknown class catalogue 'lunar'"), std::string::npos) << err;
  const Recording r = Read(out_path);
  EXPECT_EQ(r.messages.at("terrain/grid_tiles").size(), 3u);
  ASSERT_EQ(r.messages.at("/grid").size(), 1u);
  EXPECT_EQ(r.messages.at("/grid")[0].payload, Read(converted_).messages.at("/grid")[0].payload);
  std::remove(in.c_str());
  std::remove(out_path.c_str());
}

TEST_F(RecorderFoxgloveTest, ReplayPublishesOnlyTheRecordedTopics) {
  const Recording recorded = Read(live_);
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  transport::Participant participant(options);
  std::mutex mutex;
  std::map<std::string, std::vector<std::vector<uint8_t>>> received;
  std::vector<std::unique_ptr<transport::RawSubscriber>> subscribers;
  // Reliable readers for the topics the replay writes reliably; the frames and heartbeats
  // (best-effort) are counted by the replay's own output.
  const std::vector<std::string> checked = {"terrain/camera_pose", "terrain/grid_tiles",
                                            "terrain/plan_result"};
  for (const auto& t : transport::AllTopics()) {
    if (std::find(kTopics.begin(), kTopics.end(), t.name) == kTopics.end()) continue;
    subscribers.push_back(std::make_unique<transport::RawSubscriber>(
        participant, t.name, t.type_name, t.qos_profile,
        [&, name = t.name](const transport::RawSample& s, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(mutex);
          received[name].push_back(s.payload);
        }));
  }
  size_t raw_messages = 0;
  for (const auto& topic : kTopics) raw_messages += recorded.messages.at(topic).size();
  ChildProcess replay({Recorder(), "replay", live_, "--domain", Domain(), "--max-rate",
                       "--wait-subscribers", "1", "--wait", "30"});
  ASSERT_EQ(replay.Wait(120s), 0) << replay.Output() << replay.ErrorOutput();
  EXPECT_NE(replay.Output().find("(5 topics, max rate)"), std::string::npos) << replay.Output();
  EXPECT_NE(replay.Output().find("replayed " + std::to_string(raw_messages) + " messages"),
            std::string::npos)
      << replay.Output();
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  auto complete = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& topic : checked) {
      if (received[topic].size() < recorded.messages.at(topic).size()) return false;
    }
    return true;
  };
  while (!complete() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(20ms);
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& topic : checked) {
      ASSERT_EQ(received[topic].size(), recorded.messages.at(topic).size()) << topic;
      for (size_t i = 0; i < received[topic].size(); ++i) {
        const std::string& want = recorded.messages.at(topic)[i].payload;
        EXPECT_EQ(std::string(received[topic][i].begin(), received[topic][i].end()), want)
            << topic << " " << i;
      }
    }
  }
  // Asking for a derived channel only is a clear error.
  std::string out, err;
  EXPECT_EQ(
      testing::RunCommand({Recorder(), "replay", live_, "--domain", Domain(), "--topics", "/grid"},
                          &out, &err),
      1);
  EXPECT_NE(err.find("'/grid' matches no recorded topic of " + live_ +
                     " (only derived channels, which replay does not publish)"),
            std::string::npos)
      << err;
}

// The must-show of issue 21: the recording of the demo, opened with @mcap/core and decoded with
// the Foxglove schemas stored in it (protobufjs), has decodable foxglove.Grid and
// foxglove.SceneUpdate messages.
TEST_F(RecorderFoxgloveTest, TheMcapProjectsReaderDecodesTheFoxgloveChannels) {
  std::string error;
  const std::string dir = testing::PrepareMcapNodeDir(&error);
  ASSERT_FALSE(dir.empty()) << error;
  for (const std::string& file : {live_, converted_}) {
    std::string out, err;
    ASSERT_EQ(
        testing::RunCommand(
            {"/bin/sh", "-c", "node '" + dir + "/foxglove_check.mjs' '" + file + "'"}, &out, &err),
        0)
        << out << err;
    const nlohmann::json j = nlohmann::json::parse(out);
    EXPECT_TRUE(j.at("ok").get<bool>());
    std::map<std::string, nlohmann::json> channels;
    for (const auto& c : j.at("channels")) channels[c.at("topic").get<std::string>()] = c;
    for (const auto& topic : kDerived) {
      ASSERT_TRUE(channels.count(topic)) << topic << " in " << file;
      EXPECT_EQ(channels[topic].at("derived"), "foxglove");
      EXPECT_EQ(channels[topic].at("messageEncoding"), "protobuf");
    }
    EXPECT_EQ(channels["terrain/grid_tiles"].at("messageEncoding"), "cdr");
    EXPECT_EQ(channels["terrain/grid_tiles"].at("derived"), "");
    const auto& grid = j.at("grid");
    EXPECT_EQ(grid.at("messages"), kRounds);
    EXPECT_EQ(grid.at("frame_id"), "map");
    EXPECT_EQ(grid.at("columns"), testing::kDemoTileCells);
    EXPECT_EQ(grid.at("rows"), testing::kDemoTileCells);
    EXPECT_EQ(grid.at("cell_stride"), 9);
    EXPECT_DOUBLE_EQ(grid.at("cell_size").get<double>(), testing::kDemoResolution);
    EXPECT_EQ(grid.at("fields"),
              nlohmann::json({"elevation", "class", "red", "green", "blue", "alpha"}));
    // Tile 0: cell 0 unknown, cell 1 the first known one.
    EXPECT_EQ(grid.at("first_known").at("index"), 1);
    EXPECT_FLOAT_EQ(grid.at("first_known").at("elevation").get<float>(),
                    testing::DemoHeight(0, 1, 0));
    EXPECT_EQ(grid.at("first_known").at("class"), testing::DemoLabel(0, 1, 0));
    const auto& plan = j.at("plan");
    EXPECT_EQ(plan.at("messages"), 2);
    EXPECT_EQ(plan.at("entity"), "plan/demo-1");
    EXPECT_EQ(plan.at("frame_id"), "map");
    EXPECT_EQ(plan.at("lines"), 1);
    EXPECT_EQ(plan.at("line_points"), 5);
    EXPECT_EQ(plan.at("cubes"), 3);
    EXPECT_EQ(plan.at("spheres"), 18);
    EXPECT_EQ(plan.at("arrows"), 3);
    EXPECT_NE(plan.at("text").get<std::string>().find("plan demo-1 (rev 0): ok"), std::string::npos)
        << plan;
  }
}

}  // namespace
}  // namespace terrain
