// Our Fast DDS transport against a real Eclipse Cyclone DDS 0.10 participant
// (terrain-cyclone-peer, types from Cyclone's idlc on idl/ unchanged), on one domain: Cyclone
// reads what our Publisher writes (a plain and two keyed, transient-local topics) and our
// Subscriber, content-filtered too, reads what Cyclone writes. Both participant profiles:
// shared memory + UDP (the default; Cyclone only speaks UDP) and UDP only.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/grid_files.h"
#include "terrain/testing/planner_samples.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::string PeerPath() { return testing::BinDir() + "/../tests/terrain-cyclone-peer"; }

transport::TransportOptions Options(const std::string& participant_profile) {
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  options.set_participant_profile(participant_profile);
  options.set_participant_name("cyclone_interop_test");
  return options;
}

std::string Format(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* format, ...) {
  char buffer[1024];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  return buffer;
}

msg::common::Header MakeHeader(int64_t stamp_ns, uint64_t sequence_number) {
  msg::common::Header header;
  header.stamp_ns(stamp_ns);
  header.frame_id("map");
  header.sequence_number(sequence_number);
  return header;
}

msg::grid::GridTile MakeTile(int32_t x, int32_t y, uint64_t version) {
  msg::grid::GridTile tile;
  tile.header(MakeHeader(1700000000000000000LL + x, 100 + version));
  tile.key().x(x);
  tile.key().y(y);
  tile.version(version);
  tile.resolution(0.015);
  tile.origin_x(0.72 * x);
  tile.origin_y(0.72 * y);
  tile.size_x(2);
  tile.size_y(3);
  tile.heights({0.25f, 0.5f, -0.75f, 1.0f, 0.125f, static_cast<float>(x)});
  tile.labels({1, 2, 3, 4, 5, static_cast<uint8_t>(version)});
  tile.catalogue("outdoor");
  return tile;
}

// The line terrain-cyclone-peer prints for a tile (its printf formats, from our values).
std::string TileLine(const msg::grid::GridTile& t) {
  double height_sum = 0;
  for (float h : t.heights()) height_sum += h;
  uint64_t label_sum = 0;
  for (uint8_t l : t.labels()) label_sum += l;
  return Format(
      "grid_tile key=%d,%d version=%llu resolution=%.4f origin=%.3f,%.3f size=%ux%u heights=%zu "
      "height_sum=%.3f labels=%zu label_sum=%llu catalogue=%s stamp_ns=%lld frame_id=%s seq=%llu",
      t.key().x(), t.key().y(), static_cast<unsigned long long>(t.version()), t.resolution(),
      t.origin_x(), t.origin_y(), t.size_x(), t.size_y(), t.heights().size(), height_sum,
      t.labels().size(), static_cast<unsigned long long>(label_sum), t.catalogue().c_str(),
      static_cast<long long>(t.header().stamp_ns()), t.header().frame_id().c_str(),
      static_cast<unsigned long long>(t.header().sequence_number()));
}

// terrain-cyclone-peer's PlanDigest, the same sums in the same order.
double PlanDigest(const msg::plan::PlanResult& r) {
  double d = 0;
  for (const auto& p : r.coarse_path()) d += p.x() + 2 * p.y();
  for (const auto& st : r.states()) {
    for (int k = 0; k < 6; ++k) {
      d += st.body()[k] + st.feet()[k].x() + 2 * st.feet()[k].y() + 3 * st.feet()[k].z() +
           (st.support()[k] ? 1 : 0);
    }
  }
  for (const auto& t : r.transitions()) {
    for (const auto& ph : t.phases()) {
      for (int k = 0; k < 6; ++k) {
        d += ph.body_start()[k] + 2 * ph.body_end()[k] + ph.feet_start()[k].x() +
             ph.feet_start()[k].y() + ph.feet_start()[k].z() + (ph.support()[k] ? 1 : 0);
      }
      for (const auto& sw : ph.swings()) {
        d += sw.leg();
        for (const auto& q : sw.points()) d += q.x() + q.y() + q.z();
      }
    }
  }
  d += r.statistics().length_m() + r.statistics().rrt_iterations() + r.statistics().replans();
  for (const auto& c : r.statistics().class_probability()) d += c.class_id() + c.probability();
  return d;
}

