// terrain-recorder over real DDS: a second process publishes seeded samples, terrain-recorder
// (a third) records them; the file holds exactly those samples, replays bit-for-bit and in
// order into a fresh subscriber, is read by the MCAP project's own reader (Node.js), and a
// truncated copy is recovered.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "mcap_node_dir.h"
#include "recorder_rounds.h"
#include "terrain/mcap/reader.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/raw_topic.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;

constexpr uint64_t kSeed = 77;
constexpr uint64_t kRounds = 30;
const std::vector<std::string> kTopics = {"terrain/frames", "terrain/camera_pose",
                                          "terrain/block_features", "terrain/grid_tiles"};

std::string Recorder() { return testing::BinDir() + "/terrain-recorder"; }
std::string Peer() { return testing::BinDir() + "/../tests/terrain-recorder-peer"; }
std::string Domain() { return std::to_string(testing::TestDomain()); }

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& i : items) out += (out.empty() ? "" : ",") + i;
  return out;
}

// Deserializes a recorded CDR payload with the generated type.
template <typename T>
T Decode(const std::vector<uint8_t>& bytes) {
  typename transport::DdsType<T>::PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<uint32_t>(bytes.size());
  T sample;
  EXPECT_TRUE(type.deserialize(&payload, &sample));
  return sample;
}

using Payloads = std::map<std::string, std::vector<std::vector<uint8_t>>>;

Payloads ReadPayloads(const std::string& path) {
  mcap::Reader reader(path);
  Payloads out;
  reader.ReadMessages([&](const mcap::Channel& c, const mcap::MessageView& m) {
    out[c.topic].emplace_back(m.data, m.data + m.size);
    return true;
  });
  return out;
}

class RecorderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    path_ = "/tmp/terrain_recorder_test_" + std::to_string(getpid()) + ".mcap";
    ChildProcess recorder({Recorder(), "record", "--out", path_, "--domain", Domain(), "--topics",
                           Join(kTopics), "--compression", "zstd", "--chunk-size", "0.02"});
    ASSERT_TRUE(recorder.WaitForOutput("RECORDING", 30s)) << recorder.ErrorOutput();
    ChildProcess peer({Peer(), "publish", "--domain", Domain(), "--seed", std::to_string(kSeed),
                       "--count", std::to_string(kRounds), "--period-ms", "20"});
    ASSERT_TRUE(peer.WaitForOutput("DONE", 90s)) << peer.Output() << peer.ErrorOutput();
    std::this_thread::sleep_for(500ms);
    recorder.Signal(SIGINT);
    ASSERT_EQ(recorder.Wait(30s), 0) << recorder.Output() << recorder.ErrorOutput();
    record_output_ = recorder.Output();
  }
  static void TearDownTestSuite() { std::remove(path_.c_str()); }

  static std::string path_;
  static std::string record_output_;
};
std::string RecorderTest::path_;
std::string RecorderTest::record_output_;

TEST_F(RecorderTest, RecordingHoldsEveryPublishedSampleInOrder) {
  EXPECT_NE(record_output_.find("dropped 0 (queue full or write error), lost 0"), std::string::npos)
      << record_output_;
  mcap::Reader reader(path_);
  const mcap::ValidationReport report = reader.Validate();  // every record, every CRC
  EXPECT_TRUE(report.data_crc_checked);
  EXPECT_TRUE(report.summary_crc_checked);
  EXPECT_EQ(report.messages, kRounds * kTopics.size());
  for (const auto& [id, channel] : reader.summary().channels) {
    const auto& schema = reader.summary().schemas.at(channel.schema_id);
    EXPECT_EQ(schema.encoding, "omgidl");
    EXPECT_EQ(channel.message_encoding, "cdr");
    EXPECT_EQ(schema.data.find("#include"), std::string::npos);
    EXPECT_FALSE(channel.metadata.at("qos_profile").empty());
  }
  EXPECT_GT(reader.summary().chunk_indexes.size(), 3u);
  for (const auto& index : reader.summary().chunk_indexes) EXPECT_EQ(index.compression, "zstd");

  const Payloads payloads = ReadPayloads(path_);
  for (const auto& topic : kTopics) ASSERT_EQ(payloads.at(topic).size(), kRounds) << topic;
  testing::Rng rng(kSeed);
  for (uint64_t i = 0; i < kRounds; ++i) {
    const testing::Round round = testing::MakeRound(rng, i);
    EXPECT_TRUE(Decode<msg::sensor::RgbdFrame>(payloads.at("terrain/frames")[i]) == round.frame) << i;
    EXPECT_TRUE(Decode<msg::slam::CameraPose>(payloads.at("terrain/camera_pose")[i]) == round.pose) << i;
    EXPECT_TRUE(Decode<msg::blocks::BlockFeatureBatch>(payloads.at("terrain/block_features")[i]) == round.features) << i;
    EXPECT_TRUE(Decode<msg::grid::GridTile>(payloads.at("terrain/grid_tiles")[i]) == round.tile) << i;
  }
}

