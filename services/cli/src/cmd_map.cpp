// terrain map: builds the semantic octree of a TUM-layout dataset offline (no DDS) with the
// library of terrain-octree, and writes the map directory (terrain/octree/map_files.h):
// octree.ot + map_state.pb (a snapshot terrain-octree can restore), octree.bt, ground_plane.json,
// blocks.pb (features + ground-truth labels for `terrain train`) and summary.json.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "common/dataset/dataset_options.pb.h"
#include "services/octree/lib/octree_options.pb.h"
#include "subcommands.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/dataset/reader.h"
#include "terrain/octree/map_files.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/pose_bridge/trajectory.h"
#include "terrain/pose_bridge/trajectory_store.h"

namespace terrain {
namespace cli {
namespace {

constexpr const char* kLog = "map";

// Class names of a simulator dataset (gt/grid.json "classes"), empty when absent.
std::vector<std::string> ReadClassNames(const std::filesystem::path& dataset) {
  const std::filesystem::path path = dataset / "gt" / "grid.json";
  std::vector<std::string> names;
  std::ifstream in(path);
  if (!in) return names;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.contains("classes")) names = j.at("classes").get<std::vector<std::string>>();
  } catch (const std::exception& e) {
    log::Warn(kLog) << path.string() << ": no class names read (" << e.what() << ")";
  }
  return names;
}

std::string ProgressBar(size_t done, size_t total) {
  constexpr int kWidth = 30;
  const int filled = total == 0 ? kWidth : static_cast<int>(kWidth * done / total);
  return "[" + std::string(static_cast<size_t>(filled), '#') + std::string(static_cast<size_t>(kWidth - filled), '.') + "]";
}

}  // namespace