class CycloneInteropTest : public ::testing::TestWithParam<std::string> {
 protected:
  void TearDown() override {
    if (peer_ == nullptr) return;
    peer_->CloseStdin();
    peer_->Wait(10s);
    // The regression this test guards: Cyclone refusing our discovery data
    // ("invalid parameter list ... pid 75 (TYPE_INFORMATION) invalid") or any other warning.
    const std::string err = peer_->ErrorOutput();
    EXPECT_EQ(err.find("invalid parameter list"), std::string::npos) << err;
    EXPECT_EQ(peer_->Output().find("ERROR "), std::string::npos) << peer_->Output();
  }

  std::unique_ptr<testing::ChildProcess> StartPeer(std::vector<std::string> args) {
    std::vector<std::string> argv{PeerPath()};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.insert(argv.end(), {"--domain", std::to_string(testing::TestDomain()), "--seconds", "50"});
    return std::make_unique<testing::ChildProcess>(argv);
  }

  std::unique_ptr<testing::ChildProcess> peer_;
};

// Cyclone reads grid tiles (keyed, reliable, transient-local: written before Cyclone existed),
// a camera pose (transient-local) and heartbeats (keyed, best-effort) with every field intact.
TEST_P(CycloneInteropTest, CycloneReadsWhatOurPublishersWrite) {
  transport::Participant participant(Options(GetParam()));
  transport::Publisher<msg::grid::GridTile> tiles(participant, transport::topics::kGridTiles);
  transport::Publisher<msg::slam::CameraPose> poses(participant, transport::topics::kCameraPose);
  transport::Publisher<msg::system::Heartbeat> heartbeats(participant,
                                                          transport::topics::kHeartbeat);
  transport::Publisher<msg::sensor::RgbdFrame> rgbd(participant, transport::topics::kFrames);

  // Two keys, the first in two versions: a late joiner gets the latest of each key.
  const std::vector<msg::grid::GridTile> written{MakeTile(3, -4, 6), MakeTile(5, 6, 1),
                                                 MakeTile(3, -4, 7)};
  for (const auto& tile : written) tiles.Write(tile);
  msg::slam::CameraPose pose;
  pose.header(MakeHeader(1700000000500000000LL, 9));
  pose.frame_index(1234);
  pose.state(msg::slam::TRACKING);
  pose.camera_to_map().position().x(1.5);
  pose.camera_to_map().position().y(-2.25);
  pose.camera_to_map().position().z(0.75);
  pose.camera_to_map().orientation().x(0.0);
  pose.camera_to_map().orientation().y(0.0);
  pose.camera_to_map().orientation().z(0.6);
  pose.camera_to_map().orientation().w(0.8);
  pose.source("groundtruth");
  poses.Write(pose);

  peer_ = StartPeer({"read"});
  ASSERT_TRUE(peer_->WaitForOutput("READY", 20s)) << peer_->Output() << peer_->ErrorOutput();
  for (const char* topic :
       {"terrain/grid_tiles", "terrain/camera_pose", "terrain/heartbeat", "terrain/frames"}) {
    EXPECT_TRUE(peer_->WaitForOutput(std::string("MATCHED ") + topic + " 1", 20s))
        << topic << " not matched by Cyclone:\n"
        << peer_->Output() << peer_->ErrorOutput();
  }
  EXPECT_TRUE(tiles.WaitForSubscribers(1, 10s));
  EXPECT_TRUE(heartbeats.WaitForSubscribers(1, 10s));

  EXPECT_TRUE(peer_->WaitForOutput(TileLine(written[2]), 20s))
      << peer_->Output() << peer_->ErrorOutput();
  EXPECT_TRUE(peer_->WaitForOutput(TileLine(written[1]), 5s)) << peer_->Output();
  EXPECT_TRUE(
      peer_->WaitForOutput("camera_pose frame_index=1234 state=0 position=1.500,-2.250,0.750 "
                           "orientation=0.000,0.000,0.600,0.800"
                           " source=groundtruth stamp_ns=1700000000500000000 frame_id=map seq=9",
                           20s))
      << peer_->Output();

  msg::system::Heartbeat hb;
  hb.header(MakeHeader(1700000000900000000LL, 77));
  hb.instance_id(0x1234567890abcdefULL);
  hb.service("terrain-interop");
  hb.host("hexapod");
  hb.pid(4242);
  hb.state(msg::system::SERVICE_DEGRADED);
  hb.rate_hz(12.5);
  hb.queue_depth(3);
  hb.last_error("none");
  hb.uptime_s(99.25);
  msg::system::Counter frames;
  frames.name("frames");
  frames.value(17);
  msg::system::Counter drops;
  drops.name("drops");
  drops.value(2);
  hb.counters({frames, drops});
  const std::string hb_line =
      "heartbeat instance_id=1311768467294899695 service=terrain-interop host=hexapod pid=4242 "
      "state=2 "
      "rate_hz=12.500 queue_depth=3 last_error=none uptime_s=99.250 counters=2 frames:17 drops:2 "
      "stamp_ns=1700000000900000000 frame_id=map seq=77";
  // Best-effort: written until seen.
  const auto deadline = Clock::now() + 20s;
  bool seen = false;
  while (!seen && Clock::now() < deadline) {
    heartbeats.Write(hb);
    seen = peer_->WaitForOutput(hb_line, 200ms);
  }
  EXPECT_TRUE(seen) << peer_->Output() << peer_->ErrorOutput();
  // Only the latest tile version of key (3,-4): the first was replaced before Cyclone joined.
  EXPECT_EQ(peer_->Output().find(TileLine(written[0])), std::string::npos) << peer_->Output();

  // Unregistering a key (how our transient-local writers bound their history) reaches Cyclone's
  // instance of that key: Fast DDS's key hash (the key's big-endian CDR, 8 bytes) and Cyclone's
  // (XCDR2 big-endian) agree for our keys, all of them fixed-size and at most 16 bytes.
  // Fast DDS 2.9 unregisters with autodispose_unregistered_instances (the DDS default), so
  // Cyclone sees the instance disposed: DDS_NOT_ALIVE_DISPOSED_INSTANCE_STATE (32).
  tiles.Unregister(written[1]);
  EXPECT_TRUE(peer_->WaitForOutput("grid_tile_gone key=5,6 instance_state=32", 10s))
      << peer_->Output();

  // A Kinect-sized frame (1.5 MB: fragmented, best-effort, over UDP to Cyclone even when our
  // profile also has shared memory), written until one arrives whole.
  msg::sensor::RgbdFrame frame;
  frame.header(MakeHeader(1700000001000000000LL, 5));
  frame.header().frame_id("camera");
  frame.frame_index(31);
  frame.intrinsics().fx(525.5);
  frame.intrinsics().width(640);
  frame.intrinsics().height(480);
  frame.depth().resize(640 * 480);
  frame.rgb().resize(3 * 640 * 480);
  unsigned long long depth_sum = 0, rgb_sum = 0;
  for (size_t i = 0; i < frame.depth().size(); ++i) depth_sum += frame.depth()[i] = i % 5003;
  for (size_t i = 0; i < frame.rgb().size(); ++i) rgb_sum += frame.rgb()[i] = i % 251;
  frame.source("sim:interop:1");
  const std::string frame_line = Format(
      "frame frame_index=31 size=640x480 fx=525.50 depth=307200 depth_sum=%llu rgb=921600 "
      "rgb_sum=%llu source=sim:interop:1 stamp_ns=1700000001000000000 frame_id=camera seq=5",
      depth_sum, rgb_sum);
  const auto frame_deadline = Clock::now() + 20s;
  int frames_written = 0;
  seen = false;
  while (!seen && Clock::now() < frame_deadline) {
    rgbd.Write(frame);
    ++frames_written;
    seen = peer_->WaitForOutput(frame_line, 300ms);
  }
  EXPECT_TRUE(seen) << frames_written << " frames written\n" << peer_->Output();
  std::printf("%s: %d frame(s) written until Cyclone had one whole\n", GetParam().c_str(),
              frames_written);
}

