// The bridge library with its real Foxglove WebSocket server in-process on an ephemeral port and
// real websocketpp clients (terrain/testing/foxglove_client.h), no DDS: handshake with the
// foxglove.websocket.v1 subprotocol, serverInfo and advertisements with self-contained protobuf
// schemas, a grid tile that decodes to the values fed in (also for a late subscriber), plans,
// camera images (downscaled, rate limited), transforms, heartbeat log lines,
// goals published by a client (protobuf and JSON) that reach the goal sink with the robot's
// pose as start, bad input answered with error statuses while the server goes on, and a client
// that never reads that neither blocks the publisher nor the other client.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <set>
#include <thread>

#include <boost/asio.hpp>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <websocketpp/base64/base64.hpp>

#include "foxglove/FrameTransform.pb.h"
#include "foxglove/Grid.pb.h"
#include "foxglove/Log.pb.h"
#include "foxglove/PoseInFrame.pb.h"
#include "foxglove/RawImage.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "terrain/classes/catalogue.h"
#include "terrain/foxglove_bridge/bridge.h"
#include "terrain/foxglove_bridge/schemas.h"
#include "terrain/testing/foxglove_client.h"

namespace terrain {
namespace foxglove_bridge {
namespace {

using namespace std::chrono_literals;
using testing::FoxgloveTestClient;
using Json = nlohmann::json;

// Everything the peer sends on `socket` until it closes the connection.
std::string ReadUntilClosed(boost::asio::ip::tcp::socket& socket) {
  std::string got;
  boost::system::error_code ec;
  char buf[4096];
  for (;;) {
    const size_t n = socket.read_some(boost::asio::buffer(buf), ec);
    if (ec) break;
    got.append(buf, n);
  }
  return got;
}

grid::TileRaster MakeTile(int32_t kx, int32_t ky, uint32_t size, uint64_t version,
                          uint32_t seed = 1) {
  grid::TileRaster t;
  t.key.x = kx;
  t.key.y = ky;
  t.version = version;
  t.resolution = 0.015;
  t.size_x = size;
  t.size_y = size;
  t.origin_x = kx * size * t.resolution;
  t.origin_y = ky * size * t.resolution;
  t.catalogue = "outdoor";
  const size_t n = static_cast<size_t>(size) * size;
  t.heights.resize(n);
  t.labels.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const uint32_t v = static_cast<uint32_t>(i * 2654435761u + seed);
    t.heights[i] = (v % 7 == 0) ? std::nanf("") : 0.001f * static_cast<float>(v % 500);
    t.labels[i] = (v % 11 == 0) ? 255 : static_cast<uint8_t>(v % 8);
  }
  return t;
}

float CellElevation(const std::string& data, size_t cell) {
  uint32_t bits = 0;
  for (int b = 0; b < 4; ++b)
    bits |= static_cast<uint32_t>(static_cast<uint8_t>(data[cell * 9 + b])) << (8 * b);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Records what the bridge asks the pipeline to do.
struct Sinks {
  std::mutex mutex;
  std::vector<GoalRequest> goals;
  std::vector<std::string> cancels;
};

class FoxgloveBridgeTest : public ::testing::Test {
 protected:
  void StartBridge(BridgeOptions options = BridgeOptions()) {
    options.server.port = 0;
    options.request_prefix = "fgtest";
    core_ = std::make_unique<BridgeCore>(
        options,
        [this](const GoalRequest& r) {
          std::lock_guard<std::mutex> lock(sinks_.mutex);
          sinks_.goals.push_back(r);
        },
        [this](const std::string& id) {
          std::lock_guard<std::mutex> lock(sinks_.mutex);
          sinks_.cancels.push_back(id);
        });
    core_->Start();
    ASSERT_GT(core_->port(), 0);
  }
  uint32_t ChannelId(FoxgloveTestClient& c, const std::string& topic) {
    auto ch = c.WaitForChannel(topic, 5s);
    EXPECT_TRUE(ch.has_value()) << topic << " not advertised";
    return ch ? ch->at("id").get<uint32_t>() : 0;
  }
  // Waits until the server has registered `n` subscribers on `topic`'s channel.
  void WaitForSubscribers(uint32_t channel, size_t n) {
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (core_->server().SubscriberCount(channel) < n &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(5ms);
    }
    ASSERT_GE(core_->server().SubscriberCount(channel), n);
  }
  size_t Goals() {
    std::lock_guard<std::mutex> lock(sinks_.mutex);
    return sinks_.goals.size();
  }
  Sinks sinks_;
  std::unique_ptr<BridgeCore> core_;
};

TEST_F(FoxgloveBridgeTest, HandshakeServerInfoAndSelfContainedSchemas) {
  StartBridge();
  FoxgloveTestClient client(core_->port());
  EXPECT_EQ(client.subprotocol(), kSubprotocol);
  auto info = client.WaitForOp("serverInfo", 5s);
  ASSERT_TRUE(info);
  EXPECT_EQ(info->at("name"), "terrain-foxglove-bridge");
  EXPECT_EQ(info->at("capabilities"), Json::array({"clientPublish"}));
  EXPECT_NE(std::find(info->at("supportedEncodings").begin(), info->at("supportedEncodings").end(),
                      "protobuf"),
            info->at("supportedEncodings").end());

  const std::map<std::string, std::string> expected = {
      {"/grid", "foxglove.Grid"},        {"/grid_coarse", "foxglove.Grid"},
      {"/plan", "foxglove.SceneUpdate"}, {"/tf", "foxglove.FrameTransform"},
      {"/camera", "foxglove.RawImage"},  {"/log", "foxglove.Log"}};
  for (const auto& [topic, schema_name] : expected) {
    auto ch = client.WaitForChannel(topic, 5s);
    ASSERT_TRUE(ch) << topic;
    EXPECT_EQ(ch->at("encoding"), "protobuf");
    EXPECT_EQ(ch->at("schemaEncoding"), "protobuf");
    EXPECT_EQ(ch->at("schemaName"), schema_name);
    // The schema alone (base64 FileDescriptorSet) defines the message: build it in a fresh pool.
    google::protobuf::FileDescriptorSet set;
    ASSERT_TRUE(
        set.ParseFromString(websocketpp::base64_decode(ch->at("schema").get<std::string>())))
        << topic;
    google::protobuf::DescriptorPool pool;
    for (const auto& file : set.file())
      ASSERT_NE(pool.BuildFile(file), nullptr) << topic << ": " << file.name();
    EXPECT_NE(pool.FindMessageTypeByName(schema_name), nullptr) << topic;
  }
  auto progress = client.WaitForChannel("/plan_progress", 5s);
  ASSERT_TRUE(progress);
  EXPECT_EQ(progress->at("encoding"), "json");
  EXPECT_EQ(progress->at("schemaEncoding"), "jsonschema");
}

TEST_F(FoxgloveBridgeTest, ClientWithoutTheSubprotocolIsRefused) {
  StartBridge();
  EXPECT_THROW(FoxgloveTestClient(core_->port(), ""), std::runtime_error);
  FoxgloveTestClient ok(core_->port());  // the server goes on
  EXPECT_TRUE(ok.WaitForOp("serverInfo", 5s));
}

TEST_F(FoxgloveBridgeTest, GridTileDecodesToTheTileFedIn) {
  StartBridge();
  FoxgloveTestClient client(core_->port());
  const uint32_t grid = ChannelId(client, "/grid");
  client.Subscribe(7, grid);
  WaitForSubscribers(grid, 1);
  const grid::TileRaster tile = MakeTile(3, -2, 64, 5);
  core_->OnTile(tile, 1234567890123LL);
  auto data = client.WaitForData(7, 5s);
  ASSERT_TRUE(data);
  EXPECT_GT(data->receive_ns, 0u);
  foxglove::Grid g;
  ASSERT_TRUE(g.ParseFromString(data->payload));
  EXPECT_EQ(g.frame_id(), "map");
  EXPECT_EQ(g.timestamp().seconds(), 1234);
  EXPECT_EQ(g.timestamp().nanos(), 567890123);
  EXPECT_DOUBLE_EQ(g.pose().position().x(), tile.origin_x);
  EXPECT_DOUBLE_EQ(g.pose().position().y(), tile.origin_y);
  EXPECT_EQ(g.column_count(), 64u);
  EXPECT_DOUBLE_EQ(g.cell_size().x(), 0.015);
  EXPECT_EQ(g.cell_stride(), 9u);
  EXPECT_EQ(g.row_stride(), 9u * 64);
  ASSERT_EQ(g.data().size(), 9u * 64 * 64);
  ASSERT_GE(g.fields_size(), 2);
  EXPECT_EQ(g.fields(0).name(), "elevation");
  EXPECT_EQ(g.fields(0).type(), foxglove::PackedElementField::FLOAT32);
  EXPECT_EQ(g.fields(1).name(), "class");
  EXPECT_EQ(g.fields(1).offset(), 4u);
  EXPECT_EQ(g.fields(1).type(), foxglove::PackedElementField::UINT8);
  for (size_t i = 0; i < tile.heights.size(); ++i) {
    const float h = CellElevation(g.data(), i);
    if (std::isnan(tile.heights[i])) {
      EXPECT_TRUE(std::isnan(h)) << i;
    } else {
      EXPECT_EQ(h, tile.heights[i]) << i;
    }
    EXPECT_EQ(static_cast<uint8_t>(g.data()[i * 9 + 4]), tile.labels[i]) << i;
  }
  // A stale version is not sent; a newer one is.
  core_->OnTile(MakeTile(3, -2, 64, 4, 9), 0);
  core_->OnTile(MakeTile(3, -2, 64, 6, 9), 0);
  auto second = client.WaitForData(7, 5s, 1);
  ASSERT_TRUE(second);
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(client.DataCount(7), 2u);

  // A client that subscribes later gets the current map (the latest version of each tile).
  core_->OnTile(MakeTile(4, -2, 64, 1), 0);
  FoxgloveTestClient late(core_->port());
  late.Subscribe(1, ChannelId(late, "/grid"));
  ASSERT_TRUE(late.WaitForData(1, 5s, 1));
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(late.DataCount(1), 2u);
}

// A tile of one height and label everywhere but its first row (unknown).
grid::TileRaster UniformTile(int32_t kx, int32_t ky, uint64_t version, float height,
                             uint8_t label) {
  grid::TileRaster t = MakeTile(kx, ky, 64, version);
  for (size_t i = 0; i < t.heights.size(); ++i) {
    const bool first_row = i < 64;
    t.heights[i] = first_row ? std::nanf("") : height;
    t.labels[i] = first_row ? 255 : label;
  }
  return t;
}

TEST_F(FoxgloveBridgeTest, CoarseGridIsTheWholeMapInOneRateLimitedMessage) {
  BridgeOptions options;
  options.coarse_max_rate_hz = 2.0;
  StartBridge(options);
  // Two tiles side by side: x [0, 0.96) m height 0.1 label 2, x [0.96, 1.92) m height 0.3 label 4.
  core_->OnTile(UniformTile(0, 0, 1, 0.1f, 2), 0);
  core_->OnTile(UniformTile(1, 0, 1, 0.3f, 4), 0);
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(core_->stats().coarse_grids, 0u) << "built although nobody subscribed";

  FoxgloveTestClient client(core_->port());
  const uint32_t coarse = ChannelId(client, "/grid_coarse");
  client.Subscribe(3, coarse);
  auto data = client.WaitForData(3, 5s);
  ASSERT_TRUE(data);
  foxglove::Grid g;
  ASSERT_TRUE(g.ParseFromString(data->payload));
  const auto& outdoor = classes::Catalogue::ByName("outdoor");
  const uint32_t stride = kCoarseCellFixedBytes + static_cast<uint32_t>(outdoor.size());
  EXPECT_EQ(g.frame_id(), "map");
  EXPECT_NEAR(g.cell_size().x(), 0.09, 1e-12);
  EXPECT_EQ(g.cell_stride(), stride);
  // Known fine cells x 0..127, y 1..63 -> coarse columns 0..21 (128 / 6), rows 0..10.
  EXPECT_EQ(g.column_count(), 22u);
  EXPECT_EQ(g.row_stride(), 22u * stride);
  ASSERT_EQ(g.data().size(), 22u * 11u * stride);
  EXPECT_NEAR(g.pose().position().x(), 0.0, 1e-12);
  EXPECT_NEAR(g.pose().position().y(), 0.0, 1e-12);
  ASSERT_EQ(g.fields_size(), static_cast<int>(kCoarseCellFixedBytes - 3 + outdoor.size()));
  EXPECT_EQ(g.fields(6).name(), "known");
  EXPECT_EQ(g.fields(7 + 2).name(), "p_" + outdoor.at(2).name);
  EXPECT_EQ(g.fields(7 + 2).offset(), kCoarseCellFixedBytes + 2);
  auto cell = [&](const std::string& d, uint32_t col, uint32_t row) {
    return d.data() + (static_cast<size_t>(row) * 22 + col) * stride;
  };
  auto u8 = [](const char* p, size_t i) {
    return static_cast<unsigned>(static_cast<uint8_t>(p[i]));
  };
  auto elevation = [](const char* p) {
    float f;
    std::memcpy(&f, p, 4);  // little-endian host
    return f;
  };
  // Column 0, row 1: only the first tile, all fine cells known.
  const char* c01 = cell(g.data(), 0, 1);
  EXPECT_FLOAT_EQ(elevation(c01), 0.1f);
  EXPECT_EQ(u8(c01, 4), 2u);
  EXPECT_EQ(u8(c01, 8), 255u);
  EXPECT_EQ(u8(c01, 9), 255u);
  EXPECT_EQ(u8(c01, kCoarseCellFixedBytes + 2), 255u);
  EXPECT_EQ(u8(c01, kCoarseCellFixedBytes + 4), 0u);
  // Row 0 holds the unknown first fine row: 30 of 36 known.
  EXPECT_EQ(u8(cell(g.data(), 0, 0), 9), static_cast<unsigned>(std::lround(30.0 / 36 * 255)));
  // Column 10 (fine x 60..65) straddles the tiles: max height 0.3, 4 of 6 columns label 2.
  const char* c10 = cell(g.data(), 10, 5);
  EXPECT_FLOAT_EQ(elevation(c10), 0.3f);
  EXPECT_EQ(u8(c10, 4), 2u);
  EXPECT_EQ(u8(c10, kCoarseCellFixedBytes + 2), 170u);  // 4/6 * 255
  EXPECT_EQ(u8(c10, kCoarseCellFixedBytes + 4), 85u);   // 2/6 * 255
  // Column 21 (fine x 126..131, 126 and 127 known): the second tile only.
  const char* c21 = cell(g.data(), 21, 5);
  EXPECT_FLOAT_EQ(elevation(c21), 0.3f);
  EXPECT_EQ(u8(c21, 4), 4u);
  EXPECT_EQ(u8(c21, 9), static_cast<unsigned>(std::lround(12.0 / 36 * 255)));

  // Ten changes within 0.5 s: at most 2 Hz, and the last message holds the last change.
  const size_t before = client.DataCount(3);
  const auto t0 = std::chrono::steady_clock::now();
  for (int v = 2; v <= 11; ++v) {
    core_->OnTile(UniformTile(2, 0, v, 0.01f * v, 1), 0);
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(client.WaitForData(3, 5s, before));
  std::this_thread::sleep_for(1200ms);  // the trailing build after the rate limit
  const double window_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const size_t sent = client.DataCount(3) - before;
  EXPECT_GE(sent, 1u);
  EXPECT_LE(static_cast<double>(sent), 2.0 * window_s + 1) << sent << " in " << window_s << " s";
  foxglove::Grid last;
  ASSERT_TRUE(last.ParseFromString(client.AllData(3).back().payload));
  EXPECT_EQ(last.column_count(), 32u);  // fine x 0..191 -> coarse 0..31
  EXPECT_NEAR(elevation(last.data().data() + (5 * 32 + 30) * stride), 0.11f, 1e-6);

  // A late subscriber gets the latest whole map at once, one message.
  FoxgloveTestClient late(core_->port());
  late.Subscribe(1, ChannelId(late, "/grid_coarse"));
  auto first = late.WaitForData(1, 5s);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->payload, client.AllData(3).back().payload);
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(late.DataCount(1), 1u);
}

TEST_F(FoxgloveBridgeTest, PlanAsSceneUpdate) {
  StartBridge();
  FoxgloveTestClient client(core_->port());
  const uint32_t plan = ChannelId(client, "/plan");
  client.Subscribe(2, plan);
  WaitForSubscribers(plan, 1);
  PlanView view;
  view.request_id = "abc";
  view.status = "ok";
  view.length_m = 1.5;
  view.coarse_path = {{0, 0}, {0.5, 0}, {1.0, 0.2}};
  for (int s = 0; s < 3; ++s) {
    PlanView::State st;
    st.body = {0.5 * s, 0, 0.1, 0, 0, 0.1 * s};
    for (int leg = 0; leg < 6; ++leg) {
      st.feet[leg] = Eigen::Vector3d(0.5 * s + 0.1 * leg, 0.1, 0.0);
      st.support[leg] = (leg + s) % 2 == 0;
    }
    view.states.push_back(st);
  }
  core_->OnPlan(view, 0);
  auto data = client.WaitForData(2, 5s);
  ASSERT_TRUE(data);
  foxglove::SceneUpdate update;
  ASSERT_TRUE(update.ParseFromString(data->payload));
  ASSERT_EQ(update.entities_size(), 1);
  const auto& e = update.entities(0);
  EXPECT_EQ(e.id(), "plan/abc");
  EXPECT_EQ(e.frame_id(), "map");
  ASSERT_EQ(e.lines_size(), 1);
  EXPECT_EQ(e.lines(0).type(), foxglove::LinePrimitive::LINE_STRIP);
  EXPECT_EQ(e.lines(0).points_size(), 3);
  EXPECT_EQ(e.cubes_size(), 3);
  EXPECT_EQ(e.arrows_size(), 3);
  ASSERT_EQ(e.spheres_size(), 18);
  // Support (green) and swing (orange) footholds differ in colour.
  EXPECT_GT(e.spheres(0).color().g(), 0.7);  // state 0, leg 0: support
  EXPECT_GT(e.spheres(1).color().r(), 0.9);  // state 0, leg 1: swing
  EXPECT_DOUBLE_EQ(e.spheres(7).pose().position().x(), 0.5 + 0.1);
  ASSERT_EQ(e.texts_size(), 1);
  EXPECT_NE(e.texts(0).text().find("ok"), std::string::npos);
}

TEST_F(FoxgloveBridgeTest, CameraIsDownscaledAndRateLimitedTfAndLogLines) {
  BridgeOptions options;
  options.camera_max_rate_hz = 1.0;
  options.camera_scale = 0.5;
  StartBridge(options);
  // Without a subscriber the frame is not even converted.
  EXPECT_FALSE(core_->WantFrame());
  FoxgloveTestClient client(core_->port());
  client.Subscribe(1, ChannelId(client, "/camera"));
  client.Subscribe(2, ChannelId(client, "/tf"));
  client.Subscribe(3, ChannelId(client, "/log"));
  WaitForSubscribers(ChannelId(client, "/log"), 1);
  std::vector<uint8_t> rgb(8 * 4 * 3);
  for (size_t i = 0; i < rgb.size(); ++i)
    rgb[i] = static_cast<uint8_t>((i % 3) * 100);  // R 0, G 100, B 200
  ASSERT_TRUE(core_->WantFrame());
  core_->OnFrame(8, 4, rgb, 5);
  EXPECT_FALSE(core_->WantFrame());  // within 1 / max_rate_hz of the last image
  auto image = client.WaitForData(1, 5s);
  ASSERT_TRUE(image);
  foxglove::RawImage img;
  ASSERT_TRUE(img.ParseFromString(image->payload));
  EXPECT_EQ(img.width(), 4u);
  EXPECT_EQ(img.height(), 2u);
  EXPECT_EQ(img.encoding(), "rgb8");
  EXPECT_EQ(img.step(), 12u);
  ASSERT_EQ(img.data().size(), 24u);
  EXPECT_EQ(static_cast<uint8_t>(img.data()[1]), 100);
  EXPECT_EQ(static_cast<uint8_t>(img.data()[2]), 200);
  EXPECT_GE(core_->stats().frames_skipped, 2u);
  core_->OnFrame(8, 4, std::vector<uint8_t>(5), 0);  // wrong size: counted, not shown
  EXPECT_EQ(core_->stats().bad_samples, 1u);

  Eigen::Isometry3d camera = Eigen::Isometry3d::Identity();
  camera.translation() = Eigen::Vector3d(1, 2, 3);
  core_->OnCameraPose(camera, /*tracking=*/false, 0);  // LOST poses are not shown
  core_->OnCameraPose(camera, true, 0);
  auto tf = client.WaitForData(2, 5s);
  ASSERT_TRUE(tf);
  foxglove::FrameTransform t;
  ASSERT_TRUE(t.ParseFromString(tf->payload));
  EXPECT_EQ(t.parent_frame_id(), "map");
  EXPECT_EQ(t.child_frame_id(), "camera");
  EXPECT_DOUBLE_EQ(t.translation().z(), 3.0);
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(client.DataCount(2), 1u);

  // Heartbeats: a line when seen, on a state change and on a new error; not per heartbeat.
  HeartbeatView hb;
  hb.instance_id = 9;
  hb.service = "terrain-grid";
  hb.host = "robot";
  hb.pid = 42;
  hb.state = "running";
  core_->OnHeartbeat(hb, 0);
  core_->OnHeartbeat(hb, 0);
  hb.state = "degraded";
  hb.last_error = "tile (1, 2): bad sizes";
  core_->OnHeartbeat(hb, 0);
  core_->OnHeartbeat(hb, 0);
  ASSERT_TRUE(client.WaitForData(3, 5s, 2));
  std::this_thread::sleep_for(50ms);
  const auto lines = client.AllData(3);
  ASSERT_EQ(lines.size(), 3u);
  foxglove::Log first, change, error;
  ASSERT_TRUE(first.ParseFromString(lines[0].payload));
  ASSERT_TRUE(change.ParseFromString(lines[1].payload));
  ASSERT_TRUE(error.ParseFromString(lines[2].payload));
  EXPECT_EQ(first.name(), "terrain-grid");
  EXPECT_EQ(first.level(), foxglove::Log::INFO);
  EXPECT_NE(change.message().find("running -> degraded"), std::string::npos) << change.message();
  EXPECT_EQ(change.level(), foxglove::Log::WARNING);
  EXPECT_EQ(error.level(), foxglove::Log::ERROR);
  EXPECT_NE(error.message().find("bad sizes"), std::string::npos);
  // A later subscriber gets the lines so far.
  FoxgloveTestClient late(core_->port());
  late.Subscribe(1, ChannelId(late, "/log"));
  EXPECT_TRUE(late.WaitForData(1, 5s, 2));
}

TEST_F(FoxgloveBridgeTest, GoalsBecomePlanRequestsFromTheRobotPose) {
  StartBridge();
  FoxgloveTestClient client(core_->port());
  ASSERT_TRUE(client.WaitForOp("serverInfo", 5s));
  client.Advertise(10, "/goal", "protobuf", "foxglove.PoseInFrame");
  client.Advertise(11, "/goal", "json", "foxglove.PoseInFrame");
  client.Advertise(12, "/goal_cancel", "json", "");
  auto pose_bytes = [](double x, double y, double yaw) {
    foxglove::PoseInFrame p;
    p.set_frame_id("map");
    p.mutable_pose()->mutable_position()->set_x(x);
    p.mutable_pose()->mutable_position()->set_y(y);
    p.mutable_pose()->mutable_orientation()->set_z(std::sin(yaw / 2));
    p.mutable_pose()->mutable_orientation()->set_w(std::cos(yaw / 2));
    return p.SerializeAsString();
  };
  // No map yet.
  client.Publish(10, pose_bytes(0.5, 0.5, 0));
  ASSERT_TRUE(client.WaitForStatus("no map yet", 5s));
  core_->OnTile(MakeTile(0, 0, 64, 1), 0);  // [0, 0.96] x [0, 0.96] m
  client.Publish(10, pose_bytes(0.5, 0.5, 0));
  ASSERT_TRUE(client.WaitForStatus("robot's pose is not known", 5s));
  // The camera looks along the map's +y (optical z = map y): the robot's yaw is pi/2.
  Eigen::Isometry3d camera = Eigen::Isometry3d::Identity();
  camera.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // columns: optical x, y, z in the map
  camera.translation() = Eigen::Vector3d(0.1, 0.2, 0.3);
  core_->OnCameraPose(camera, true, 0);

  client.Publish(10, pose_bytes(0.8, 0.7, 1.0));
  ASSERT_TRUE(client.WaitForStatus("plan request fgtest-1 sent", 5s));
  {
    std::lock_guard<std::mutex> lock(sinks_.mutex);
    ASSERT_EQ(sinks_.goals.size(), 1u);
    const GoalRequest& r = sinks_.goals[0];
    EXPECT_EQ(r.request_id, "fgtest-1");
    EXPECT_LE(r.request_id.size(), 11u);
    EXPECT_NEAR(r.start_x, 0.1, 1e-12);
    EXPECT_NEAR(r.start_y, 0.2, 1e-12);
    EXPECT_NEAR(r.start_yaw, M_PI / 2, 1e-9);
    EXPECT_NEAR(r.goal_x, 0.8, 1e-12);
    EXPECT_NEAR(r.goal_y, 0.7, 1e-12);
    EXPECT_NEAR(r.goal_yaw, 1.0, 1e-9);
  }
  // JSON goal (foxglove.PoseInFrame's JSON form).
  client.Publish(11, R"({"frame_id": "map", "pose": {"position": {"x": 0.3, "y": 0.4, "z": 0},
                         "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}})");
  ASSERT_TRUE(client.WaitForStatus("plan request fgtest-2 sent", 5s));
  // NaN, outside the map, another frame, malformed JSON: rejected with an error status.
  client.Publish(10, pose_bytes(std::nan(""), 0.5, 0));
  EXPECT_TRUE(client.WaitForStatus("must be finite", 5s));
  client.Publish(10, pose_bytes(5.0, 0.5, 0));
  EXPECT_TRUE(client.WaitForStatus("outside the known map", 5s));
  client.Publish(11, R"({"frame_id": "odom", "pose": {"position": {"x": 0.3, "y": 0.4}}})");
  EXPECT_TRUE(client.WaitForStatus("frame_id must be 'map'", 5s));
  client.Publish(11, "{not json");
  EXPECT_TRUE(client.WaitForStatus("goal: malformed JSON", 5s));
  // Cancel: the last request sent.
  client.Publish(12, "{}");
  ASSERT_TRUE(client.WaitForStatus("cancel sent for plan request fgtest-2", 5s));
  {
    std::lock_guard<std::mutex> lock(sinks_.mutex);
    EXPECT_EQ(sinks_.goals.size(), 2u);
    ASSERT_EQ(sinks_.cancels.size(), 1u);
    EXPECT_EQ(sinks_.cancels[0], "fgtest-2");
  }
  for (const auto& t : client.Texts()) {
    if (t.value("op", "") == "status" &&
        t.value("message", "").find("finite") != std::string::npos) {
      EXPECT_EQ(t.at("level"), 2);
    }
  }
  EXPECT_EQ(core_->stats().goals_sent, 2u);
  EXPECT_GE(core_->stats().goals_rejected, 6u);
}

TEST_F(FoxgloveBridgeTest, BadInputGetsAnErrorStatusAndTheServerGoesOn) {
  StartBridge();
  FoxgloveTestClient client(core_->port());
  ASSERT_TRUE(client.WaitForOp("serverInfo", 5s));
  client.SendText("{\"op\": \"subscribe\", ");
  EXPECT_TRUE(client.WaitForStatus("malformed JSON", 5s));
  client.SendText("[1, 2, 3]");
  EXPECT_TRUE(client.WaitForStatus("JSON object with a string 'op'", 5s));
  client.SendJson({{"op", "fly"}});
  EXPECT_TRUE(client.WaitForStatus("unknown op 'fly'", 5s));
  client.SendJson({{"op", "getParameters"}, {"parameterNames", Json::array()}});
  EXPECT_TRUE(client.WaitForStatus("needs a capability", 5s));
  client.Subscribe(1, 999);
  EXPECT_TRUE(client.WaitForStatus("unknown channel id 999", 5s));
  client.SendJson(
      {{"op", "subscribe"}, {"subscriptions", Json::array({{{"id", -1}, {"channelId", 1}}})}});
  EXPECT_TRUE(client.WaitForStatus("'id' must be an integer", 5s));
  client.Publish(42, "x");
  EXPECT_TRUE(client.WaitForStatus("client channel 42, which was not advertised", 5s));
  client.Advertise(1, "/goal", "ros1", "geometry_msgs/PoseStamped");
  EXPECT_TRUE(client.WaitForStatus("encoding 'ros1' is not supported", 5s));
  client.Advertise(2, "/elsewhere", "json", "x");
  client.Publish(2, "{}");
  EXPECT_TRUE(client.WaitForStatus("client topic '/elsewhere' is not handled", 5s));
  client.SendBinary(std::string("\x07\x00", 2));
  EXPECT_TRUE(client.WaitForStatus("unsupported binary opcode 0x07", 5s));
  client.SendBinary(std::string("\x01\x00", 2));
  EXPECT_TRUE(client.WaitForStatus("shorter than its 5-byte header", 5s));
  client.Subscribe(3, ChannelId(client, "/grid"));
  client.Subscribe(3, ChannelId(client, "/tf"));
  EXPECT_TRUE(client.WaitForStatus("subscription id 3 is already in use", 5s));
  client.SendJson({{"op", "unsubscribe"}, {"subscriptionIds", Json::array({77})}});
  EXPECT_TRUE(client.WaitForStatus("unknown subscription id 77", 5s));
  client.SendJson({{"op", "unadvertise"}, {"channelIds", Json::array({78})}});
  EXPECT_TRUE(client.WaitForStatus("unknown client channel id 78", 5s));
  client.SendJson({{"op", "unadvertise"}, {"channelIds", Json::array({2})}});
  client.Publish(2, "{}");
  EXPECT_TRUE(client.WaitForStatus("client channel 2, which was not advertised", 5s));
  for (const auto& t : client.Texts()) {
    if (t.value("op", "") == "status") {
      EXPECT_EQ(t.at("level"), 2) << t.dump();
    }
  }
  // Still serving: the subscription that was valid delivers.
  WaitForSubscribers(ChannelId(client, "/grid"), 1);
  core_->OnTile(MakeTile(0, 0, 16, 1), 0);
  EXPECT_TRUE(client.WaitForData(3, 5s));
  // Unsubscribed: no more data on it.
  client.SendJson({{"op", "unsubscribe"}, {"subscriptionIds", Json::array({3})}});
  client.SendJson({{"op", "barrier"}});
  ASSERT_TRUE(client.WaitForStatus("unknown op 'barrier'", 5s));
  core_->OnTile(MakeTile(0, 0, 16, 2), 0);
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(client.DataCount(3), 1u);
  EXPECT_GE(core_->stats().server.client_errors, 15u);
  EXPECT_FALSE(client.closed());
}

// Bytes no WebSocket client would send, over a plain TCP socket: garbage instead of a
// handshake, and after a valid handshake an unmasked frame (clients must mask). Each closes only
// its own connection.
TEST_F(FoxgloveBridgeTest, OperatorPageOverPlainHttpOnTheSamePort) {
  const std::string root = ::testing::TempDir() + "/foxglove_www_test";
  std::filesystem::create_directories(root);
  std::ofstream(root + "/index.html") << "<!doctype html><title>operator</title>";
  std::ofstream(root + "/operator.js") << "console.log('hi');";
  BridgeOptions options;
  options.server.http_root = root;
  StartBridge(options);
  auto get = [this](const std::string& request_line) {
    boost::asio::io_context io;
    boost::asio::ip::tcp::socket socket(io);
    socket.connect({boost::asio::ip::make_address("127.0.0.1"), core_->port()});
    boost::asio::write(
        socket,
        boost::asio::buffer(request_line + "\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"));
    return ReadUntilClosed(socket);
  };
  std::string r = get("GET / HTTP/1.1");
  EXPECT_NE(r.find("200 OK"), std::string::npos) << r;
  EXPECT_NE(r.find("text/html"), std::string::npos) << r;
  EXPECT_NE(r.find("<title>operator</title>"), std::string::npos) << r;
  r = get("GET /operator.js?v=2 HTTP/1.1");
  EXPECT_NE(r.find("200 OK"), std::string::npos) << r;
  EXPECT_NE(r.find("text/javascript"), std::string::npos) << r;
  EXPECT_NE(r.find("console.log('hi');"), std::string::npos) << r;
  for (const std::string path : {"/missing.js", "/../foxglove_www_test/index.html", "/a/b.js",
                                 "/.hidden", "/%2e%2e/etc/passwd"}) {
    r = get("GET " + path + " HTTP/1.1");
    EXPECT_NE(r.find("404"), std::string::npos) << path << ": " << r;
    EXPECT_NE(r.find("404 not found: " + path), std::string::npos) << path << ": " << r;
  }
  r = get("POST / HTTP/1.1");
  EXPECT_NE(r.find("405"), std::string::npos) << r;
  // The WebSocket on the same port still works.
  FoxgloveTestClient client(core_->port());
  EXPECT_TRUE(client.WaitForOp("serverInfo", 5s));
}

TEST_F(FoxgloveBridgeTest, MalformedHandshakesAndFramesCloseOnlyThatConnection) {
  StartBridge();
  FoxgloveTestClient bystander(core_->port());
  ASSERT_TRUE(bystander.WaitForOp("serverInfo", 5s));
  boost::asio::io_context io;
  const boost::asio::ip::tcp::endpoint server(boost::asio::ip::make_address("127.0.0.1"),
                                              core_->port());
  {
    boost::asio::ip::tcp::socket socket(io);
    socket.connect(server);
    boost::asio::write(socket,
                       boost::asio::buffer(std::string("\x16\x03\x01 not http at all\r\n\r\n")));
    const std::string reply = ReadUntilClosed(socket);  // the server answers and closes
    EXPECT_EQ(reply.find("101"), std::string::npos) << reply;
  }
  {
    boost::asio::ip::tcp::socket socket(io);
    socket.connect(server);
    const std::string handshake =
        "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
        "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
    boost::asio::write(socket, boost::asio::buffer(handshake));
    boost::asio::streambuf response;
    boost::asio::read_until(socket, response, "\r\n\r\n");
    const std::string head(boost::asio::buffers_begin(response.data()),
                           boost::asio::buffers_end(response.data()));
    ASSERT_NE(head.find("101"), std::string::npos) << head;
    boost::asio::write(socket,
                       boost::asio::buffer(std::string("\x81\x02hi", 4)));  // unmasked text frame
    ReadUntilClosed(socket);                                                // closed by the server
  }
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (core_->stats().server.clients != 1 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(core_->stats().server.clients, 1u);
  EXPECT_FALSE(bystander.closed());
  FoxgloveTestClient after(core_->port());
  EXPECT_TRUE(after.WaitForOp("serverInfo", 5s));
}

TEST_F(FoxgloveBridgeTest, AClientThatNeverReadsBlocksNeitherThePublisherNorOtherClients) {
  BridgeOptions options;
  options.server.queue_byte_limit = 1u << 20;
  options.server.in_flight_byte_limit = 256u << 10;
  StartBridge(options);
  FoxgloveTestClient stuck(core_->port(), kSubprotocol, /*read=*/false);
  FoxgloveTestClient reader(core_->port());
  const uint32_t grid = ChannelId(reader, "/grid");
  stuck.Subscribe(1, grid);
  reader.Subscribe(1, grid);
  WaitForSubscribers(grid, 2);
  // 120 tiles of 256 x 256 cells, ~590 KB each as foxglove.Grid: ~70 MB per client.
  const int kTiles = 120;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < kTiles; ++i) core_->OnTile(MakeTile(i, 0, 256, 1, i), 0);
  const double publish_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(publish_s, 10.0);
  // The reading client gets the last tile (older ones may be dropped if it fell behind).
  bool got_last = false;
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (!got_last && std::chrono::steady_clock::now() < deadline) {
    for (const auto& d : reader.AllData(1)) {
      foxglove::Grid g;
      if (g.ParseFromString(d.payload) &&
          std::abs(g.pose().position().x() - (kTiles - 1) * 256 * 0.015) < 1e-9) {
        got_last = true;
      }
    }
    if (!got_last) std::this_thread::sleep_for(20ms);
  }
  EXPECT_TRUE(got_last) << reader.DataCount(1) << " tiles received";
  const ServerStats s = core_->stats().server;
  // The stuck client cannot hold 70 MB: most of its tiles were dropped, and counted.
  EXPECT_GT(s.messages_dropped, static_cast<uint64_t>(kTiles / 2)) << s.messages_dropped;
  EXPECT_EQ(s.clients, 2u);
  std::cout << "published " << kTiles << " tiles in " << publish_s << " s; reader got "
            << reader.DataCount(1) << "; dropped " << s.messages_dropped << " (both clients)"
            << std::endl;
  // Still serving new clients.
  FoxgloveTestClient another(core_->port());
  EXPECT_TRUE(another.WaitForOp("serverInfo", 5s));
}

// 100 Foxglove clients connecting at the same moment, next to connections that send garbage or
// hang up in the middle of the handshake: every well-behaved client gets serverInfo and the
// advertisements and receives a tile published afterwards; one client more than
// server.max_clients gets an error status and a close with code 1013 and a reason; after one
// leaves, a new client is served again.
TEST_F(FoxgloveBridgeTest, HundredClientsConnectingAtOnceAreServedAndOneMoreIsRefused) {
  constexpr int kClients = 100;
  constexpr int kBad = 10;
  BridgeOptions options;
  options.server.max_clients = kClients;
  StartBridge(options);
  const uint16_t port = core_->port();
  std::vector<std::unique_ptr<FoxgloveTestClient>> clients(kClients);
  std::vector<std::string> errors(kClients);
  std::vector<std::string> bad_replies(kBad);
  std::atomic<bool> go{false};
  std::vector<std::thread> threads;
  for (int i = 0; i < kClients; ++i) {
    threads.emplace_back([&, i] {
      while (!go.load()) std::this_thread::yield();
      try {
        clients[i] = std::make_unique<FoxgloveTestClient>(port, kSubprotocol, true, 20s);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
    });
  }
  for (int i = 0; i < kBad; ++i) {
    threads.emplace_back([&, i] {
      while (!go.load()) std::this_thread::yield();
      boost::asio::io_context io;
      boost::asio::ip::tcp::socket socket(io);
      boost::system::error_code ec;
      socket.connect({boost::asio::ip::make_address("127.0.0.1"), port}, ec);
      if (ec) return;
      if (i % 2 == 0) {  // garbage instead of a handshake: answered and closed
        boost::asio::write(socket, boost::asio::buffer(std::string("\x16\x03\x01 garbage\r\n\r\n")),
                           ec);
        bad_replies[i] = ReadUntilClosed(socket);
      } else {  // half a handshake, then the socket closes
        boost::asio::write(socket, boost::asio::buffer(std::string("GET / HTTP/1.1\r\nHost: 127")),
                           ec);
        socket.close(ec);
      }
    });
  }
  const auto start = std::chrono::steady_clock::now();
  go.store(true);
  for (auto& t : threads) t.join();
  const double connect_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (int i = 0; i < kClients; ++i) ASSERT_TRUE(clients[i]) << "client " << i << ": " << errors[i];
  for (int i = 0; i < kBad; i += 2) {
    EXPECT_EQ(bad_replies[i].find("101"), std::string::npos) << bad_replies[i];
  }
  uint32_t grid = 0;
  for (int i = 0; i < kClients; ++i) {
    ASSERT_TRUE(clients[i]->WaitForOp("serverInfo", 5s)) << "client " << i;
    ASSERT_TRUE(clients[i]->WaitForChannel("/plan", 5s)) << "client " << i;
    grid = ChannelId(*clients[i], "/grid");
    clients[i]->Subscribe(1, grid);
  }
  WaitForSubscribers(grid, kClients);
  const grid::TileRaster tile = MakeTile(4, 5, 32, 1);
  core_->OnTile(tile, 0);
  for (int i = 0; i < kClients; ++i) {
    auto data = clients[i]->WaitForData(1, 5s);
    ASSERT_TRUE(data) << "client " << i;
    foxglove::Grid g;
    ASSERT_TRUE(g.ParseFromString(data->payload));
    EXPECT_DOUBLE_EQ(g.pose().position().x(), tile.origin_x) << "client " << i;
  }
  EXPECT_EQ(core_->stats().server.clients, static_cast<uint64_t>(kClients));

  // One more than max_clients: a clear error, then closed; the others stay.
  FoxgloveTestClient extra(port);
  EXPECT_TRUE(extra.WaitForStatus("too many clients: 100 are connected (server.max_clients)", 5s));
  ASSERT_TRUE(extra.WaitForClose(5s));
  EXPECT_EQ(extra.close_reason(), "1013 too many clients");
  EXPECT_EQ(core_->stats().server.clients_refused, 1u);
  for (int i = 0; i < kClients; ++i) EXPECT_FALSE(clients[i]->closed()) << "client " << i;

  // A place freed: the next client is served.
  clients[0].reset();
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (core_->stats().server.clients >= static_cast<uint64_t>(kClients) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(5ms);
  }
  FoxgloveTestClient next(port);
  EXPECT_TRUE(next.WaitForOp("serverInfo", 5s));
  EXPECT_FALSE(next.WaitForClose(200ms));
  std::cout << kClients << " clients + " << kBad << " bad connections in " << connect_s << " s"
            << std::endl;
}

// A map larger than every per-client limit reaches a late /grid subscriber: the catch-up is fed
// into its queue as it drains (FoxgloveServer::StartCatchUp), so nothing is dropped and nobody is
// disconnected as stuck (before, the whole map was queued at once as never-dropped messages and a
// map above reliable_byte_limit disconnected the client). Each tile arrives once, or, for the
// tiles updated during the catch-up, their newest version arrives last. A subscriber that never
// reads stays connected next to it.
TEST_F(FoxgloveBridgeTest, ALateGridSubscriberGetsAMapLargerThanItsQueueLimitsPaced) {
  BridgeOptions options;
  options.server.queue_byte_limit = 512u << 10;
  options.server.reliable_byte_limit = 512u << 10;
  options.server.in_flight_byte_limit = 128u << 10;
  StartBridge(options);
  // 48 tiles of 128 x 128 cells, ~147 KB each as foxglove.Grid: ~7 MB, 14 times either limit.
  constexpr int kTiles = 48;
  constexpr int kSide = 8;
  for (int i = 0; i < kTiles; ++i) core_->OnTile(MakeTile(i % kSide, i / kSide, 128, 1, i), 0);
  FoxgloveTestClient stuck(core_->port(), kSubprotocol, /*read=*/false);
  FoxgloveTestClient client(core_->port());
  const uint32_t grid = ChannelId(client, "/grid");
  stuck.Subscribe(1, grid);
  client.Subscribe(1, grid);
  // Two tiles change while the catch-up runs (live messages, next to the catch-up ones).
  ASSERT_TRUE(client.WaitForData(1, 10s));
  const grid::TileRaster new_first = MakeTile(0, 0, 128, 2, 1000);
  const grid::TileRaster new_last =
      MakeTile((kTiles - 1) % kSide, (kTiles - 1) / kSide, 128, 2, 1001);
  core_->OnTile(new_first, 0);
  core_->OnTile(new_last, 0);
  std::map<std::pair<int, int>, std::vector<std::string>> by_key;  // the data of each arrival
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  for (;;) {
    by_key.clear();
    for (const auto& d : client.AllData(1)) {
      foxglove::Grid g;
      ASSERT_TRUE(g.ParseFromString(d.payload));
      const int kx = static_cast<int>(std::lround(g.pose().position().x() / (128 * 0.015)));
      const int ky = static_cast<int>(std::lround(g.pose().position().y() / (128 * 0.015)));
      by_key[{kx, ky}].push_back(g.data());
    }
    const auto& first = by_key[{0, 0}];
    const auto& last = by_key[{new_last.key.x, new_last.key.y}];
    const bool newest = !first.empty() && first.back() == ToGrid(new_first, 0).data() &&
                        !last.empty() && last.back() == ToGrid(new_last, 0).data();
    if ((by_key.size() == static_cast<size_t>(kTiles) && newest) ||
        std::chrono::steady_clock::now() > deadline) {
      break;
    }
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_EQ(by_key.size(), static_cast<size_t>(kTiles)) << client.DataCount(1) << " messages";
  for (int i = 0; i < kTiles; ++i) {
    const std::pair<int, int> key{i % kSide, i / kSide};
    const auto& got = by_key.at(key);
    const bool updated = i == 0 || i == kTiles - 1;
    if (!updated) {
      ASSERT_EQ(got.size(), 1u) << "tile " << i;
      EXPECT_EQ(got[0], ToGrid(MakeTile(key.first, key.second, 128, 1, i), 0).data()) << i;
    } else {
      ASSERT_LE(got.size(), 2u) << "tile " << i;  // the catch-up's and the live one
      EXPECT_EQ(got.back(), ToGrid(i == 0 ? new_first : new_last, 0).data()) << "tile " << i;
    }
  }
  const ServerStats s = core_->stats().server;
  EXPECT_EQ(s.messages_dropped, 0u);
  EXPECT_EQ(s.clients_disconnected, 0u);
  EXPECT_FALSE(client.closed());
  EXPECT_FALSE(stuck.closed());
  EXPECT_EQ(s.clients, 2u);
  // The reader's 48 and what the stuck client's queue and socket buffers took.
  EXPECT_GE(s.catch_up_messages, static_cast<uint64_t>(kTiles));
  std::cout << "catch-up messages fed: " << s.catch_up_messages << " (" << kTiles
            << " to the reader)" << std::endl;
}

}  // namespace
}  // namespace foxglove_bridge
}  // namespace terrain