TEST_F(RecorderTest, ReplayIntoAFreshSubscriberIsBitForBitAndInOrder) {
  const Payloads recorded = ReadPayloads(path_);
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  transport::Participant participant(options);
  std::mutex mutex;
  Payloads received;
  std::vector<std::unique_ptr<transport::RawSubscriber>> subscribers;
  for (const auto& t : transport::AllTopics()) {
    if (std::find(kTopics.begin(), kTopics.end(), t.name) == kTopics.end()) continue;
    const std::string profile = t.qos_profile == "sensor_stream" ? "sensor_stream_reliable" : t.qos_profile;
    subscribers.push_back(std::make_unique<transport::RawSubscriber>(
        participant, t.name, t.type_name, profile,
        [&, name = t.name](const transport::RawSample& s, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(mutex);
          received[name].push_back(s.payload);
        }));
  }
  ChildProcess replay({Recorder(), "replay", path_, "--domain", Domain(), "--max-rate",
                       "--qos-map", "sensor_stream=sensor_stream_reliable", "--wait-subscribers", "1",
                       "--wait", "30"});
  ASSERT_EQ(replay.Wait(120s), 0) << replay.Output() << replay.ErrorOutput();
  EXPECT_NE(replay.Output().find("replayed " + std::to_string(kRounds * kTopics.size()) + " messages"),
            std::string::npos) << replay.Output();
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  auto complete = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& topic : kTopics) {
      if (received[topic].size() < kRounds) return false;
    }
    return true;
  };
  while (!complete() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(20ms);
  std::lock_guard<std::mutex> lock(mutex);
  for (const auto& topic : kTopics) {
    ASSERT_EQ(received[topic].size(), kRounds) << topic;
    for (size_t i = 0; i < kRounds; ++i) {
      ASSERT_EQ(received[topic][i], recorded.at(topic)[i]) << topic << " message " << i << " differs";
    }
  }
}

TEST_F(RecorderTest, ReplayPausesOnSigusr1AndKeepsTheTiming) {
  // At recorded speed the 30 rounds take about 0.6 s; a 1.5 s pause must show in the wall time.
  ChildProcess replay({Recorder(), "replay", path_, "--domain", Domain(), "--wait", "0",
                       "--topics", "terrain/camera_pose"});
  ASSERT_TRUE(replay.WaitForOutput("REPLAYING", 30s)) << replay.ErrorOutput();
  replay.Signal(SIGUSR1);
  ASSERT_TRUE(replay.WaitForOutput("PAUSED", 10s)) << replay.Output();
  std::this_thread::sleep_for(1500ms);
  replay.Signal(SIGUSR1);
  ASSERT_TRUE(replay.WaitForOutput("RESUMED", 10s)) << replay.Output();
  ASSERT_EQ(replay.Wait(60s), 0) << replay.Output() << replay.ErrorOutput();
  const std::string out = replay.Output();
  EXPECT_NE(out.find("replayed 30 messages"), std::string::npos) << out;
  const auto at = out.find(" messages in ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_GT(std::stod(out.substr(at + 13)), 1.5) << out;
}

TEST_F(RecorderTest, InfoShowsTopicsCountsAndRates) {
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({Recorder(), "info", path_}, &out, &err), 0) << err;
  EXPECT_NE(out.find("Messages:          120"), std::string::npos) << out;
  EXPECT_NE(out.find("every record and CRC checked"), std::string::npos) << out;
  for (const auto& topic : kTopics) {
    EXPECT_NE(out.find("Topic: " + topic + " |"), std::string::npos) << out;
  }
  EXPECT_NE(out.find("Type: terrain::msg::sensor::RgbdFrame | Count: 30 | Rate: "), std::string::npos) << out;
  EXPECT_NE(out.find("QoS: map_state | Serialization: cdr"), std::string::npos) << out;
  EXPECT_NE(out.find("Chunks:"), std::string::npos) << out;
}

