// Transport over real DDS between two processes: this test and terrain-dds-peer.
#include <gtest/gtest.h>

#include <algorithm>
#include <condition_variable>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "terrain/testing/process.h"
#include "terrain/testing/random_samples.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/shm_ports.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/type_support.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using transport::Participant;
using transport::Publisher;
using transport::Subscriber;
using transport::Topic;

std::string PeerPath() { return testing::BinDir() + "/../tests/terrain-dds-peer"; }

transport::TransportOptions Options(const std::string& participant_profile = "terrain_participant") {
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  options.set_participant_profile(participant_profile);
  return options;
}

class EchoPeerTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    peer_ = std::make_unique<testing::ChildProcess>(std::vector<std::string>{
        PeerPath(), "echo", "--domain", std::to_string(testing::TestDomain()),
        "--participant-profile", GetParam(), "--qos-profile", "request_reply"});
    ASSERT_TRUE(peer_->WaitForOutput("READY", 20s)) << peer_->ErrorOutput();
    participant_ = std::make_unique<Participant>(Options(GetParam()));
  }
  void TearDown() override {
    participant_.reset();
    peer_.reset();
  }

  template <typename T>
  void ExpectRoundTrip(const std::string& name, const T& sample) {
    Subscriber<T> out(*participant_, Topic<T>{"test/echo_out/" + name, "request_reply"});
    Publisher<T> in(*participant_, Topic<T>{"test/echo_in/" + name, "request_reply"});
    ASSERT_TRUE(in.WaitForSubscribers(1, 20s)) << name;
    ASSERT_TRUE(out.WaitForPublishers(1, 20s)) << name;
    in.Write(sample);
    T received;
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    bool got = false;
    while (!got && std::chrono::steady_clock::now() < deadline) {
      out.WaitForData(200ms);
      got = out.Take(&received);
    }
    ASSERT_TRUE(got) << name << " did not come back";
    EXPECT_TRUE(received == sample) << name << " changed on the round trip";
  }

  std::unique_ptr<testing::ChildProcess> peer_;
  std::unique_ptr<Participant> participant_;
};

TEST_P(EchoPeerTest, EveryWireTypeRoundTripsWithAllFieldsEqual) {
  testing::Rng rng(20261212);
  auto check = [&](auto sample, const std::string& name) {
    testing::Fill(&sample, rng);
    ExpectRoundTrip(name, sample);
  };
  check(msg::sensor::RgbdFrame{}, "RgbdFrame");
  check(msg::slam::CameraPose{}, "CameraPose");
  check(msg::blocks::BlockFeatureBatch{}, "BlockFeatureBatch");
  check(msg::blocks::BlockLabelBatch{}, "BlockLabelBatch");
  check(msg::blocks::VoxelColumns{}, "VoxelColumns");
  check(msg::grid::GridTile{}, "GridTile");
  check(msg::grid::GridQueryRequest{}, "GridQueryRequest");
  check(msg::grid::GridQueryReply{}, "GridQueryReply");
  check(msg::plan::PlanRequest{}, "PlanRequest");
  check(msg::plan::PlanCancel{}, "PlanCancel");
  check(msg::plan::PlanResult{}, "PlanResult");
  check(msg::plan::PlanProgress{}, "PlanProgress");
  check(msg::system::Heartbeat{}, "Heartbeat");
}

TEST_P(EchoPeerTest, FourMegabyteFrameArrivesIntactOnReliableTopic) {
  testing::Rng rng(4);
  msg::sensor::RgbdFrame frame;
  // 1024 x 768: 1.5 MiB of depth + 2.25 MiB of colour = 3.75 MiB of payload, ~4 MB on the wire.
  testing::Fill(&frame, rng, 1024, 768);
  ASSERT_GE(frame.depth().size() * 2 + frame.rgb().size(), 3.9e6);
  ExpectRoundTrip("RgbdFrame", frame);
}

