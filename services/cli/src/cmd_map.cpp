// terrain map: builds the semantic octree of a TUM-layout dataset offline (no DDS) with the
// library of terrain-octree, and writes the map directory (terrain/octree/map_files.h):
// octree.ot + map_state.pb (a snapshot terrain-octree can restore), octree.bt, octree_colour.ot,
// ground_plane.json,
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

CommandLine MapCommandLine(const char* program) {
  CommandLine cli(program,
                  "Builds the semantic octree of a TUM-layout dataset (poses from groundtruth.txt or "
                  "--trajectory, intrinsics from camera.json) and writes octree.ot, octree.bt, octree_colour.ot, "
                  "ground_plane.json, blocks.pb and summary.json to the map directory. With labels/ "
                  "(simulator datasets) every block gets its majority ground-truth label.");
  cli.AddOption("dataset", "DIR", "TUM-layout dataset directory");
  cli.AddOption("out", "MAPDIR", "output map directory (created)");
  cli.AddOption("config", "FILE", "terrain.octree.OctreeOptions in protobuf text format");
  cli.AddOption("resolution", "M", "fine voxel edge [m] (default: the options', 0.015)");
  cli.AddFlag("raycast", "free-space ray casting (OctoMap insertPointCloud semantics; slow at 1.5 cm)");
  cli.AddOption("max-range", "M", "ray casting: longest ray [m] (<= 0: unlimited)");
  cli.AddOption("free-space", "MODE",
                "off or projection: clear occupied voxels the camera sees through (moving people; "
                "services/octree/README.md, \"Free space\"); default projection unless --config sets free_space.mode");
  cli.AddOption("trajectory", "FILE", "TUM trajectory (timestamp tx ty tz qx qy qz qw) instead of DIR/groundtruth.txt");
  cli.AddOption("max-gap", "S", "largest gap between trajectory samples that is interpolated [s]", "0.05");
  cli.AddOption("max-frames", "N", "integrate at most the first N frames of the dataset (0 = all)", "0");
  cli.AddOption("progress-period", "S", "seconds between progress lines (0 = off)", "2");
  return cli;
}

// The octree options of --config with the command line's overrides, validated.
octree::OctreeOptions MapOptions(const CommandLine& cli) {
  octree::OctreeOptions options;
  // As terrain-octree's deploy/config/octree.pbtxt: free space by projection on.
  options.mutable_free_space()->set_mode(octree::FreeSpaceOptions::PROJECTION);
  if (cli.Has("config")) config::LoadTextFile(cli.Get("config"), &options);
  if (cli.Has("free-space")) {
    const std::string mode = cli.Get("free-space");
    if (mode != "off" && mode != "projection") {
      throw std::invalid_argument("--free-space must be off or projection, got '" + mode + "'");
    }
    options.mutable_free_space()->set_mode(mode == "off" ? octree::FreeSpaceOptions::OFF
                                                         : octree::FreeSpaceOptions::PROJECTION);
  }
  if (cli.Has("resolution")) options.set_resolution(cli.GetDouble("resolution"));
  if (cli.Flag("raycast")) options.set_raycast(true);
  if (cli.Has("max-range")) options.set_max_range(cli.GetDouble("max-range"));
  config::Validate(options, cli.Has("config") ? cli.Get("config") : "command line");
  return options;
}

// What integrating the frames left besides the map.
struct FrameCounts {
  std::map<std::string, uint64_t> skipped;  // reason -> frames
  bool any_labels = false;                  // some frame had a ground-truth label image
};


// Progress lines of the frame loop: a bar redrawn in place on a terminal, log lines otherwise.
class FrameProgress {
 public:
  FrameProgress(double period_s, std::chrono::steady_clock::time_point start)
      : period_s_(period_s),
        tty_(isatty(STDERR_FILENO) != 0),
        start_(start),
        last_progress_(start) {}

  // After frame done - 1 of total; at most one line per period, and one after the last frame.
  void Update(size_t done, size_t total, const octree::SemanticMap& map) {
    const auto now = std::chrono::steady_clock::now();
    const bool last = done == total;
    if (period_s_ > 0 &&
        (last || std::chrono::duration<double>(now - last_progress_).count() >= period_s_)) {
      last_progress_ = now;
      const double elapsed = std::chrono::duration<double>(now - start_).count();
      const double fps = done / std::max(elapsed, 1e-9);
      std::ostringstream line;
      line << ProgressBar(done, total) << " " << done << "/" << total << " frames, " << std::fixed
           << std::setprecision(1) << fps << " frames/s, ETA " << std::setprecision(0)
           << (total - done) / std::max(fps, 1e-9) << " s, " << map.stats().frames_integrated
           << " integrated";
      if (tty_) {
        std::cerr << "\r" << line.str() << (last ? "\n" : "") << std::flush;
      } else {
        log::Info(kLog) << line.str();
      }
    }
  }

 private:
  const double period_s_;  // [s], <= 0: no progress lines
  const bool tty_;
  const std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_progress_;
};