TEST_F(RecorderTest, TruncatedRecordingIsAClearErrorAndRecoverFixesIt) {
  const std::string copy = path_ + ".cut.mcap";
  std::ifstream in(path_, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  {
    std::ofstream out(copy, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() * 2 / 3));
  }
  std::string out, err;
  EXPECT_EQ(testing::RunCommand({Recorder(), "info", copy}, &out, &err), 1);
  EXPECT_NE(err.find("truncated"), std::string::npos) << err;
  EXPECT_NE(err.find("terrain-recorder recover"), std::string::npos) << err;
  ASSERT_EQ(testing::RunCommand({Recorder(), "recover", copy}, &out, &err), 0) << err;
  EXPECT_NE(out.find("recovered "), std::string::npos) << out;
  ASSERT_EQ(testing::RunCommand({Recorder(), "info", copy}, &out, &err), 0) << err;
  mcap::Reader reader(copy);
  EXPECT_NO_THROW(reader.Validate());
  const auto stats = reader.ComputeStatistics();
  EXPECT_GT(stats.message_count, 0u);
  EXPECT_LT(stats.message_count, kRounds * kTopics.size());
  // A non-MCAP file.
  EXPECT_EQ(testing::RunCommand({Recorder(), "info", testing::SourceDir() + "/README.md"}, &out, &err), 1);
  EXPECT_NE(err.find("not an MCAP file"), std::string::npos) << err;
  std::remove(copy.c_str());
}

TEST_F(RecorderTest, TheMcapProjectsReaderDecodesOurFileAgainstTheEmbeddedSchema) {
  std::string error;
  const std::string dir = testing::PrepareMcapNodeDir(&error);
  ASSERT_FALSE(dir.empty()) << error;
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({"/bin/sh", "-c", "node '" + dir + "/check.mjs' '" + path_ + "' terrain/frames"}, &out, &err), 0)
      << out << err;
  // The first frame, as the peer published it.
  testing::Rng rng(kSeed);
  const testing::Round round = testing::MakeRound(rng, 0);
  EXPECT_NE(out.find("\"ok\":true"), std::string::npos) << out;
  EXPECT_NE(out.find("\"messages\":120"), std::string::npos) << out;
  EXPECT_NE(out.find("\"schema\":\"terrain::msg::sensor::RgbdFrame\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"qos_profile\":\"sensor_stream\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"topic_messages\":30"), std::string::npos) << out;
  EXPECT_NE(out.find("\"frame_index\":\"0\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"width\":32,\"height\":24"), std::string::npos) << out;
  EXPECT_NE(out.find("\"depth\":{\"length\":768,\"first\":" + std::to_string(round.frame.depth()[0]) + "}"),
            std::string::npos) << out;
  EXPECT_NE(out.find("\"rgb\":{\"length\":2304,\"first\":" + std::to_string(round.frame.rgb()[0]) + "}"),
            std::string::npos) << out;
  EXPECT_NE(out.find("\"source\":\"" + round.frame.source() + "\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"stamp_ns\":\"" + std::to_string(round.frame.header().stamp_ns()) + "\""),
            std::string::npos) << out;
}

}  // namespace
}  // namespace terrain