// kMoveFromSample: the callback keeps each frame's images without a copy; the reader's buffer,
// moved out of, is deserialised into again for the next sample, so every kept frame stays whole
// (sizes differ, so a buffer reused in place would show).
TEST_P(EchoPeerTest, MovingCallbackKeepsEveryFrameWhole) {
  testing::Rng rng(9);
  std::vector<msg::sensor::RgbdFrame> sent(3);
  const int sizes[][2] = {{320, 240}, {64, 48}, {160, 120}};
  for (size_t i = 0; i < sent.size(); ++i) {
    testing::Fill(&sent[i], rng, sizes[i][0], sizes[i][1]);
    sent[i].frame_index(i);
  }
  std::mutex mutex;
  std::condition_variable arrived;
  std::vector<msg::sensor::RgbdFrame> kept;
  Subscriber<msg::sensor::RgbdFrame> out(
      *participant_, Topic<msg::sensor::RgbdFrame>{"test/echo_out/RgbdFrame", "request_reply"},
      transport::kMoveFromSample, [&](msg::sensor::RgbdFrame&& frame, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        kept.push_back(std::move(frame));
        EXPECT_TRUE(frame.depth().empty() && frame.rgb().empty()) << "the images were copied, not moved";
        arrived.notify_all();
      });
  Publisher<msg::sensor::RgbdFrame> in(*participant_,
                                       Topic<msg::sensor::RgbdFrame>{"test/echo_in/RgbdFrame", "request_reply"});
  ASSERT_TRUE(in.WaitForSubscribers(1, 20s));
  ASSERT_TRUE(out.WaitForPublishers(1, 20s));
  for (const auto& frame : sent) in.Write(frame);
  std::unique_lock<std::mutex> lock(mutex);
  ASSERT_TRUE(arrived.wait_for(lock, 20s, [&] { return kept.size() == sent.size(); })) << kept.size() << " arrived";
  for (size_t i = 0; i < sent.size(); ++i) EXPECT_TRUE(kept[i] == sent[i]) << "frame " << i << " changed";
}

INSTANTIATE_TEST_SUITE_P(Transports, EchoPeerTest,
                         ::testing::Values("terrain_participant", "terrain_participant_udp"));

TEST(TransportTest, LateJoinerReceivesLatestSampleOfEveryKey) {
  constexpr int kKeys = 40;
  constexpr int kVersions = 3;
  testing::ChildProcess publisher({PeerPath(), "publish-tiles", "--domain",
                                   std::to_string(testing::TestDomain()), "--count",
                                   std::to_string(kKeys), "--versions", std::to_string(kVersions)});
  ASSERT_TRUE(publisher.WaitForOutput("READY", 20s)) << publisher.ErrorOutput();
  // The publisher wrote everything before this reader exists.
  Participant participant(Options());
  std::map<int, msg::grid::GridTile> latest;
  std::mutex mutex;
  Subscriber<msg::grid::GridTile> tiles(participant, transport::topics::kGridTiles,
                                   [&](const msg::grid::GridTile& tile, const transport::SampleMeta&) {
                                     std::lock_guard<std::mutex> lock(mutex);
                                     latest[tile.key().x()] = tile;
                                   });
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (static_cast<int>(latest.size()) == kKeys) break;
    }
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "got " << latest.size() << " keys";
    std::this_thread::sleep_for(20ms);
  }
  std::this_thread::sleep_for(300ms);  // nothing older may arrive after the latest
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_EQ(static_cast<int>(latest.size()), kKeys);
  for (const auto& [k, tile] : latest) {
    EXPECT_EQ(tile.key().y(), -k);
    EXPECT_EQ(tile.version(), static_cast<uint64_t>(kVersions)) << "key " << k;
    EXPECT_FLOAT_EQ(tile.heights().at(0), static_cast<float>(k * 100 + kVersions));
  }
}

// RenewIfWritersLost: nothing while the writer is there; a new reader once every writer is
// gone (the peer killed); the new reader hears the next writer's transient-local samples.
TEST(TransportTest, ReaderRenewedWhenEveryWriterIsLostHearsTheNextWriter) {
  const auto peer = [](int versions) {
    return std::vector<std::string>{PeerPath(), "publish-tiles", "--domain", std::to_string(testing::TestDomain()),
                                    "--count", "5", "--versions", std::to_string(versions)};
  };
  Participant participant(Options());
  std::map<int, uint64_t> version;
  std::mutex mutex;
  Subscriber<msg::grid::GridTile> tiles(participant, transport::topics::kGridTiles,
                                        [&](const msg::grid::GridTile& tile, const transport::SampleMeta&) {
                                          std::lock_guard<std::mutex> lock(mutex);
                                          version[tile.key().x()] = tile.version();
                                        });
  const auto wait_for = [&](uint64_t v) {
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (version.size() == 5 && std::all_of(version.begin(), version.end(), [&](const auto& kv) { return kv.second == v; }))
          return true;
      }
      std::this_thread::sleep_for(20ms);
    }
    return false;
  };
  EXPECT_FALSE(tiles.RenewIfWritersLost());  // never had a writer
  {
    testing::ChildProcess first(peer(2));
    ASSERT_TRUE(first.WaitForOutput("READY", 20s)) << first.ErrorOutput();
    ASSERT_TRUE(wait_for(2));
    EXPECT_FALSE(tiles.RenewIfWritersLost());  // the writer is there
    first.Signal(SIGTERM);  // exits cleanly: its writer is unmatched at once
    EXPECT_EQ(first.Wait(20s), 0) << first.ErrorOutput();
  }
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  bool renewed = false;
  while (!renewed && std::chrono::steady_clock::now() < deadline) {
    renewed = tiles.RenewIfWritersLost();
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(renewed) << "the reader never saw its writer go";
  EXPECT_EQ(tiles.renewals(), 1u);
  EXPECT_FALSE(tiles.RenewIfWritersLost());  // no writer, but none lost since the renewal
  testing::ChildProcess second(peer(3));
  ASSERT_TRUE(second.WaitForOutput("READY", 20s)) << second.ErrorOutput();
  EXPECT_TRUE(wait_for(3)) << "the new reader did not get the next writer's samples";
  EXPECT_EQ(tiles.MatchedPublishers(), 1u);
}