// Integrates the first `total` frames of the dataset that have a pose; counts the others.
FrameCounts IntegrateFrames(const dataset::DatasetReader& reader,
                            const pose_bridge::TrajectoryStore& store, size_t total,
                            FrameProgress* progress, octree::SemanticMap* map) {
  FrameCounts counts;
  for (size_t i = 0; i < total; ++i) {
    const dataset::FrameEntry& entry = reader.entries()[i];
    const pose_bridge::WorldPose pose = store.Associate(entry.stamp_ns);
    if (pose.state != pose_bridge::TrackingState::kTracking) {
      ++counts.skipped[std::string("no_pose_") + pose_bridge::TrackingStateName(pose.state)];
    } else {
      try {
        const dataset::Frame frame = reader.Read(i);
        if (!frame.labels.empty()) counts.any_labels = true;
        // The trajectory's world frame is the map frame.
        const octree::FrameStatus status =
            map->IntegrateFrame(dataset::WrapAsRgbdFrame(frame, reader.camera(), pose.camera_to_world));
        if (status != octree::FrameStatus::kIntegrated)
          ++counts.skipped[octree::FrameStatusName(status)];
      } catch (const dataset::DatasetError& e) {
        ++counts.skipped["unreadable"];
        log::Warn(kLog) << "frame " << i << " skipped: " << e.what();
      }
    }
    progress->Update(i + 1, total, *map);
  }
  return counts;
}

// The facts of one run that summary.json and the printed summary report besides the map's.
struct MapRun {
  std::filesystem::path dataset_dir;
  std::filesystem::path out_dir;
  std::string trajectory_path;
  bool raycast = false;
  size_t frames_in_dataset = 0;
  size_t frames_considered = 0;
  std::vector<std::string> class_names;
  FrameCounts frames;
  size_t labelled_blocks = 0;     // blocks given their ground-truth label
  double integrate_wall_s = 0.0;  // [s] the frame loop
  double total_s = 0.0;           // [s] frame loop, map post-processing and the map files
};

nlohmann::json SummaryJson(const MapRun& run, const octree::SemanticMap& map,
                           const octree::BlockFile& blocks, const octree::GroundPlaneResult& plane,
                           size_t voxels, uint64_t skipped_total) {
  const octree::IntegrationStats& st = map.stats();
  nlohmann::json summary;
  summary["dataset"] = std::filesystem::absolute(run.dataset_dir).string();
  summary["trajectory"] = run.trajectory_path;
  summary["resolution_m"] = map.resolution();
  summary["raycast"] = run.raycast;
  summary["frames_in_dataset"] = run.frames_in_dataset;
  summary["frames_considered"] = run.frames_considered;
  summary["frames_integrated"] = st.frames_integrated;
  summary["frames_rejected"] = skipped_total;
  summary["rejected_reasons"] = run.frames.skipped;
  summary["points_integrated"] = st.points_integrated;
  summary["points_invalid_depth"] = st.points_invalid_depth;
  summary["points_outside_map"] = st.points_outside_map;
  summary["occupied_voxels"] = voxels;
  summary["leaves"] = map.LeafCount();
  summary["bytes"] = map.MemoryUsage();
  summary["blocks"] = blocks.blocks.size();
  summary["blocks_labelled"] = blocks.LabelledCount();
  summary["regions"] = map.AllRegions().size();
  summary["class_names"] = run.class_names;
  summary["ground_plane_ok"] = plane.ok;
  summary["integrate_seconds"] = st.integrate_seconds;
  summary["wall_seconds"] = run.total_s;
  summary["points_per_second"] = st.points_integrated / std::max(st.integrate_seconds, 1e-9);
  summary["frames_per_second"] = st.frames_integrated / std::max(run.integrate_wall_s, 1e-9);
  return summary;
}

void PrintSummary(const MapRun& run, const octree::SemanticMap& map,
                  const octree::BlockFile& blocks, const octree::GroundPlaneResult& plane,
                  size_t voxels, uint64_t skipped_total) {
  const octree::IntegrationStats& st = map.stats();
  std::cout << "map of " << run.dataset_dir.string() << " in " << run.out_dir.string() << "\n"
            << "  frames: " << st.frames_integrated << " integrated, " << skipped_total << " rejected";
  for (const auto& kv : run.frames.skipped)
    std::cout << " (" << kv.first << ": " << kv.second << ")";
  std::cout << "\n"
            << "  voxels: " << voxels << " occupied at " << map.resolution() << " m, "
            << map.LeafCount() << " leaves, " << map.MemoryUsage() / 1024 << " KiB\n"
            << "  blocks: " << blocks.blocks.size() << " (" << run.labelled_blocks
            << " with ground-truth labels) in " << map.AllRegions().size() << " regions\n"
            << std::fixed << std::setprecision(2) << "  time: " << run.total_s << " s total, "
            << st.integrate_seconds << " s integrating, " << std::setprecision(0)
            << st.points_integrated / std::max(st.integrate_seconds, 1e-9) << " points/s\n";
  if (plane.ok) {
    const octree::Plane p = *map.ground_plane();
    std::cout << std::setprecision(4) << "  ground plane: n = (" << p.normal.x() << ", " << p.normal.y() << ", "
              << p.normal.z() << "), d = " << p.offset << " m\n";
  }
}

