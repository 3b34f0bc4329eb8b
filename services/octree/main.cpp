// terrain-octree: the semantic octree service. Subscribes terrain/frames + terrain/camera_pose,
// integrates tracked frames, publishes changed regions on terrain/block_features and
// terrain/voxel_columns, stores terrain/block_labels in the voxels, snapshots the map.
//   terrain-octree [--config deploy/config/octree.pbtxt] [--snapshot-dir DIR] [--qos-profile P]
#include <iomanip>
#include <iostream>
#include <thread>

#include "services/octree/octree_service_options.pb.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/octree_node/octree_node.h"
#include "terrain/service/heartbeat.h"
#include "terrain/service/service_main.h"

int main(int argc, char** argv) {
  terrain::CommandLine cli("terrain-octree",
                           "Semantic octree service: integrates frames with tracked poses and publishes "
                           "block features and voxel columns of the changed map regions.");
  terrain::service::AddServiceOptions(&cli, terrain::service::DeployPath("config/octree.pbtxt"));
  cli.AddOption("snapshot-dir", "DIR", "snapshot directory (restored at start, written periodically and on exit)");
  cli.AddOption("snapshot-every-frames", "N", "also snapshot after every N integrated frames (snapshot.every_n_frames)");
  cli.AddOption("qos-profile", "NAME", "QoS profile terrain/frames is subscribed with");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  terrain::octree::OctreeServiceOptions options;
  if (auto code = terrain::service::LoadServiceOptions(cli, &options)) return *code;
  try {
    if (cli.Has("snapshot-dir")) options.mutable_snapshot()->set_directory(cli.Get("snapshot-dir"));
    if (cli.Has("qos-profile")) options.mutable_input()->set_frames_qos_profile(cli.Get("qos-profile"));
    if (cli.Has("snapshot-every-frames")) {
      options.mutable_snapshot()->set_every_n_frames(static_cast<int32_t>(cli.GetInt("snapshot-every-frames")));
    }
    terrain::config::Validate(options, "command line");
    terrain::InstallShutdownHandler();
    terrain::transport::Participant participant(options.transport());
    terrain::service::ServiceStatus status;
    terrain::service::HeartbeatPublisher heartbeat(participant, "terrain-octree", status, std::chrono::seconds(1));
    terrain::octree::OctreeNode node(participant, options, status);
    status.SetState(terrain::msg::system::SERVICE_RUNNING);
    terrain::log::Info("octree") << "running: resolution " << options.octree().resolution() << " m, block "
                                 << options.octree().block_size_voxels() << " voxels, raycast "
                                 << (options.octree().raycast() ? "on" : "off");
    terrain::service::RunUntilShutdown(
        options.logging().progress_period_s(),
        [&] {
          if (node.Process() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
        },
        [&] {
          terrain::log::Info("octree") << node.frames_integrated() << " frames integrated, "
                                       << node.map().NodeCount() << " tree nodes, "
                                       << node.batches_published() << " feature batches published";
        });
    status.SetState(terrain::msg::system::SERVICE_STOPPING);
    node.Shutdown();
    const double s = node.integrate_seconds();
    terrain::log::Info("octree") << "stopped: " << node.frames_integrated() << " frames integrated ("
                                 << std::fixed << std::setprecision(1)
                                 << (s > 0 ? node.frames_this_run() / s : 0.0)
                                 << " frames/s in IntegrateFrame, " << std::setprecision(2)
                                 << node.ground_plane_seconds() << " s in ground plane estimation, "
                                 << node.publish_seconds() << " s in " << node.publications() << " publications), "
                                 << node.map().stats().total_rejected()
                                 << " rejected by the map, " << node.batches_published() << " feature batches, "
                                 << node.map().stats().voxels_freed << " voxels freed as free space";
    return 0;
  } catch (const std::exception& e) {
    terrain::log::Error("octree") << e.what();
    return 1;
  }
}