TEST(TransportTest, StatusListsServicesFromTheirHeartbeats) {
  testing::ChildProcess service({PeerPath(), "heartbeat", "--domain",
                                 std::to_string(testing::TestDomain())});
  ASSERT_TRUE(service.WaitForOutput("READY", 20s)) << service.ErrorOutput();
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({testing::BinDir() + "/terrain", "status", "--domain",
                                 std::to_string(testing::TestDomain()), "--wait", "1.5"},
                                &out, &err), 0) << err;
  EXPECT_NE(out.find("terrain-dds-peer"), std::string::npos) << out;
  EXPECT_NE(out.find("running"), std::string::npos) << out;
  EXPECT_NE(out.find(std::to_string(service.pid())), std::string::npos) << out;
  EXPECT_NE(out.find("1 service instance(s) on domain " + std::to_string(testing::TestDomain())),
            std::string::npos) << out;
}

TEST(TransportTest, UnusedShmParticipantIdSkipsPortsThatHaveFiles) {
  const std::string dir = ::testing::TempDir() + "/transport_test_shm";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const transport::PortMapping mapping;  // RTPS defaults
  EXPECT_EQ(transport::MetatrafficUnicastPort(mapping, 7, 0), 7400u + 1750u + 10u);
  EXPECT_EQ(transport::UserUnicastPort(mapping, 7, 3), 7400u + 1750u + 11u + 6u);
  EXPECT_EQ(transport::UnusedShmParticipantId(mapping, 7, {}, dir), 0);
  EXPECT_EQ(transport::UnusedShmParticipantId(mapping, 7, {0, 1}, dir), 2);  // ids given out in-process
  const auto touch = [&](const std::string& name) { std::ofstream(dir + "/" + name) << "x"; };
  touch("fastrtps_port9160");      // id 0's metatraffic port (a live or left-over segment)
  touch("fastrtps_port9163_el");   // id 1's user port: only its lock file is left
  touch("sem.fastrtps_port9164_mutex");  // a named mutex alone does not take id 2
  touch("fastrtps_port91650");     // another domain's port, not 9165
  touch("fastrtps_8f3a9c0e11d2b4a7");  // a participant segment
  EXPECT_EQ(transport::UnusedShmParticipantId(mapping, 7, {}, dir), 2);
  touch("fastrtps_port9165_sl");
  EXPECT_EQ(transport::UnusedShmParticipantId(mapping, 7, {}, dir), 3);
  EXPECT_EQ(transport::UnusedShmParticipantId(mapping, 7, {3}, dir), 4);
  // Another segment prefix (Fast DDS domain name), and every id taken.
  EXPECT_EQ(transport::UnusedShmParticipantId(mapping, 7, {}, dir, "other"), 0);
  EXPECT_EQ(transport::UnusedShmParticipantId(mapping, 7, {}, dir, "fastrtps", 2), -1);
  EXPECT_EQ(transport::UnusedShmParticipantId(mapping, 7, {}, dir + "/missing"), 0);
  std::filesystem::remove_all(dir);
}

