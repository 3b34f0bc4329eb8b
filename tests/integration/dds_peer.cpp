// terrain-dds-peer: the second process of the transport tests and the DDS benchmark.
//   echo            subscribe test/echo_in/<Type> for every wire type, republish each sample
//                   unchanged on test/echo_out/<Type>
//   publish-tiles   publish --count keyed grid tiles, each --versions times (latest wins), then
//                   stay alive so late joiners can read them
//   writer          create one writer with --qos-profile (to check the error on a bad name)
//   heartbeat       publish heartbeats as a running service that did some work
// Prints READY when set up; exits on SIGTERM/SIGINT or when stdin closes.
#include <poll.h>
#include <unistd.h>

#include <iostream>
#include <memory>
#include <thread>
#include <vector>

#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/service/heartbeat.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace {

using terrain::transport::Participant;
using terrain::transport::Publisher;
using terrain::transport::Subscriber;
using terrain::transport::Topic;

class EchoBase {
 public:
  virtual ~EchoBase() = default;
};

template <typename T>
class Echo : public EchoBase {
 public:
  Echo(Participant& p, const std::string& name, const std::string& profile)
      : out_(p, Topic<T>{"test/echo_out/" + name, profile}),
        in_(p, Topic<T>{"test/echo_in/" + name, profile},
            [this](const T& sample, const terrain::transport::SampleMeta&) { out_.Write(sample); }) {}

 private:
  Publisher<T> out_;
  Subscriber<T> in_;
};

bool StdinClosed() {
  pollfd fd{0, POLLIN, 0};
  if (poll(&fd, 1, 0) <= 0) return false;
  char c;
  return read(0, &c, 1) <= 0;
}

void WaitUntilStopped() {
  while (!terrain::ShutdownRequested() && !StdinClosed()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("terrain-dds-peer", "DDS peer process for transport tests and benchmarks.");
  cli.AllowPositional("MODE", "echo | publish-tiles | writer | heartbeat");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  cli.AddOption("participant-profile", "NAME", "participant profile", "terrain_participant");
  cli.AddOption("qos-profile", "NAME", "topic QoS profile", "request_reply");
  cli.AddOption("count", "N", "keys to publish (publish-tiles)", "20");
  cli.AddOption("versions", "N", "versions per key (publish-tiles)", "3");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (cli.positional().size() != 1) {
    std::cerr << "terrain-dds-peer: expected one MODE\n";
    return 2;
  }
  terrain::InstallShutdownHandler();
  const std::string mode = cli.positional()[0];
  try {
    terrain::transport::TransportOptions options;
    options.set_participant_profile(cli.Get("participant-profile"));
    options = terrain::transport::WithEnvironmentOverrides(options);
    if (cli.Has("domain")) options.set_domain_id(static_cast<int>(cli.GetInt("domain")));
    Participant participant(options);
    const std::string profile = cli.Get("qos-profile");

    if (mode == "echo") {
      namespace t = terrain;
      std::vector<std::unique_ptr<EchoBase>> echoes;
      echoes.push_back(std::make_unique<Echo<t::msg::sensor::RgbdFrame>>(participant, "RgbdFrame", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::slam::CameraPose>>(participant, "CameraPose", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::blocks::BlockFeatureBatch>>(participant, "BlockFeatureBatch", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::blocks::BlockLabelBatch>>(participant, "BlockLabelBatch", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::blocks::VoxelColumns>>(participant, "VoxelColumns", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::grid::GridTile>>(participant, "GridTile", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::grid::GridQueryRequest>>(participant, "GridQueryRequest", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::grid::GridQueryReply>>(participant, "GridQueryReply", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::plan::PlanRequest>>(participant, "PlanRequest", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::plan::PlanCancel>>(participant, "PlanCancel", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::plan::PlanResult>>(participant, "PlanResult", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::plan::PlanProgress>>(participant, "PlanProgress", profile));
      echoes.push_back(std::make_unique<Echo<t::msg::system::Heartbeat>>(participant, "Heartbeat", profile));
      std::cout << "READY" << std::endl;
      WaitUntilStopped();
      return 0;
    }
    if (mode == "publish-tiles") {
      Publisher<terrain::msg::grid::GridTile> tiles(participant, terrain::transport::topics::kGridTiles);
      const int count = static_cast<int>(cli.GetInt("count"));
      const int versions = static_cast<int>(cli.GetInt("versions"));
      for (int version = 1; version <= versions; ++version) {
        for (int k = 0; k < count; ++k) {
          terrain::msg::grid::GridTile tile;
          terrain::msg::grid::TileKey key;
          key.x(k);
          key.y(-k);
          tile.key(key);
          tile.version(static_cast<uint64_t>(version));
          tile.size_x(4);
          tile.size_y(4);
          tile.heights(std::vector<float>(16, static_cast<float>(k * 100 + version)));
          tile.labels(std::vector<uint8_t>(16, static_cast<uint8_t>(version)));
          tiles.Write(tile);
        }
      }
      std::cout << "READY" << std::endl;
      WaitUntilStopped();
      return 0;
    }
    if (mode == "heartbeat") {
      terrain::service::ServiceStatus status;
      terrain::service::HeartbeatPublisher heartbeat(participant, "terrain-dds-peer", status,
                                                     std::chrono::milliseconds(200));
      status.SetState(terrain::msg::system::SERVICE_RUNNING);
      status.CountWork(5);
      status.Add("frames_rejected", 2);
      std::cout << "READY" << std::endl;
      WaitUntilStopped();
      return 0;
    }
    if (mode == "writer") {
      Publisher<terrain::msg::grid::GridTile> tiles(participant, terrain::transport::topics::kGridTiles, profile);
      std::cout << "READY" << std::endl;
      return 0;
    }
    std::cerr << "terrain-dds-peer: unknown mode '" << mode << "'\n";
    return 2;
  } catch (const std::exception& e) {
    terrain::log::Error("dds-peer") << e.what();
    return 1;
  }
}
