// terrain-pose-bridge: camera poses in the map frame (terrain/camera_pose) for every frame on
// terrain/frames, from a TUM / ORB-SLAM2 trajectory file, a dataset's ground truth, or a live
// line stream on standard input or UDP (so a running SLAM process can feed it).
//   terrain-pose-bridge --trajectory CameraTrajectory.txt
//   terrain-pose-bridge --groundtruth DATASET_DIR
//   orb_slam_wrapper | terrain-pose-bridge --stdin
//   terrain-pose-bridge --udp 5700
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <iostream>
#include <sstream>
#include <thread>

#include "services/pose_bridge/pose_bridge_service_options.pb.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/pose_bridge_node/pose_bridge_node.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/service_main.h"

namespace {

using terrain::pose_bridge::PoseBridgeNode;

void ReadStdin(PoseBridgeNode& node, std::atomic<bool>& done) {
  std::string line;
  while (!terrain::ShutdownRequested() && std::getline(std::cin, line)) node.FeedLine(line);
  done.store(true);
}

void ReadUdp(PoseBridgeNode& node, int port) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) throw std::runtime_error("cannot create UDP socket");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_ANY);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd);
    throw std::runtime_error("cannot bind UDP port " + std::to_string(port));
  }
  terrain::log::Info("pose-bridge") << "listening for trajectory lines on UDP port " << port;
  char buffer[65536];
  while (!terrain::ShutdownRequested()) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = recv(fd, buffer, sizeof(buffer), 0);
    if (n <= 0) continue;
    std::istringstream lines(std::string(buffer, static_cast<size_t>(n)));
    std::string line;
    while (std::getline(lines, line)) node.FeedLine(line);
  }
  close(fd);
}

}  // namespace

int main(int argc, char** argv) {
  terrain::CommandLine cli("terrain-pose-bridge",
                           "Publishes camera poses in the map frame (terrain/camera_pose) for every "
                           "frame on terrain/frames.");
  terrain::service::AddServiceOptions(&cli, terrain::service::DeployPath("config/pose_bridge.pbtxt"));
  cli.AddOption("trajectory", "FILE", "TUM / ORB-SLAM2 trajectory file (timestamp tx ty tz qx qy qz qw)");
  cli.AddOption("groundtruth", "DIR", "use DIR/groundtruth.txt of a TUM-layout dataset");
  cli.AddFlag("stdin", "read live trajectory lines (and 'LOST <timestamp>') from standard input");
  cli.AddOption("udp", "PORT", "read live trajectory lines from UDP datagrams on PORT");
  cli.AddOption("qos-profile", "NAME", "QoS profile the frames are subscribed with");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::pose_bridge::PoseBridgeServiceOptions options;
  if (auto code = terrain::service::LoadServiceOptions(cli, &options)) return *code;
  try {
    auto& source = *options.mutable_source();
    const int given = cli.Has("trajectory") + cli.Has("groundtruth") + cli.Flag("stdin") + cli.Has("udp");
    if (given > 1) {
      std::cerr << "terrain-pose-bridge: give one of --trajectory, --groundtruth, --stdin, --udp\n";
      return 2;
    }
    if (cli.Has("trajectory")) {
      source.set_kind(terrain::pose_bridge::PoseSourceOptions::FILE);
      source.set_trajectory_file(cli.Get("trajectory"));
    } else if (cli.Has("groundtruth")) {
      source.set_kind(terrain::pose_bridge::PoseSourceOptions::FILE);
      source.set_trajectory_file(cli.Get("groundtruth") + "/groundtruth.txt");
    } else if (cli.Flag("stdin")) {
      source.set_kind(terrain::pose_bridge::PoseSourceOptions::STDIN);
    } else if (cli.Has("udp")) {
      source.set_kind(terrain::pose_bridge::PoseSourceOptions::UDP);
      source.set_udp_port(static_cast<int>(cli.GetInt("udp")));
    }
    if (cli.Has("qos-profile")) source.set_frames_qos_profile(cli.Get("qos-profile"));
    terrain::config::Validate(options, "command line");
    terrain::pose_bridge::ValidateOptions(options.bridge());

    terrain::pose_bridge::Trajectory trajectory;
    std::string source_name;
    switch (source.kind()) {
      case terrain::pose_bridge::PoseSourceOptions::FILE:
        if (source.trajectory_file().empty()) {
          std::cerr << "terrain-pose-bridge: no trajectory (--trajectory, --groundtruth, --stdin or --udp)\n";
          return 2;
        }
        trajectory = terrain::pose_bridge::ReadTrajectoryFile(source.trajectory_file(), options.bridge().parse());
        source_name = "tum:" + source.trajectory_file();
        terrain::log::Info("pose-bridge") << "trajectory " << source.trajectory_file() << ": "
                                          << trajectory.size() << " poses";
        break;
      case terrain::pose_bridge::PoseSourceOptions::STDIN: source_name = "stream:stdin"; break;
      case terrain::pose_bridge::PoseSourceOptions::UDP:
        source_name = "stream:udp:" + std::to_string(source.udp_port());
        break;
    }
    terrain::InstallShutdownHandler();
    terrain::transport::Participant participant(options.transport());
    terrain::service::ServiceStatus status;
    terrain::service::HeartbeatPublisher heartbeat(participant, "terrain-pose-bridge", status,
                                                   std::chrono::seconds(1));
    PoseBridgeNode node(participant, options, source_name, status,
                        source.kind() == terrain::pose_bridge::PoseSourceOptions::FILE ? &trajectory : nullptr);
    status.SetState(terrain::msg::system::SERVICE_RUNNING);
    std::atomic<bool> stdin_done{false};
    std::thread reader;
    if (source.kind() == terrain::pose_bridge::PoseSourceOptions::STDIN) {
      reader = std::thread([&] { ReadStdin(node, stdin_done); });
      reader.detach();  // std::getline cannot be interrupted; the process exit ends it
    } else if (source.kind() == terrain::pose_bridge::PoseSourceOptions::UDP) {
      reader = std::thread([&] { ReadUdp(node, source.udp_port()); });
    }
    terrain::service::RunUntilShutdown(
        options.logging().progress_period_s(),
        [&] {
          node.Process();
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        },
        [&] { terrain::log::Info("pose-bridge") << "published " << node.published() << " poses"; });
    node.Process();
    if (reader.joinable()) reader.join();
    terrain::log::Info("pose-bridge") << "stopped after " << node.published() << " poses";
    return 0;
  } catch (const std::exception& e) {
    terrain::log::Error("pose-bridge") << e.what();
    return 1;
  }
}
