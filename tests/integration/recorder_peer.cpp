// terrain-recorder-peer: the second process of the recorder tests and benchmark.
//   publish   seeded samples on the real topics (frames, camera poses, block features, grid
//             tiles), --count rounds every --period-ms; the samples are those of
//             terrain::testing::Fill with Rng(--seed) in that order per round (keys and
//             sequence numbers set from the round index, so keep-last-per-key keeps all)
//   demo      a short synthetic run of the pipeline's outputs (recorder_demo.h): --count rounds
//             of a frame, a camera pose, a grid tile and a heartbeat every --period-ms, then two
//             plan results (the recorder's Foxglove tests)
//   flood     --count frames of --bytes payload each, as fast as reliable delivery allows
//             (benchmark), on terrain/frames with --qos-profile, waiting for acknowledgments
//             every --ack-every messages so the keep-last writer history never drops any
// Waits for --subscribers readers on every topic first, prints READY, publishes, waits for the
// acknowledgments, prints DONE, then stays until SIGTERM/SIGINT or stdin closes.
#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <iostream>
#include <thread>

#include "recorder_demo.h"
#include "recorder_rounds.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/testing/random_samples.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"

namespace {

bool StdinClosed() {
  pollfd fd{0, POLLIN, 0};
  if (poll(&fd, 1, 0) <= 0) return false;
  char c;
  return read(0, &c, 1) <= 0;
}

}  // namespace


