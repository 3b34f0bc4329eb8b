#include "terrain/pose_bridge/alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <tuple>

#include <Eigen/SVD>

namespace terrain {
namespace pose_bridge {
namespace {

int64_t ToNs(double seconds) { return static_cast<int64_t>(std::llround(seconds * 1e9)); }

// Index of the element of the sorted `values` closest to `target` (earlier on a tie).
template <typename T>
size_t ClosestIndex(const std::vector<T>& values, T target) {
  const auto it = std::lower_bound(values.begin(), values.end(), target);
  if (it == values.begin()) return 0;
  if (it == values.end()) return values.size() - 1;
  const size_t hi = static_cast<size_t>(it - values.begin());
  return (target - values[hi - 1] <= *it - target) ? hi - 1 : hi;
}

std::vector<int64_t> Stamps(const Trajectory& trajectory) {
  std::vector<int64_t> stamps;
  stamps.reserve(trajectory.size());
  for (const auto& s : trajectory) stamps.push_back(s.stamp_ns);
  return stamps;
}

double RotationAngle(const Eigen::Matrix3d& r) {
  return std::acos(std::min(1.0, std::max(-1.0, (r.trace() - 1.0) / 2.0)));
}

}  // namespace

Eigen::Vector3d Similarity3::Apply(const Eigen::Vector3d& p) const {
  return scale * (rotation * p) + translation;
}

Eigen::Matrix3Xd Similarity3::Apply(const Eigen::Matrix3Xd& points) const {
  return (scale * (rotation * points)).colwise() + translation;
}

Eigen::Matrix4d Similarity3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Similarity3 Umeyama(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                    bool with_scale) {
  if (source.cols() != target.cols()) {
    throw std::invalid_argument("Umeyama: " + std::to_string(source.cols()) + " source points but " +
                                std::to_string(target.cols()) + " target points");
  }
  const Eigen::Index n = source.cols();
  if (n < 3) throw std::invalid_argument("Umeyama: need at least 3 point pairs, got " + std::to_string(n));
  if (!source.allFinite() || !target.allFinite()) {
    throw std::invalid_argument("Umeyama: points are not all finite");
  }
  const double inv_n = 1.0 / static_cast<double>(n);
  const Eigen::Vector3d mean_src = source.rowwise().sum() * inv_n;
  const Eigen::Vector3d mean_dst = target.rowwise().sum() * inv_n;
  const Eigen::Matrix3Xd src = source.colwise() - mean_src;
  const Eigen::Matrix3Xd dst = target.colwise() - mean_dst;
  // Cross-covariance Sigma = 1/n sum (y_i - mu_y)(x_i - mu_x)^T (Umeyama eq. 38).
  const Eigen::Matrix3d sigma = dst * src.transpose() * inv_n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  if (!(d(1) > 1e-12 * std::max(1.0, d(0)))) {
    throw std::invalid_argument(
        "Umeyama: degenerate point configuration (the points are collinear or coincide)");
  }
  Eigen::Vector3d s(1, 1, 1);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) s(2) = -1;  // eq. 39/43
  Similarity3 result;
  result.rotation = svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
  if (with_scale) {
    const double var_src = src.squaredNorm() * inv_n;  // sigma_x^2, eq. 36
    if (!(var_src > 0)) throw std::invalid_argument("Umeyama: source points have no spread");
    result.scale = d.dot(s) / var_src;  // eq. 42: tr(D S) / sigma_x^2
  }
  result.translation = mean_dst - result.scale * (result.rotation * mean_src);  // eq. 41
  return result;
}

ErrorStatistics ComputeStatistics(std::vector<double> errors) {
  if (errors.empty()) throw std::invalid_argument("error statistics of an empty list");
  ErrorStatistics st;
  st.count = errors.size();
  const double n = static_cast<double>(errors.size());
  double sum = 0, sum_sq = 0;
  for (double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  st.mean = sum / n;
  st.rmse = std::sqrt(sum_sq / n);
  double var = 0;
  for (double e : errors) var += (e - st.mean) * (e - st.mean);
  st.std = std::sqrt(var / n);  // numpy.std: population
  std::sort(errors.begin(), errors.end());
  st.min = errors.front();
  st.max = errors.back();
  const size_t mid = errors.size() / 2;
  st.median = (errors.size() % 2 == 1) ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return st;
}

std::vector<StampPair> AssociateByStamp(const Trajectory& gt, const Trajectory& est,
                                        int64_t max_difference_ns, int64_t offset_ns) {
  if (max_difference_ns <= 0) throw std::invalid_argument("max_difference must be > 0");
  // Candidates |t_gt - (t_est + offset)| < max_difference, both lists sorted by stamp.
  std::vector<std::tuple<int64_t, size_t, size_t>> candidates;  // (|dt|, gt, est)
  size_t lo = 0;
  for (size_t j = 0; j < est.size(); ++j) {
    const int64_t t = est[j].stamp_ns + offset_ns;
    while (lo < gt.size() && gt[lo].stamp_ns <= t - max_difference_ns) ++lo;
    for (size_t i = lo; i < gt.size() && gt[i].stamp_ns < t + max_difference_ns; ++i) {
      candidates.emplace_back(std::llabs(gt[i].stamp_ns - t), i, j);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<char> gt_used(gt.size(), 0), est_used(est.size(), 0);
  std::vector<StampPair> pairs;
  for (const auto& [dt, i, j] : candidates) {
    (void)dt;
    if (gt_used[i] || est_used[j]) continue;
    gt_used[i] = est_used[j] = 1;
    pairs.push_back({i, j});
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const StampPair& a, const StampPair& b) { return a.gt_index < b.gt_index; });
  return pairs;
}

AteResult EvaluateAte(const Trajectory& gt, const Trajectory& est,
                      const EvaluationOptions& options) {
  AteResult result;
  result.pairs = AssociateByStamp(gt, est, ToNs(options.max_difference_s()), ToNs(options.offset_s()));
  if (result.pairs.size() < 3) {
    throw std::invalid_argument(
        "ATE: only " + std::to_string(result.pairs.size()) +
        " ground-truth / estimate stamp pairs within max_difference " +
        std::to_string(options.max_difference_s()) + " s (need at least 3; check --offset)");
  }
  const Eigen::Index n = static_cast<Eigen::Index>(result.pairs.size());
  Eigen::Matrix3Xd est_xyz(3, n), gt_xyz(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    est_xyz.col(k) = est[result.pairs[static_cast<size_t>(k)].est_index].position;
    gt_xyz.col(k) = gt[result.pairs[static_cast<size_t>(k)].gt_index].position;
  }
  result.alignment = Umeyama(est_xyz, gt_xyz, options.with_scale());
  const Eigen::Matrix3Xd aligned = result.alignment.Apply(est_xyz);
  result.errors.resize(static_cast<size_t>(n));
  for (Eigen::Index k = 0; k < n; ++k) {
    result.errors[static_cast<size_t>(k)] = (aligned.col(k) - gt_xyz.col(k)).norm();
  }
  result.error = ComputeStatistics(result.errors);
  return result;
}

RpeResult EvaluateRpe(const Trajectory& gt, const Trajectory& est,
                      const EvaluationOptions& options) {
  if (gt.size() < 2 || est.size() < 2) {
    throw std::invalid_argument("RPE: both trajectories need at least 2 poses");
  }
  const std::vector<int64_t> gt_stamps = Stamps(gt);
  const std::vector<int64_t> est_stamps = Stamps(est);
  const int64_t offset = ToNs(options.offset_s());
  std::vector<int64_t> intervals;
  for (size_t i = 1; i < gt_stamps.size(); ++i) intervals.push_back(gt_stamps[i] - gt_stamps[i - 1]);
  std::sort(intervals.begin(), intervals.end());
  const size_t mid = intervals.size() / 2;
  const double median_interval =
      (intervals.size() % 2 == 1) ? static_cast<double>(intervals[mid])
                                  : 0.5 * static_cast<double>(intervals[mid - 1] + intervals[mid]);
  const double max_gt_difference = 2.0 * median_interval;  // [ns]

  std::vector<double> trans, rot;
  const size_t last = est.size() - 1;
  for (size_t i = 0; i < est.size(); ++i) {
    size_t j;
    if (options.rpe_delta_unit() == EvaluationOptions::FRAMES) {
      const auto delta = static_cast<size_t>(std::llround(options.rpe_delta()));
      j = std::min(last, i + delta);
    } else {
      j = ClosestIndex(est_stamps, est_stamps[i] + ToNs(options.rpe_delta()));
    }
    if (j == last) continue;  // evaluate_rpe.py's rule
    const size_t g0 = ClosestIndex(gt_stamps, est_stamps[i] + offset);
    const size_t g1 = ClosestIndex(gt_stamps, est_stamps[j] + offset);
    if (std::abs(static_cast<double>(gt_stamps[g0] - (est_stamps[i] + offset))) > max_gt_difference ||
        std::abs(static_cast<double>(gt_stamps[g1] - (est_stamps[j] + offset))) > max_gt_difference) {
      continue;
    }
    const Eigen::Isometry3d est_rel = est[j].CameraToWorld().inverse() * est[i].CameraToWorld();
    const Eigen::Isometry3d gt_rel = gt[g1].CameraToWorld().inverse() * gt[g0].CameraToWorld();
    const Eigen::Isometry3d error = est_rel.inverse() * gt_rel;
    trans.push_back(error.translation().norm());
    rot.push_back(RotationAngle(error.linear()));
  }
  if (trans.empty()) {
    throw std::invalid_argument("RPE: no pose pair at the given delta has ground truth close enough");
  }
  RpeResult result;
  result.translation = ComputeStatistics(trans);
  result.rotation = ComputeStatistics(rot);
  return result;
}

}  // namespace pose_bridge
}  // namespace terrain