// Our Subscriber (and a content-filtered one) reads PlanRequests a Cyclone writer publishes.
TEST_P(CycloneInteropTest, OurSubscribersReadWhatCycloneWrites) {
  transport::Participant participant(Options(GetParam()));
  std::mutex mutex;
  std::map<std::string, msg::plan::PlanRequest> all;
  std::vector<std::string> filtered;
  transport::Subscriber<msg::plan::PlanRequest> requests(
      participant, transport::topics::kPlanRequest,
      [&](const msg::plan::PlanRequest& request, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        all[request.request_id().to_string()] = request;
      });
  // Fast DDS filters a Cyclone writer's samples on the reader's side, with the type objects
  // registered once per process (type_objects.h).
  const transport::ContentFilter far_goals{"goal.x > %0", {"4.5"}};
  transport::Subscriber<msg::plan::PlanRequest> far(
      participant, transport::topics::kPlanRequest,
      [&](const msg::plan::PlanRequest& request, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        filtered.push_back(request.request_id().to_string());
      },
      "", &far_goals);

  peer_ = StartPeer({"write-plan", "--id", "cyc-a", "--id", "cyc-b"});
  ASSERT_TRUE(peer_->WaitForOutput("READY", 20s)) << peer_->Output() << peer_->ErrorOutput();
  ASSERT_TRUE(peer_->WaitForOutput("WROTE cyc-b", 20s)) << peer_->Output() << peer_->ErrorOutput();
  EXPECT_TRUE(requests.WaitForPublishers(1, 10s));
  EXPECT_TRUE(far.WaitForPublishers(1, 10s));
  const auto deadline = Clock::now() + 20s;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (all.size() == 2 && !filtered.empty()) break;
    }
    ASSERT_LT(Clock::now(), deadline)
        << "got " << all.size() << " requests, " << filtered.size() << " filtered\n"
        << peer_->Output() << peer_->ErrorOutput();
    std::this_thread::sleep_for(20ms);
  }
  std::this_thread::sleep_for(300ms);  // a sample the filter should drop would have come by now
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_EQ(filtered, std::vector<std::string>{"cyc-b"});
  for (int i = 0; i < 2; ++i) {
    const std::string id = i == 0 ? "cyc-a" : "cyc-b";
    ASSERT_EQ(all.count(id), 1u) << id;
    const msg::plan::PlanRequest& r = all.at(id);
    EXPECT_EQ(r.header().stamp_ns(), 1700000000123456789LL + i);
    EXPECT_EQ(r.header().frame_id(), "map");
    EXPECT_EQ(r.header().sequence_number(), 41u + i);
    EXPECT_EQ(r.start().x(), 0.5);
    EXPECT_EQ(r.start().y(), -1.25);
    EXPECT_EQ(r.start().yaw(), 0.125);
    EXPECT_EQ(r.goal().x(), 4.0 + i);
    EXPECT_EQ(r.goal().y(), 2.75);
    EXPECT_EQ(r.goal().yaw(), -1.5);
    ASSERT_EQ(r.class_weights().size(), 2u);
    EXPECT_EQ(r.class_weights()[0].class_id(), 3);
    EXPECT_EQ(r.class_weights()[0].weight(), 2.5);
    EXPECT_EQ(r.class_weights()[1].class_id(), 7);
    EXPECT_EQ(r.class_weights()[1].weight(), 0.25);
    EXPECT_FALSE(r.options().geometric_only());
    EXPECT_TRUE(r.options().full_plan());
    EXPECT_EQ(r.options().time_limit_s(), 7.5);
    EXPECT_EQ(r.options().gait(), msg::plan::GAIT_WAVE);
    EXPECT_EQ(r.options().replan(), msg::plan::REPLAN_ON_PATH);
  }
}

