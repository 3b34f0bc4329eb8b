// terrain-foxglove-bridge as a separate process over real DDS (its own domain): a GridTile, a
// PlanResult and a CameraPose published with the project's transport arrive at a real Foxglove
// WebSocket client as foxglove.Grid, foxglove.SceneUpdate and foxglove.FrameTransform, the grid
// tile also raw (cdr, omgidl schema); a goal published by the client comes back on DDS as a
// PlanRequest from the camera's pose, a cancel as a PlanCancel; the bridge's heartbeat carries
// its counters and its own state appears on /log.
#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <cstring>
#include <mutex>
#include <optional>
#include <thread>

#include <Eigen/Geometry>

#include "foxglove/FrameTransform.pb.h"
#include "foxglove/Grid.pb.h"
#include "foxglove/Log.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "terrain/service/heartbeat.h"
#include "terrain/testing/foxglove_client.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
using testing::FoxgloveTestClient;

msg::grid::GridTile MakeTile() {
  msg::grid::GridTile t;
  t.header().frame_id("map");
  t.header().stamp_ns(1000);
  t.key().x(1);
  t.key().y(2);
  t.version(3);
  t.resolution(0.015);
  t.size_x(64);
  t.size_y(64);
  t.origin_x(1 * 64 * 0.015);
  t.origin_y(2 * 64 * 0.015);
  t.catalogue("outdoor");
  for (int i = 0; i < 64 * 64; ++i) {
    t.heights().push_back(0.01f * static_cast<float>(i % 50));
    t.labels().push_back(static_cast<uint8_t>(i % 8));
  }
  return t;
}

msg::plan::PlanResult MakePlan() {
  msg::plan::PlanResult r;
  r.header().frame_id("map");
  r.request_id("dds-plan");
  r.status(msg::plan::PLAN_OK);
  for (int i = 0; i < 4; ++i) {
    msg::common::Point2 p;
    p.x(1.0 + 0.2 * i);
    p.y(2.0);
    r.coarse_path().push_back(p);
  }
  msg::plan::RobotState s;
  s.body() = {1.0, 2.0, 0.1, 0, 0, 0};
  for (int leg = 0; leg < 6; ++leg) {
    s.feet()[leg].x(1.0 + 0.05 * leg);
    s.feet()[leg].y(2.1);
    s.feet()[leg].z(0.0);
    s.support()[leg] = true;
  }
  r.states().push_back(s);
  r.statistics().length_m(0.6);
  return r;
}

std::optional<uint16_t> PortFrom(const std::string& output) {
  const std::string marker = "terrain-foxglove-bridge ready on port ";
  const auto at = output.find(marker);
  if (at == std::string::npos) return std::nullopt;
  return static_cast<uint16_t>(std::stoi(output.substr(at + marker.size())));
}

