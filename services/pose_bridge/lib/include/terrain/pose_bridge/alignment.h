#pragma once
// Umeyama alignment and trajectory evaluation with the TUM RGB-D benchmark's definitions
// (Sturm et al., IROS 2012; evaluate_ate.py / evaluate_rpe.py):
//   association: every pair (gt i, est j) with |t_gt - (t_est + offset)| < max_difference is a
//     candidate; candidates are taken greedily by increasing time difference, each stamp at most
//     once (associate.py).
//   ATE: the estimate's positions are aligned to the ground truth's with Umeyama (rigid, or a
//     similarity with --scale); the errors are |s R p_est + t - p_gt| [m]; RMSE, mean, median,
//     std, min, max as numpy computes them (median of an even count: mean of the middle two).
//   RPE (fixed delta): for each estimate pose i, j = the estimate index closest to i + delta
//     (delta in seconds of stamp, or in frames); the pair is dropped if j is the last index
//     (evaluate_rpe.py's rule) or if either ground-truth stamp is further than twice the median
//     ground-truth interval from its estimate stamp; error E = (est_j^-1 est_i)^-1 (gt_j^-1 gt_i),
//     translational error |t(E)| [m], rotational error angle(R(E)) [rad]. No alignment needed.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "services/pose_bridge/lib/pose_bridge_options.pb.h"
#include "terrain/pose_bridge/trajectory.h"

namespace terrain {
namespace pose_bridge {

// target ~ scale * rotation * source + translation.
struct Similarity3 {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // [m]
  double scale = 1.0;

  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const;
  Eigen::Matrix3Xd Apply(const Eigen::Matrix3Xd& points) const;
  Eigen::Matrix4d Matrix() const;
};

// Least-squares similarity (Umeyama 1991) mapping `source` onto `target` (both 3 x N, same
// order): minimises sum |target_i - (s R source_i + t)|^2 with R a proper rotation (det +1);
// s = 1 unless `with_scale`. Throws std::invalid_argument on mismatched sizes, fewer than 3
// points, or a degenerate (collinear) configuration.
Similarity3 Umeyama(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                    bool with_scale);

struct ErrorStatistics {
  size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
};
// Throws std::invalid_argument on an empty list.
ErrorStatistics ComputeStatistics(std::vector<double> errors);

struct StampPair {
  size_t gt_index = 0;
  size_t est_index = 0;
};
// TUM associate.py, result sorted by gt index. max_difference_ns > 0 [ns], offset_ns [ns].
std::vector<StampPair> AssociateByStamp(const Trajectory& gt, const Trajectory& est,
                                        int64_t max_difference_ns, int64_t offset_ns = 0);

struct AteResult {
  ErrorStatistics error;  // [m]
  Similarity3 alignment;  // estimate -> ground-truth frame
  std::vector<StampPair> pairs;
  std::vector<double> errors;  // [m], one per pair
};
// Throws std::invalid_argument if fewer than 3 pairs associate (or the positions are degenerate).
AteResult EvaluateAte(const Trajectory& gt, const Trajectory& est,
                      const EvaluationOptions& options = EvaluationOptions());

struct RpeResult {
  ErrorStatistics translation;  // [m]
  ErrorStatistics rotation;     // [rad]
};
// Throws std::invalid_argument if no pose pair qualifies.
RpeResult EvaluateRpe(const Trajectory& gt, const Trajectory& est,
                      const EvaluationOptions& options = EvaluationOptions());

}  // namespace pose_bridge
}  // namespace terrain