int main(int argc, char** argv) {
  terrain::CommandLine cli("terrain-recorder-peer", "DDS peer of the recorder tests and benchmark.");
  cli.AllowPositional("MODE", "publish | demo | flood");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  cli.AddOption("seed", "N", "random seed (publish)", "77");
  cli.AddOption("count", "N", "rounds (publish) or messages (flood)", "30");
  cli.AddOption("period-ms", "MS", "pause between rounds [ms]", "20");
  cli.AddOption("bytes", "N", "payload bytes per message (flood)", "1024");
  cli.AddOption("qos-profile", "NAME", "QoS profile of the frames (flood)", "sensor_stream_reliable");
  cli.AddOption("subscribers", "N", "readers to wait for on every topic", "1");
  cli.AddOption("ack-every", "N", "flood: wait for acknowledgments every N messages (keep-last history never overruns)", "32");
  if (!cli.Parse(argc, argv) || cli.positional().size() != 1) return cli.exit_code() ? cli.exit_code() : 2;
  terrain::InstallShutdownHandler();
  namespace t = terrain;
  using t::transport::Publisher;
  try {
    t::transport::TransportOptions options = t::transport::WithEnvironmentOverrides({});
    if (cli.Has("domain")) options.set_domain_id(static_cast<int>(cli.GetInt("domain")));
    t::transport::Participant participant(options);
    const auto count = static_cast<uint64_t>(cli.GetInt("count"));
    const auto subscribers = static_cast<size_t>(cli.GetInt("subscribers"));
    const auto wait = std::chrono::seconds(30);
    if (cli.positional()[0] == "publish") {
      Publisher<t::msg::sensor::RgbdFrame> frames(participant, t::transport::topics::kFrames);
      Publisher<t::msg::slam::CameraPose> poses(participant, t::transport::topics::kCameraPose);
      Publisher<t::msg::blocks::BlockFeatureBatch> features(participant, t::transport::topics::kBlockFeatures);
      Publisher<t::msg::grid::GridTile> tiles(participant, t::transport::topics::kGridTiles);
      if (!frames.WaitForSubscribers(subscribers, wait) || !poses.WaitForSubscribers(subscribers, wait) ||
          !features.WaitForSubscribers(subscribers, wait) || !tiles.WaitForSubscribers(subscribers, wait)) {
        std::cerr << "terrain-recorder-peer: no subscribers\n";
        return 1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the readers match back
      std::cout << "READY" << std::endl;
      t::testing::Rng rng(static_cast<uint64_t>(cli.GetInt("seed")));
      for (uint64_t i = 0; i < count && !t::ShutdownRequested(); ++i) {
        const t::testing::Round round = t::testing::MakeRound(rng, i);
        frames.Write(round.frame);
        poses.Write(round.pose);
        features.Write(round.features);
        tiles.Write(round.tile);
        std::this_thread::sleep_for(std::chrono::milliseconds(cli.GetInt("period-ms")));
      }
      poses.WaitForAcknowledgments(wait);
      features.WaitForAcknowledgments(wait);
      tiles.WaitForAcknowledgments(wait);
    } else if (cli.positional()[0] == "demo") {
      Publisher<t::msg::sensor::RgbdFrame> frames(participant, t::transport::topics::kFrames);
      Publisher<t::msg::slam::CameraPose> poses(participant, t::transport::topics::kCameraPose);
      Publisher<t::msg::grid::GridTile> tiles(participant, t::transport::topics::kGridTiles);
      Publisher<t::msg::plan::PlanResult> plans(participant, t::transport::topics::kPlanResult);
      Publisher<t::msg::system::Heartbeat> heartbeats(participant, t::transport::topics::kHeartbeat);
      if (!frames.WaitForSubscribers(subscribers, wait) || !poses.WaitForSubscribers(subscribers, wait) ||
          !tiles.WaitForSubscribers(subscribers, wait) || !plans.WaitForSubscribers(subscribers, wait) ||
          !heartbeats.WaitForSubscribers(subscribers, wait)) {
        std::cerr << "terrain-recorder-peer: no subscribers\n";
        return 1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the readers match back
      std::cout << "READY" << std::endl;
      t::testing::Rng rng(static_cast<uint64_t>(cli.GetInt("seed")));
      for (uint64_t i = 0; i < count && !t::ShutdownRequested(); ++i) {
        frames.Write(t::testing::DemoFrame(rng, i));
        poses.Write(t::testing::DemoPose(i));
        tiles.Write(t::testing::DemoTile(i));
        heartbeats.Write(t::testing::DemoHeartbeat(i));
        std::this_thread::sleep_for(std::chrono::milliseconds(cli.GetInt("period-ms")));
      }
      plans.Write(t::testing::DemoPlan(1, t::testing::DemoStamp(count)));
      plans.Write(t::testing::DemoPlan(2, t::testing::DemoStamp(count + 1)));
      poses.WaitForAcknowledgments(wait);
      tiles.WaitForAcknowledgments(wait);
      plans.WaitForAcknowledgments(wait);
    } else if (cli.positional()[0] == "flood") {
      Publisher<t::msg::sensor::RgbdFrame> frames(participant, t::transport::topics::kFrames, cli.Get("qos-profile"));
      if (!frames.WaitForSubscribers(subscribers, wait)) {
        std::cerr << "terrain-recorder-peer: no subscribers\n";
        return 1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      std::cout << "READY" << std::endl;
      t::msg::sensor::RgbdFrame frame;
      frame.rgb(std::vector<uint8_t>(static_cast<size_t>(cli.GetInt("bytes")), 0x5a));
      const auto start = std::chrono::steady_clock::now();
      for (uint64_t i = 0; i < count && !t::ShutdownRequested(); ++i) {
        frame.header().sequence_number(i);
        frame.rgb()[0] = static_cast<uint8_t>(i);
        frame.rgb()[frame.rgb().size() / 2] = static_cast<uint8_t>(i >> 8);  // not all alike
        frames.Write(frame);
        if ((i + 1) % static_cast<uint64_t>(cli.GetInt("ack-every")) == 0) frames.WaitForAcknowledgments(wait);
      }
      frames.WaitForAcknowledgments(wait);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::cout << "PUBLISHED " << count << " " << seconds << std::endl;
    } else {
      std::cerr << "terrain-recorder-peer: unknown mode\n";
      return 2;
    }
    std::cout << "DONE" << std::endl;
    while (!t::ShutdownRequested() && !StdinClosed()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return 0;
  } catch (const std::exception& e) {
    t::log::Error("recorder-peer") << e.what();
    return 1;
  }
}