// Writes summary.json and prints the summary of the run.
void ReportMap(const MapRun& run, const octree::SemanticMap& map, const octree::BlockFile& blocks,
               const octree::GroundPlaneResult& plane) {
  const size_t voxels = map.OccupiedVoxelCentres().size();
  uint64_t skipped_total = 0;
  for (const auto& kv : run.frames.skipped) skipped_total += kv.second;
  const nlohmann::json summary = SummaryJson(run, map, blocks, plane, voxels, skipped_total);
  {
    std::ofstream out(run.out_dir / "summary.json");
    out << summary.dump(2) << "\n";
    if (!out) throw std::runtime_error((run.out_dir / "summary.json").string() + ": write failed");
  }
  PrintSummary(run, map, blocks, plane, voxels, skipped_total);
}

// Ground plane over the whole map, ground-truth labels into the voxels, features of all blocks;
// then the map files, summary.json and the printed summary. `start`: the frame loop's start.
void FinishMap(std::chrono::steady_clock::time_point start, MapRun* run, octree::SemanticMap* map) {
  const octree::GroundPlaneResult plane = map->EstimateGroundPlane();
  if (!plane.ok) log::Warn(kLog) << "no ground plane: " << plane.message << " (heights measured from z = 0)";
  run->labelled_blocks = run->frames.any_labels ? map->ApplyGroundTruthLabels() : 0;
  const octree::BlockFile blocks = octree::CollectBlocks(
      *map, std::filesystem::absolute(run->dataset_dir).string(), run->class_names);

  std::filesystem::create_directories(run->out_dir);
  map->SaveSnapshot(run->out_dir.string());  // octree.ot + map_state.pb
  map->ExportOccupancyBt((run->out_dir / "octree.bt").string());
  map->ExportColourOt((run->out_dir / "octree_colour.ot").string());  // OctoMap's ColorOcTree
  octree::WriteGroundPlaneJson((run->out_dir / octree::kGroundPlaneFileName).string(),
                               map->ground_plane(), plane);
  octree::WriteBlockFile((run->out_dir / octree::kBlockFileName).string(), blocks);
  run->total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ReportMap(*run, *map, blocks, plane);
}

}  // namespace

int RunMap(int argc, const char* const* argv) {
  CommandLine cli = MapCommandLine(argv[0]);
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (!cli.Has("dataset") || !cli.Has("out")) {
    std::cerr << argv[0] << ": --dataset DIR and --out MAPDIR are required\n";
    return 2;
  }
  MapRun run;
  run.dataset_dir = cli.Get("dataset");
  run.out_dir = cli.Get("out");
  const std::filesystem::path& dataset_dir = run.dataset_dir;
  const octree::OctreeOptions options = MapOptions(cli);
  run.raycast = options.raycast();

  // Poses: the pose bridge's parser and association rules (frames without a pose are skipped).
  run.trajectory_path =
      cli.Has("trajectory") ? cli.Get("trajectory") : (dataset_dir / "groundtruth.txt").string();
  if (!std::filesystem::exists(run.trajectory_path)) {
    std::cerr << argv[0] << ": no poses: " << run.trajectory_path
              << " does not exist (give --trajectory FILE)\n";
    return 2;
  }
  pose_bridge::AssociationOptions association;
  association.set_max_gap_s(cli.GetDouble("max-gap"));
  pose_bridge::TrajectoryStore store(association);
  store.AddTrajectory(pose_bridge::ReadTrajectoryFile(run.trajectory_path));

  dataset::DatasetOptions dataset_options;
  dataset_options.set_read_poses(false);  // poses come from the trajectory store above
  dataset::DatasetReader reader(dataset_dir.string(), dataset_options);
  const map_types::CameraModel& camera = reader.camera();
  run.class_names = ReadClassNames(dataset_dir);

  run.frames_in_dataset = reader.size();
  size_t total = reader.size();
  const long long max_frames = cli.GetInt("max-frames");
  if (max_frames > 0) total = std::min(total, static_cast<size_t>(max_frames));
  run.frames_considered = total;
  log::Info(kLog) << "dataset " << dataset_dir.string() << ": " << reader.size() << " frames ("
                  << total << " used), camera " << camera.width << "x" << camera.height << ", trajectory "
                  << run.trajectory_path << " with " << store.size() << " poses, resolution "
                  << options.resolution() << " m, raycast " << (options.raycast() ? "on" : "off");

  octree::SemanticMap map(options);
  const double progress_period = cli.GetDouble("progress-period");
  const auto start = std::chrono::steady_clock::now();
  FrameProgress progress(progress_period, start);
  run.frames = IntegrateFrames(reader, store, total, &progress, &map);
  run.integrate_wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  FinishMap(start, &run, &map);
  return 0;
}

}  // namespace cli
}  // namespace terrain
