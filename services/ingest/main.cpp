// terrain-ingest: publishes RGB-D frames on terrain/frames from a dataset directory
// (TUM RGB-D or NYU layout) or straight from the built-in simulator.
//   terrain-ingest --dataset DIR [--rate R | --max-rate]
//   terrain-ingest --sim SCENE --seed N [--frames N]
#include <iostream>

#include "services/ingest/ingest_service_options.pb.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/ingest/frame_source.h"
#include "terrain/ingest/ingest_node.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/service_main.h"

int main(int argc, char** argv) {
  terrain::CommandLine cli("terrain-ingest",
                           "Publishes RGB-D frames (terrain/frames) from a TUM/NYU-layout dataset "
                           "directory or the built-in simulator.");
  terrain::service::AddServiceOptions(&cli, terrain::service::DeployPath("config/ingest.pbtxt"));
  cli.AddOption("dataset", "DIR", "dataset directory (TUM RGB-D layout, or NYU with dataset.layout: NYU)");
  cli.AddOption("sim", "SCENE", "render frames from the simulator: campus, park, plaza, lab or passage");
  cli.AddOption("seed", "N", "simulator seed");
  cli.AddOption("frames", "N", "simulator trajectory length (default: covers the planning area)");
  cli.AddOption("rate", "R", "publish at R x the recorded rate");
  cli.AddFlag("max-rate", "publish as fast as subscribers take frames (reliable QoS)");
  cli.AddOption("fps", "HZ", "publish at a fixed frame rate instead (ingest.fixed_rate_hz)");
  cli.AddFlag("loop", "start the source again after its last frame, until stopped (ingest.loop; soak tests)");
  cli.AddOption("max-frames", "N", "publish at most N frames, 0 = all (ingest.max_frames)");
  cli.AddOption("first-frame", "N", "start at frame N of the source (ingest.first_frame)");
  cli.AddOption("qos-profile", "NAME", "QoS profile of terrain/frames (sensor_stream, sensor_stream_reliable)");
  cli.AddOption("min-subscribers", "N", "subscribers to wait for before publishing");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::ingest::IngestServiceOptions options;
  if (auto code = terrain::service::LoadServiceOptions(cli, &options)) return *code;
  try {
    auto& ingest = *options.mutable_ingest();
    if (cli.Has("rate")) ingest.set_rate_factor(cli.GetDouble("rate"));
    if (cli.Flag("max-rate")) {
      ingest.set_max_rate(true);
      if (!cli.Has("qos-profile")) ingest.set_frames_qos_profile("sensor_stream_reliable");
    }
    if (cli.Has("qos-profile")) ingest.set_frames_qos_profile(cli.Get("qos-profile"));
    if (cli.Has("fps")) ingest.set_fixed_rate_hz(cli.GetDouble("fps"));
    if (cli.Flag("loop")) ingest.set_loop(true);
    if (cli.Has("max-frames")) ingest.set_max_frames(static_cast<int32_t>(cli.GetInt("max-frames")));
    if (cli.Has("first-frame")) ingest.set_first_frame(static_cast<int32_t>(cli.GetInt("first-frame")));
    if (cli.Has("min-subscribers")) ingest.set_min_subscribers(static_cast<int>(cli.GetInt("min-subscribers")));
    if (cli.Has("sim")) options.mutable_sim()->mutable_world()->set_scene(cli.Get("sim"));
    if (cli.Has("seed")) options.mutable_sim()->mutable_world()->set_seed(static_cast<uint64_t>(cli.GetInt("seed")));
    if (cli.Has("frames")) options.mutable_sim()->mutable_trajectory()->set_frames(static_cast<int>(cli.GetInt("frames")));
    terrain::config::Validate(options, "command line");
    if (cli.Has("dataset") == cli.Has("sim")) {
      std::cerr << "terrain-ingest: give exactly one of --dataset DIR or --sim SCENE\n";
      return 2;
    }
    terrain::InstallShutdownHandler();
    std::unique_ptr<terrain::ingest::FrameSource> source =
        cli.Has("dataset") ? terrain::ingest::MakeDatasetSource(cli.Get("dataset"), options.dataset())
                           : terrain::ingest::MakeSimSource(options.sim());
    terrain::transport::Participant participant(options.transport());
    terrain::service::ServiceStatus status;
    terrain::service::HeartbeatPublisher heartbeat(participant, "terrain-ingest", status,
                                                   std::chrono::seconds(1));
    const auto stats = terrain::ingest::RunIngest(participant, *source, options, status);
    if (stats.no_subscribers) return 3;
    return 0;
  } catch (const std::exception& e) {
    terrain::log::Error("ingest") << e.what();
    return 1;
  }
}