// Fast DDS 2.9's SHM restart bug (shm_ports.h): a reader killed while listening and started
// again next to a live writer matched it but heard nothing in about a third of the restarts.
// Each restarted reader here must hear the writer's heartbeats.
TEST(TransportTest, ReaderKilledAndRestartedHearsTheLiveWriterAgain) {
  const std::string domain = std::to_string(testing::TestDomain());
  testing::ChildProcess writer({PeerPath(), "heartbeat", "--domain", domain});
  ASSERT_TRUE(writer.WaitForOutput("READY", 20s)) << writer.ErrorOutput();
  for (int round = 0; round < 4; ++round) {
    {
      testing::ChildProcess killed({testing::BinDir() + "/terrain", "status", "--domain", domain, "--wait", "10"});
      std::this_thread::sleep_for(1500ms);  // matched the writer, listening
      ASSERT_TRUE(killed.Running()) << killed.ErrorOutput();
      killed.Signal(SIGKILL);
      killed.Wait(10s);
    }
    std::string out, err;
    // 5 s: the bug leaves the reader deaf for good; a loaded machine (ctest -j2 next to the six
    // services of moving_world_test) can take more than 2.5 s to discover and hear a live writer.
    ASSERT_EQ(testing::RunCommand({testing::BinDir() + "/terrain", "status", "--domain", domain, "--wait", "5"},
                                  &out, &err), 0) << err;
    EXPECT_NE(out.find("terrain-dds-peer"), std::string::npos)
        << "round " << round << ": the restarted reader heard nothing\n" << out << err;
  }
}

// Fuzz finding: a boolean byte other than 0 / 1 made the generated deserialize throw fastcdr's
// BadParamException out of DataReader::take_next_sample (process terminated). Our type
// support refuses such a payload instead; a good payload still decodes.
TEST(TransportTest, MalformedPayloadIsRefusedNotThrown) {
  terrain::msg::plan::PlanRequest request;
  request.request_id("A");
  request.options().full_plan(true);
  transport::DdsType<terrain::msg::plan::PlanRequest>::PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t good(type.getSerializedSizeProvider(&request)());
  ASSERT_TRUE(type.serialize(&request, &good));
  size_t refused = 0;
  for (uint32_t i = 0; i < good.length; ++i) {
    eprosima::fastrtps::rtps::SerializedPayload_t bad(good.length);
    bad.length = good.length;
    std::copy(good.data, good.data + good.length, bad.data);
    bad.data[i] = 2;  // not a boolean, not an encapsulation, ...
    terrain::msg::plan::PlanRequest out;
    bool ok = true;
    EXPECT_NO_THROW(ok = type.deserialize(&bad, &out)) << "byte " << i;
    refused += ok ? 0 : 1;
  }
  EXPECT_GE(refused, 3u);  // the encapsulation's first byte and the two booleans at least
  terrain::msg::plan::PlanRequest out;
  ASSERT_TRUE(type.deserialize(&good, &out));
  EXPECT_EQ(out, request);
}

TEST(TransportTest, BadQosProfileNameIsClearError) {
  Participant participant(Options());
  try {
    Publisher<msg::grid::GridTile> bad(participant, transport::topics::kGridTiles, "no_such_profile");
    FAIL() << "expected TransportError";
  } catch (const transport::TransportError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("QoS profile 'no_such_profile' (data_writer, topic terrain/grid_tiles) not found in"),
              std::string::npos) << what;
    EXPECT_NE(what.find("dds/profiles.xml"), std::string::npos) << what;
  }
  EXPECT_THROW((Subscriber<msg::grid::GridTile>(participant, transport::topics::kGridTiles, {}, "nope")),
               transport::TransportError);

  // The same error from a separate process: exit code 1 and the message on stderr.
  std::string out, err;
  const int code = testing::RunCommand(
      {PeerPath(), "writer", "--domain", std::to_string(testing::TestDomain()), "--qos-profile",
       "no_such_profile"}, &out, &err);
  EXPECT_EQ(code, 1);
  EXPECT_NE(err.find("QoS profile 'no_such_profile'"), std::string::npos) << err;
}

TEST(TransportTest, BadParticipantProfileAndProfilesFileAreClearErrors) {
  try {
    Participant p(Options("no_such_participant"));
    FAIL();
  } catch (const transport::TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("participant profile 'no_such_participant' not found"),
              std::string::npos) << e.what();
  }
  auto options = Options();
  options.set_profiles_file("/nonexistent/profiles.xml");
  try {
    Participant p(options);
    FAIL();
  } catch (const transport::TransportError& e) {
    EXPECT_EQ(std::string(e.what()), "DDS profiles file '/nonexistent/profiles.xml' cannot be opened");
  }
}

}  // namespace
}  // namespace terrain