// A Cyclone writer that offers XCDR2 only (dds_qset_data_representation) is not one Fast DDS
// 2.9 can read (fastcdr 1.0 decodes XCDR1 only). Measured: Fast DDS 2.9 ignores the writer's
// DATA_REPRESENTATION and counts it as matched, while Cyclone refuses our reader (which
// announces none: XCDR1 only) as an incompatible QoS and sends it nothing. No sample arrives,
// none garbled.
TEST_P(CycloneInteropTest, Xcdr2OnlyCycloneWriterIsRefusedNotMisread) {
  transport::Participant participant(Options(GetParam()));
  std::mutex mutex;
  size_t received = 0;
  transport::Subscriber<msg::plan::PlanRequest> requests(
      participant, transport::topics::kPlanRequest,
      [&](const msg::plan::PlanRequest&, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        ++received;
      });
  peer_ = StartPeer({"write-plan", "--xcdr2", "--id", "cyc-x"});
  ASSERT_TRUE(peer_->WaitForOutput("READY", 20s)) << peer_->Output() << peer_->ErrorOutput();
  EXPECT_TRUE(peer_->WaitForOutput(
      "INCOMPATIBLE_QOS terrain/plan_request policy=data_representation count=1", 20s))
      << peer_->Output();
  std::this_thread::sleep_for(1s);
  EXPECT_EQ(peer_->Output().find("WROTE"), std::string::npos) << peer_->Output();
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_EQ(received, 0u);
}