TEST(FoxgloveBridgeNodeTest, PipelineTopicsReachFoxgloveAndGoalsComeBackAsPlanRequests) {
  const int domain = testing::TestDomain();
  testing::ChildProcess bridge({testing::BinDir() + "/terrain-foxglove-bridge", "--domain",
                                std::to_string(domain), "--port", "0", "--log-level", "info"});
  ASSERT_TRUE(bridge.WaitForOutput("terrain-foxglove-bridge ready on port", 30s))
      << bridge.ErrorOutput();
  const auto port = PortFrom(bridge.Output());
  ASSERT_TRUE(port) << bridge.Output();

  transport::TransportOptions options;
  options.set_domain_id(domain);
  transport::Participant participant(options);
  transport::Publisher<msg::grid::GridTile> tiles(participant, transport::topics::kGridTiles);
  transport::Publisher<msg::plan::PlanResult> plans(participant, transport::topics::kPlanResult);
  transport::Publisher<msg::slam::CameraPose> poses(participant, transport::topics::kCameraPose);
  std::mutex mutex;
  std::vector<msg::plan::PlanRequest> requests;
  std::vector<msg::plan::PlanCancel> cancels;
  std::optional<msg::system::Heartbeat> bridge_heartbeat;
  transport::Subscriber<msg::plan::PlanRequest> request_sub(
      participant, transport::topics::kPlanRequest,
      [&](const msg::plan::PlanRequest& r, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        requests.push_back(r);
      });
  transport::Subscriber<msg::plan::PlanCancel> cancel_sub(
      participant, transport::topics::kPlanCancel,
      [&](const msg::plan::PlanCancel& c, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        cancels.push_back(c);
      });
  transport::Subscriber<msg::system::Heartbeat> heartbeat_sub(
      participant, transport::topics::kHeartbeat,
      [&](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
        if (h.service() != "terrain-foxglove-bridge") return;
        std::lock_guard<std::mutex> lock(mutex);
        bridge_heartbeat = h;
      });

  FoxgloveTestClient client(*port);
  auto grid_channel = client.WaitForChannel("/grid", 10s);
  auto plan_channel = client.WaitForChannel("/plan", 10s);
  auto tf_channel = client.WaitForChannel("/tf", 10s);
  auto log_channel = client.WaitForChannel("/log", 10s);
  auto raw_channel = client.WaitForChannel("terrain/grid_tiles", 10s);
  ASSERT_TRUE(grid_channel && plan_channel && tf_channel && log_channel && raw_channel);
  EXPECT_EQ(raw_channel->at("encoding"), "cdr");
  EXPECT_EQ(raw_channel->at("schemaEncoding"), "omgidl");
  EXPECT_EQ(raw_channel->at("schemaName"), "terrain::msg::grid::GridTile");
  EXPECT_NE(raw_channel->at("schema").get<std::string>().find("struct GridTile"),
            std::string::npos);
  client.Subscribe(1, grid_channel->at("id"));
  client.Subscribe(2, plan_channel->at("id"));
  client.Subscribe(3, tf_channel->at("id"));
  client.Subscribe(4, log_channel->at("id"));
  client.Subscribe(5, raw_channel->at("id"));
  // The server handles a client's messages in order: once the answer to this one is back, the
  // subscriptions above are in place (the raw channel has no catch-up for late subscribers).
  client.SendJson({{"op", "barrier"}});
  ASSERT_TRUE(client.WaitForStatus("unknown op 'barrier'", 10s));

  // Typed + raw reader of the bridge on each topic.
  ASSERT_TRUE(tiles.WaitForSubscribers(2, 20s)) << bridge.ErrorOutput();
  ASSERT_TRUE(plans.WaitForSubscribers(2, 20s)) << bridge.ErrorOutput();
  ASSERT_TRUE(poses.WaitForSubscribers(2, 20s)) << bridge.ErrorOutput();
  const msg::grid::GridTile tile = MakeTile();
  tiles.Write(tile);
  auto grid = client.WaitForData(1, 20s);
  ASSERT_TRUE(grid) << bridge.ErrorOutput();
  foxglove::Grid g;
  ASSERT_TRUE(g.ParseFromString(grid->payload));
  EXPECT_EQ(g.column_count(), 64u);
  EXPECT_DOUBLE_EQ(g.pose().position().x(), tile.origin_x());
  EXPECT_DOUBLE_EQ(g.pose().position().y(), tile.origin_y());
  ASSERT_EQ(g.data().size(), 9u * 64 * 64);
  for (size_t i = 0; i < 64 * 64; ++i) {
    float h;
    std::memcpy(&h, g.data().data() + i * 9, 4);  // little-endian host
    EXPECT_EQ(h, tile.heights()[i]) << i;
    EXPECT_EQ(static_cast<uint8_t>(g.data()[i * 9 + 4]), tile.labels()[i]) << i;
  }
  auto raw = client.WaitForData(5, 20s);
  ASSERT_TRUE(raw);
  ASSERT_GT(raw->payload.size(), 4u * 64 * 64);
  EXPECT_EQ(raw->payload[0], 0x00);  // CDR encapsulation: CDR_LE
  EXPECT_EQ(raw->payload[1], 0x01);

  plans.Write(MakePlan());
  auto plan = client.WaitForData(2, 20s);
  ASSERT_TRUE(plan);
  foxglove::SceneUpdate update;
  ASSERT_TRUE(update.ParseFromString(plan->payload));
  ASSERT_EQ(update.entities_size(), 1);
  EXPECT_EQ(update.entities(0).id(), "plan/dds-plan");
  EXPECT_EQ(update.entities(0).lines(0).points_size(), 4);
  EXPECT_EQ(update.entities(0).spheres_size(), 6);

  // The robot at (1.2, 2.3), camera looking along the map's +x (optical z = map x).
  msg::slam::CameraPose pose;
  pose.header().frame_id("map");
  pose.state(msg::slam::TRACKING);
  pose.camera_to_map().position().x(1.2);
  pose.camera_to_map().position().y(2.3);
  pose.camera_to_map().position().z(0.3);
  const Eigen::Matrix3d r = (Eigen::Matrix3d() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
  const Eigen::Quaterniond q(r);
  pose.camera_to_map().orientation().x(q.x());
  pose.camera_to_map().orientation().y(q.y());
  pose.camera_to_map().orientation().z(q.z());
  pose.camera_to_map().orientation().w(q.w());
  poses.Write(pose);
  auto tf = client.WaitForData(3, 20s);
  ASSERT_TRUE(tf);
  foxglove::FrameTransform t;
  ASSERT_TRUE(t.ParseFromString(tf->payload));
  EXPECT_EQ(t.parent_frame_id(), "map");
  EXPECT_EQ(t.child_frame_id(), "camera");
  EXPECT_DOUBLE_EQ(t.translation().x(), 1.2);

  // A goal inside the tile ([0.96, 1.92] x [1.92, 2.88] m).
  client.Advertise(20, "/goal", "json", "foxglove.PoseInFrame");
  client.Advertise(21, "/goal_cancel", "json", "");
  client.Publish(20, R"({"frame_id": "map", "pose": {"position": {"x": 1.8, "y": 2.7, "z": 0},
                         "orientation": {"x": 0, "y": 0, "z": 0.7071067811865476, "w": 0.7071067811865476}}})");
  ASSERT_TRUE(client.WaitForStatus("sent: from", 10s)) << bridge.ErrorOutput();
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  std::optional<msg::plan::PlanRequest> request;
  while (!request && std::chrono::steady_clock::now() < deadline) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!requests.empty()) request = requests.front();
    }
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(request) << "no PlanRequest on DDS";
  EXPECT_LE(request->request_id().size(), 11u);
  EXPECT_NEAR(request->start().x(), 1.2, 1e-9);
  EXPECT_NEAR(request->start().y(), 2.3, 1e-9);
  EXPECT_NEAR(request->start().yaw(), 0.0, 1e-9);
  EXPECT_NEAR(request->goal().x(), 1.8, 1e-9);
  EXPECT_NEAR(request->goal().y(), 2.7, 1e-9);
  EXPECT_NEAR(request->goal().yaw(), M_PI / 2, 1e-9);
  // Outside the map: rejected, nothing on DDS.
  client.Publish(20, R"({"frame_id": "map", "pose": {"position": {"x": 50, "y": 2.7}}})");
  EXPECT_TRUE(client.WaitForStatus("outside the known map", 10s));

  client.Publish(21, "{}");
  ASSERT_TRUE(client.WaitForStatus("cancel sent", 10s));
  bool cancelled = false;
  const auto cancel_deadline = std::chrono::steady_clock::now() + 20s;
  while (!cancelled && std::chrono::steady_clock::now() < cancel_deadline) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      cancelled = !cancels.empty() && cancels.front().request_id() == request->request_id();
    }
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_TRUE(cancelled);
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(requests.size(), 1u);
  }

  // The bridge's own heartbeat: a /log line and counters.
  bool logged = false;
  for (size_t i = 0; i < 50 && !logged; ++i) {
    for (const auto& d : client.AllData(4)) {
      foxglove::Log line;
      logged =
          logged || (line.ParseFromString(d.payload) && line.name() == "terrain-foxglove-bridge");
    }
    if (!logged) std::this_thread::sleep_for(100ms);
  }
  EXPECT_TRUE(logged);
  uint64_t clients = 0, sent = 0, goals = 0;
  for (int i = 0; i < 50; ++i) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (bridge_heartbeat) {
        service::HeartbeatCounter(*bridge_heartbeat, "clients", &clients);
        service::HeartbeatCounter(*bridge_heartbeat, "messages_sent", &sent);
        service::HeartbeatCounter(*bridge_heartbeat, "goals_sent", &goals);
      }
    }
    if (clients >= 1 && sent > 0 && goals >= 1) break;
    std::this_thread::sleep_for(100ms);
  }
  EXPECT_GE(clients, 1u);
  EXPECT_GT(sent, 0u);
  EXPECT_EQ(goals, 1u);

  bridge.Signal(SIGTERM);
  EXPECT_EQ(bridge.Wait(10s), 0) << bridge.ErrorOutput();
}

}  // namespace
}  // namespace terrain
