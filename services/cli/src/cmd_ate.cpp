// terrain ate: absolute trajectory error (ATE) of an estimated trajectory against ground truth,
// with the TUM RGB-D benchmark's definitions, and optionally the relative pose error (RPE).
#include <iomanip>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "services/pose_bridge/lib/pose_bridge_options.pb.h"
#include "subcommands.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/pose_bridge/alignment.h"
#include "terrain/pose_bridge/trajectory.h"

namespace terrain {
namespace cli {
namespace {

nlohmann::json StatsJson(const pose_bridge::ErrorStatistics& s) {
  return {{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"std", s.std},
          {"min", s.min},   {"max", s.max},   {"pairs", s.count}};
}

void PrintStats(std::ostream& out, const std::string& prefix, const pose_bridge::ErrorStatistics& s,
                double factor, const char* unit) {
  out << prefix << ".rmse " << s.rmse * factor << " " << unit << "\n"
      << prefix << ".mean " << s.mean * factor << " " << unit << "\n"
      << prefix << ".median " << s.median * factor << " " << unit << "\n"
      << prefix << ".std " << s.std * factor << " " << unit << "\n"
      << prefix << ".min " << s.min * factor << " " << unit << "\n"
      << prefix << ".max " << s.max * factor << " " << unit << "\n";
}

}  // namespace

int RunAte(int argc, const char* const* argv) {
  CommandLine cli(argv[0],
                  "Absolute trajectory error of --est against --gt (TUM format: timestamp tx ty tz "
                  "qx qy qz qw): stamps associated within --max-difference, the estimate aligned "
                  "with Umeyama (rigid; a similarity with --scale), errors in metres. Exit 1 on "
                  "bad input, naming the file and line.");
  cli.AddOption("gt", "FILE", "ground-truth trajectory");
  cli.AddOption("est", "FILE", "estimated trajectory (e.g. ORB-SLAM2 CameraTrajectory.txt)");
  cli.AddFlag("scale", "also estimate a scale (monocular SLAM)");
  cli.AddOption("max-difference", "S", "largest stamp difference of a pair [s]", "0.02");
  cli.AddOption("offset", "S", "time offset added to the estimate's stamps [s]", "0");
  cli.AddOption("rpe-delta", "N", "also compute the RPE over this fixed delta (see --rpe-unit)");
  cli.AddOption("rpe-unit", "s|f", "unit of --rpe-delta: seconds or frames", "s");
  cli.AddOption("quaternion-tolerance", "X", "accepted | |q| - 1 | of the input quaternions",
                "0.001");
  cli.AddFlag("json", "print a JSON object (rmse, mean, median, max [m], pairs, ...)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (!cli.Has("gt") || !cli.Has("est")) {
    std::cerr << argv[0] << ": --gt and --est are required\n" << cli.Usage();
    return 2;
  }

  pose_bridge::PoseBridgeOptions options;
  options.mutable_parse()->set_quaternion_tolerance(cli.GetDouble("quaternion-tolerance"));
  auto* evaluation = options.mutable_evaluation();
  evaluation->set_max_difference_s(cli.GetDouble("max-difference"));
  evaluation->set_offset_s(cli.GetDouble("offset"));
  evaluation->set_with_scale(cli.Flag("scale"));
  const bool want_rpe = cli.Has("rpe-delta");
  if (want_rpe) {
    evaluation->set_rpe_delta(cli.GetDouble("rpe-delta"));
    const std::string unit = cli.Get("rpe-unit");
    if (unit == "s") {
      evaluation->set_rpe_delta_unit(pose_bridge::EvaluationOptions::SECONDS);
    } else if (unit == "f") {
      evaluation->set_rpe_delta_unit(pose_bridge::EvaluationOptions::FRAMES);
    } else {
      std::cerr << argv[0] << ": --rpe-unit must be 's' or 'f', got '" << unit << "'\n";
      return 2;
    }
  }
  try {
    config::Validate(options, "command line");
  } catch (const config::ConfigError& e) {
    std::cerr << argv[0] << ": " << e.what() << "\n";
    return 2;
  }

  const pose_bridge::Trajectory gt = pose_bridge::ReadTrajectoryFile(cli.Get("gt"), options.parse());
  const pose_bridge::Trajectory est =
      pose_bridge::ReadTrajectoryFile(cli.Get("est"), options.parse());
  const pose_bridge::AteResult ate = pose_bridge::EvaluateAte(gt, est, *evaluation);
  pose_bridge::RpeResult rpe;
  if (want_rpe) rpe = pose_bridge::EvaluateRpe(gt, est, *evaluation);

  if (cli.Flag("json")) {
    nlohmann::json out = {{"rmse", ate.error.rmse},     {"mean", ate.error.mean},
                          {"median", ate.error.median}, {"max", ate.error.max},
                          {"min", ate.error.min},       {"std", ate.error.std},
                          {"pairs", ate.pairs.size()},  {"with_scale", cli.Flag("scale")},
                          {"scale", ate.alignment.scale}};
    nlohmann::json matrix = nlohmann::json::array();
    const Eigen::Matrix4d m = ate.alignment.Matrix();
    for (int r = 0; r < 4; ++r) {
      matrix.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
    }
    out["alignment"] = matrix;  // est -> gt, row-major 4x4 (s R | t)
    if (want_rpe) {
      out["rpe"] = {{"delta", evaluation->rpe_delta()},
                    {"delta_unit", cli.Get("rpe-unit")},
                    {"translation", StatsJson(rpe.translation)},
                    {"rotation_rad", StatsJson(rpe.rotation)}};
    }
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::cout << std::fixed << std::setprecision(6);
  std::cout << "compared_pose_pairs " << ate.pairs.size() << " pairs\n";
  PrintStats(std::cout, "absolute_translational_error", ate.error, 1.0, "m");
  if (cli.Flag("scale")) std::cout << "alignment.scale " << ate.alignment.scale << "\n";
  if (want_rpe) {
    std::cout << "relative_pose_pairs " << rpe.translation.count << " pairs (delta "
              << evaluation->rpe_delta() << " " << cli.Get("rpe-unit") << ")\n";
    PrintStats(std::cout, "translational_error", rpe.translation, 1.0, "m");
    PrintStats(std::cout, "rotational_error", rpe.rotation, 180.0 / 3.14159265358979323846, "deg");
  }
  return 0;
}

}  // namespace cli
}  // namespace terrain