// Our services, not just the transport: terrain-grid (restored from a snapshot of a 6 m x 4.5 m
// lawn) publishes its tiles, terrain-planner plans on them. One Cyclone program reads the tiles
// and heartbeats of those services; another writes a PlanRequest that terrain-planner answers,
// and reads the PlanResult (the largest of our types: sequences of structs with arrays).
TEST(CycloneServicesTest, CycloneReadsOurServicesAndTerrainPlannerAnswersIt) {
  const std::string dir = ::testing::TempDir() + "/cyclone_services";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir + "/grid");
  grid::ElevationGrid lawn;
  testing::FillLawnGrid(&lawn);
  grid_server::WriteGridSnapshot(lawn, dir + "/grid/" + grid_server::kSnapshotFileName);
  const std::string domain = std::to_string(testing::TestDomain());
  testing::ChildProcess reader({PeerPath(), "read", "--domain", domain, "--seconds", "50"});
  ASSERT_TRUE(reader.WaitForOutput("READY", 20s)) << reader.Output() << reader.ErrorOutput();
  testing::ChildProcess grid_server(
      {testing::BinDir() + "/terrain-grid", "--domain", domain, "--snapshot", dir + "/grid"});
  ASSERT_TRUE(grid_server.WaitForOutput("terrain-grid ready", 30s)) << grid_server.ErrorOutput();
  testing::ChildProcess planner({testing::BinDir() + "/terrain-planner", "--domain", domain});
  ASSERT_TRUE(planner.WaitForErrorOutput("ready", 30s)) << planner.ErrorOutput();

  // terrain-grid's tiles and both services' heartbeats, as a Cyclone subscriber sees them.
  EXPECT_TRUE(reader.WaitForOutput("grid_tile key=", 20s)) << reader.Output();
  EXPECT_TRUE(reader.WaitForOutput("service=terrain-grid", 20s)) << reader.Output();
  EXPECT_TRUE(reader.WaitForOutput("service=terrain-planner", 20s)) << reader.Output();

  // Our own view of the answer, to compare with Cyclone's.
  transport::Participant participant(Options("terrain_participant"));
  std::mutex mutex;
  std::map<std::string, msg::plan::PlanResult> results;
  transport::Subscriber<msg::plan::PlanResult> result_reader(
      participant, transport::topics::kPlanResult,
      [&](const msg::plan::PlanResult& result, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        results[result.request_id().to_string()] = result;
      });
  testing::ChildProcess requester({PeerPath(), "write-plan", "--id", "cyc-p", "--route",
                                   "0.5,2.25,5.5,2.25", "--domain", domain, "--seconds", "50"});
  ASSERT_TRUE(requester.WaitForOutput("WROTE cyc-p", 20s))
      << requester.Output() << requester.ErrorOutput();
  // PLAN_OK (0), first answer, with a path.
  ASSERT_TRUE(requester.WaitForOutput("plan_result request_id=cyc-p status=0 revision=0", 40s))
      << requester.Output() << requester.ErrorOutput() << "\nplanner:\n"
      << planner.ErrorOutput();
  const std::string out = requester.Output();
  const size_t at = out.find("plan_result request_id=cyc-p");
  const std::string line = out.substr(at, out.find('\n', at) - at);
  std::printf("%s\n", line.c_str());
  EXPECT_EQ(line.find("coarse_path=0 "), std::string::npos) << line;
  EXPECT_EQ(line.find("states=0 "), std::string::npos) << line;
  const auto deadline = Clock::now() + 10s;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (results.count("cyc-p")) break;
    }
    ASSERT_LT(Clock::now(), deadline) << "our Subscriber got no PlanResult for cyc-p";
    std::this_thread::sleep_for(20ms);
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    const msg::plan::PlanResult& ours = results.at("cyc-p");
    EXPECT_NE(line.find(Format("coarse_path=%zu states=%zu transitions=%zu digest=%.9g ",
                               ours.coarse_path().size(), ours.states().size(),
                               ours.transitions().size(), PlanDigest(ours))),
              std::string::npos)
        << line;
  }
  EXPECT_NE(planner.ErrorOutput().find("cyc-p"), std::string::npos) << planner.ErrorOutput();
  for (testing::ChildProcess* peer : {&reader, &requester}) {
    peer->CloseStdin();
    EXPECT_EQ(peer->Wait(10s), 0);
    EXPECT_EQ(peer->ErrorOutput().find("invalid parameter list"), std::string::npos)
        << peer->ErrorOutput();
  }
}

INSTANTIATE_TEST_SUITE_P(Profiles, CycloneInteropTest,
                         ::testing::Values("terrain_participant", "terrain_participant_udp"));

}  // namespace
}  // namespace terrain