int RunMap(int argc, const char* const* argv) {
  CommandLine cli(argv[0],
                  "Builds the semantic octree of a TUM-layout dataset (poses from groundtruth.txt or "
                  "--trajectory, intrinsics from camera.json) and writes octree.ot, octree.bt, "
                  "ground_plane.json, blocks.pb and summary.json to the map directory. With labels/ "
                  "(simulator datasets) every block gets its majority ground-truth label.");
  cli.AddOption("dataset", "DIR", "TUM-layout dataset directory");
  cli.AddOption("out", "MAPDIR", "output map directory (created)");
  cli.AddOption("config", "FILE", "terrain.octree.OctreeOptions in protobuf text format");
  cli.AddOption("resolution", "M", "fine voxel edge [m] (default: the options', 0.015)");
  cli.AddFlag("raycast", "free-space ray casting (OctoMap insertPointCloud semantics; slow at 1.5 cm)");
  cli.AddOption("max-range", "M", "ray casting: longest ray [m] (<= 0: unlimited)");
  cli.AddOption("trajectory", "FILE", "TUM trajectory (timestamp tx ty tz qx qy qz qw) instead of DIR/groundtruth.txt");
  cli.AddOption("max-gap", "S", "largest gap between trajectory samples that is interpolated [s]", "0.05");
  cli.AddOption("max-frames", "N", "integrate at most the first N frames of the dataset (0 = all)", "0");
  cli.AddOption("progress-period", "S", "seconds between progress lines (0 = off)", "2");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (!cli.Has("dataset") || !cli.Has("out")) {
    std::cerr << argv[0] << ": --dataset DIR and --out MAPDIR are required\n";
    return 2;
  }
  const std::filesystem::path dataset_dir = cli.Get("dataset");
  const std::filesystem::path out_dir = cli.Get("out");

  octree::OctreeOptions options;
  if (cli.Has("config")) config::LoadTextFile(cli.Get("config"), &options);
  if (cli.Has("resolution")) options.set_resolution(cli.GetDouble("resolution"));
  if (cli.Flag("raycast")) options.set_raycast(true);
  if (cli.Has("max-range")) options.set_max_range(cli.GetDouble("max-range"));
  config::Validate(options, cli.Has("config") ? cli.Get("config") : "command line");

  // Poses: the pose bridge's parser and association rules (frames without a pose are skipped).
  const std::string trajectory_path =
      cli.Has("trajectory") ? cli.Get("trajectory") : (dataset_dir / "groundtruth.txt").string();
  if (!std::filesystem::exists(trajectory_path)) {
    std::cerr << argv[0] << ": no poses: " << trajectory_path
              << " does not exist (give --trajectory FILE)\n";
    return 2;
  }
  pose_bridge::AssociationOptions association;
  association.set_max_gap_s(cli.GetDouble("max-gap"));
  pose_bridge::TrajectoryStore store(association);
  store.AddTrajectory(pose_bridge::ReadTrajectoryFile(trajectory_path));

  dataset::DatasetOptions dataset_options;
  dataset_options.set_read_poses(false);  // poses come from the trajectory store above
  dataset::DatasetReader reader(dataset_dir.string(), dataset_options);
  const map_types::CameraModel& camera = reader.camera();
  const std::vector<std::string> class_names = ReadClassNames(dataset_dir);

  size_t total = reader.size();
  const long long max_frames = cli.GetInt("max-frames");
  if (max_frames > 0) total = std::min(total, static_cast<size_t>(max_frames));
  log::Info(kLog) << "dataset " << dataset_dir.string() << ": " << reader.size() << " frames ("
                  << total << " used), camera " << camera.width << "x" << camera.height << ", trajectory "
                  << trajectory_path << " with " << store.size() << " poses, resolution "
                  << options.resolution() << " m, raycast " << (options.raycast() ? "on" : "off");

  octree::SemanticMap map(options);
  std::map<std::string, uint64_t> skipped;  // reason -> frames
  bool any_labels = false;
  const double progress_period = cli.GetDouble("progress-period");
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  auto last_progress = start;
  for (size_t i = 0; i < total; ++i) {
    const dataset::FrameEntry& entry = reader.entries()[i];
    const pose_bridge::WorldPose pose = store.Associate(entry.stamp_ns);
    if (pose.state != pose_bridge::TrackingState::kTracking) {
      ++skipped[std::string("no_pose_") + pose_bridge::TrackingStateName(pose.state)];
    } else {
      try {
        const dataset::Frame frame = reader.Read(i);
        octree::RgbdFrame f;
        f.stamp_ns = frame.stamp_ns;
        // The images are only read during IntegrateFrame: wrap the vectors without copies.
        f.depth = cv::Mat(frame.height, frame.width, CV_16UC1, const_cast<uint16_t*>(frame.depth.data()));
        f.rgb = cv::Mat(frame.height, frame.width, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
        if (!frame.labels.empty()) {
          f.labels = cv::Mat(frame.height, frame.width, CV_8UC1, const_cast<uint8_t*>(frame.labels.data()));
          any_labels = true;
        }
        f.camera = camera;
        f.camera.depth_scale = frame.depth_scale;
        f.camera_to_map = pose.camera_to_world;  // the trajectory's world frame is the map frame
        f.tracked = true;
        const octree::FrameStatus status = map.IntegrateFrame(f);
        if (status != octree::FrameStatus::kIntegrated) ++skipped[octree::FrameStatusName(status)];
      } catch (const dataset::DatasetError& e) {
        ++skipped["unreadable"];
        log::Warn(kLog) << "frame " << i << " skipped: " << e.what();
      }
    }
    const auto now = std::chrono::steady_clock::now();
    const bool last = i + 1 == total;
    if (progress_period > 0 && (last || std::chrono::duration<double>(now - last_progress).count() >= progress_period)) {
      last_progress = now;
      const double elapsed = std::chrono::duration<double>(now - start).count();
      const double fps = (i + 1) / std::max(elapsed, 1e-9);
      std::ostringstream line;
      line << ProgressBar(i + 1, total) << " " << (i + 1) << "/" << total << " frames, " << std::fixed
           << std::setprecision(1) << fps << " frames/s, ETA " << std::setprecision(0)
           << (total - i - 1) / std::max(fps, 1e-9) << " s, " << map.stats().frames_integrated << " integrated";
      if (tty) {
        std::cerr << "\r" << line.str() << (last ? "\n" : "") << std::flush;
      } else {
        log::Info(kLog) << line.str();
      }
    }
  }
  const double integrate_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // Ground plane over the whole map, ground-truth labels into the voxels, features of all blocks.
  const octree::GroundPlaneResult plane = map.EstimateGroundPlane();
  if (!plane.ok) log::Warn(kLog) << "no ground plane: " << plane.message << " (heights measured from z = 0)";
  const size_t labelled_blocks = any_labels ? map.ApplyGroundTruthLabels() : 0;
  const octree::BlockFile blocks = octree::CollectBlocks(map, std::filesystem::absolute(dataset_dir).string(), class_names);

  std::filesystem::create_directories(out_dir);
  map.SaveSnapshot(out_dir.string());  // octree.ot + map_state.pb
  map.ExportOccupancyBt((out_dir / "octree.bt").string());
  octree::WriteGroundPlaneJson((out_dir / octree::kGroundPlaneFileName).string(), map.ground_plane(), plane);
  octree::WriteBlockFile((out_dir / octree::kBlockFileName).string(), blocks);
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  const octree::IntegrationStats& st = map.stats();
  const size_t voxels = map.OccupiedVoxelCentres().size();
  uint64_t skipped_total = 0;
  for (const auto& kv : skipped) skipped_total += kv.second;
  nlohmann::json summary;
  summary["dataset"] = std::filesystem::absolute(dataset_dir).string();
  summary["trajectory"] = trajectory_path;
  summary["resolution_m"] = map.resolution();
  summary["raycast"] = options.raycast();
  summary["frames_in_dataset"] = reader.size();
  summary["frames_considered"] = total;
  summary["frames_integrated"] = st.frames_integrated;
  summary["frames_rejected"] = skipped_total;
  summary["rejected_reasons"] = skipped;
  summary["points_integrated"] = st.points_integrated;
  summary["points_invalid_depth"] = st.points_invalid_depth;
  summary["points_outside_map"] = st.points_outside_map;
  summary["occupied_voxels"] = voxels;
  summary["leaves"] = map.LeafCount();
  summary["bytes"] = map.MemoryUsage();
  summary["blocks"] = blocks.blocks.size();
  summary["blocks_labelled"] = blocks.LabelledCount();
  summary["regions"] = map.AllRegions().size();
  summary["class_names"] = class_names;
  summary["ground_plane_ok"] = plane.ok;
  summary["integrate_seconds"] = st.integrate_seconds;
  summary["wall_seconds"] = total_s;
  summary["points_per_second"] = st.points_integrated / std::max(st.integrate_seconds, 1e-9);
  summary["frames_per_second"] = st.frames_integrated / std::max(integrate_wall_s, 1e-9);
  {
    std::ofstream out(out_dir / "summary.json");
    out << summary.dump(2) << "\n";
    if (!out) throw std::runtime_error((out_dir / "summary.json").string() + ": write failed");
  }

  std::cout << "map of " << dataset_dir.string() << " in " << out_dir.string() << "\n"
            << "  frames: " << st.frames_integrated << " integrated, " << skipped_total << " rejected";
  for (const auto& kv : skipped) std::cout << " (" << kv.first << ": " << kv.second << ")";
  std::cout << "\n"
            << "  voxels: " << voxels << " occupied at " << map.resolution() << " m, " << map.LeafCount()
            << " leaves, " << map.MemoryUsage() / 1024 << " KiB\n"
            << "  blocks: " << blocks.blocks.size() << " (" << labelled_blocks << " with ground-truth labels) in "
            << map.AllRegions().size() << " regions\n"
            << std::fixed << std::setprecision(2) << "  time: " << total_s << " s total, " << st.integrate_seconds
            << " s integrating, " << std::setprecision(0)
            << st.points_integrated / std::max(st.integrate_seconds, 1e-9) << " points/s\n";
  if (plane.ok) {
    const octree::Plane p = *map.ground_plane();
    std::cout << std::setprecision(4) << "  ground plane: n = (" << p.normal.x() << ", " << p.normal.y() << ", "
              << p.normal.z() << "), d = " << p.offset << " m\n";
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
