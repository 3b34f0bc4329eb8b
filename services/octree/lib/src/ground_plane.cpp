#include "terrain/octree/ground_plane.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>

namespace terrain {
namespace octree {

bool PcaNormal(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* normal,
               Eigen::Vector3d* centroid) {
  if (points.size() < 3) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p - mean;
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(points.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  if (solver.info() != Eigen::Success) return false;
  // Eigenvalues ascending: column 0 is the direction of least variance.
  Eigen::Vector3d n = solver.eigenvectors().col(0).normalized();
  if (n.z() < 0) n = -n;
  *normal = n;
  *centroid = mean;
  return true;
}

namespace {

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

void SelectInliers(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& n,
                   double d, double half_width, std::vector<Eigen::Vector3d>* inliers) {
  inliers->clear();
  inliers->reserve(points.size());
  for (const auto& p : points) {
    if (std::abs(p.dot(n) - d) < half_width) inliers->push_back(p);
  }
}

// Buffers of PeakCount, reused over the ~1 250 candidate normals of one estimate (allocating
// them per candidate was a third of the estimate's time on a 1.6 M-leaf map).
struct PeakScratch {
  std::vector<double> s;
  std::vector<uint32_t> w0, w1;
};

// Points in the fullest bin of width tau along n, best of two bin phases (0 and tau / 2).
size_t PeakCount(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& n, double tau,
                 PeakScratch* scratch) {
  if (points.empty()) return 0;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::vector<double>& s = scratch->s;
  s.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    s[i] = points[i].dot(n);
    lo = std::min(lo, s[i]);
    hi = std::max(hi, s[i]);
  }
  const size_t bins = static_cast<size_t>(std::floor((hi - lo) / tau)) + 2;
  std::vector<uint32_t>& w0 = scratch->w0;
  std::vector<uint32_t>& w1 = scratch->w1;
  w0.assign(bins, 0);
  w1.assign(bins, 0);
  for (double v : s) {
    ++w0[static_cast<size_t>((v - lo) / tau)];
    ++w1[static_cast<size_t>((v - lo) / tau + 0.5)];
  }
  return std::max(*std::max_element(w0.begin(), w0.end()), *std::max_element(w1.begin(), w1.end()));
}

}  // namespace

GroundPlaneResult EstimateGroundPlane(const std::vector<Eigen::Vector3d>& points,
                                      const GroundPlaneOptions& options) {
  GroundPlaneResult result;
  const double tau = options.bin_width();  // [m]
  if (!(tau > 0)) {
    result.message = "bin width must be > 0";
    return result;
  }
  // Step 1: coarse normal by PCA.
  Eigen::Vector3d n_c, c_c;
  if (!PcaNormal(points, &n_c, &c_c)) {
    result.message = "fewer than 3 points";
    return result;
  }
  result.coarse_normal_tilt = AngleBetween(n_c, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d raw = n_c;
  if (options.search_angle() > 0) {
    // Seeded subsample for scoring.
    std::vector<Eigen::Vector3d> sample;
    const size_t want = static_cast<size_t>(options.search_samples());
    if (points.size() <= want) {
      sample = points;
    } else {
      std::mt19937_64 rng(options.seed());
      std::uniform_int_distribution<size_t> pick(0, points.size() - 1);
      sample.reserve(want);
      for (size_t i = 0; i < want; ++i) sample.push_back(points[pick(rng)]);
    }
    const Eigen::Vector3d centre = options.use_gravity_prior() ? Eigen::Vector3d::UnitZ() : raw;
    result.gravity_prior_used = options.use_gravity_prior();
    // Orthonormal basis (e1, e2) perpendicular to the centre direction.
    Eigen::Vector3d e1 = centre.unitOrthogonal();
    Eigen::Vector3d e2 = centre.cross(e1);
    // Candidates: the centre, the raw PCA normal if it lies in the cone, then the grid.
    PeakScratch scratch;
    size_t best_score = PeakCount(sample, centre, tau, &scratch);
    Eigen::Vector3d best = centre;
    if (AngleBetween(raw, centre) <= options.search_angle()) {
      const size_t raw_score = PeakCount(sample, raw, tau, &scratch);
      if (raw_score > best_score) {
        best_score = raw_score;
        best = raw;
      }
    }
    // Coarse-to-fine grid in the tangent plane of the centre direction.
    const double limit = std::tan(std::min(options.search_angle(), 1.4));
    double a0 = 0, b0 = 0;
    double half = limit;
    for (const double step_deg : {2.0, 0.25, 0.05}) {
      const double step = std::tan(step_deg * 3.14159265358979323846 / 180.0);
      const int n = static_cast<int>(std::ceil(half / step));
      double best_a = a0, best_b = b0;
      size_t stage_best = 0;
      for (int i = -n; i <= n; ++i)
        for (int j = -n; j <= n; ++j) {
          const double a = a0 + i * step, b = b0 + j * step;
          if (a * a + b * b > limit * limit * 1.0001) continue;
          const Eigen::Vector3d cand = (centre + a * e1 + b * e2).normalized();
          const size_t score = PeakCount(sample, cand, tau, &scratch);
          if (score > stage_best) {
            stage_best = score;
            best_a = a;
            best_b = b;
          }
        }
      a0 = best_a;
      b0 = best_b;
      half = 1.5 * step;
      if (stage_best > best_score) {
        best_score = stage_best;
        best = (centre + a0 * e1 + b0 * e2).normalized();
      }
    }
    n_c = best.z() < 0 ? -best : best;
    result.search_tilt = AngleBetween(raw, n_c);
  }
  // Step 2: histogram of positions along n_c with bins of width tau (eq. 5), fullest bin (eq. 6).
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (const auto& p : points) {
    const double s = p.dot(n_c);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  const size_t bins = static_cast<size_t>(std::floor((hi - lo) / tau)) + 1;
  std::vector<size_t> w(bins, 0);
  for (const auto& p : points) {
    const size_t j = std::min(bins - 1, static_cast<size_t>((p.dot(n_c) - lo) / tau));
    ++w[j];
  }
  const size_t j_star = static_cast<size_t>(std::max_element(w.begin(), w.end()) - w.begin());
  const double d_star = lo + (static_cast<double>(j_star) + 0.5) * tau;  // bin centre [m]
  // Step 3: inliers within half a bin of d*.
  std::vector<Eigen::Vector3d> inliers;
  SelectInliers(points, n_c, d_star, 0.5 * tau, &inliers);
  // Step 4: refined plane by PCA of the inliers.
  Eigen::Vector3d n_f, c_f;
  if (inliers.size() < static_cast<size_t>(options.min_inliers()) ||
      !PcaNormal(inliers, &n_f, &c_f)) {
    result.message = "too few ground inliers (" + std::to_string(inliers.size()) + ")";
    return result;
  }
  double d_f = n_f.dot(c_f);
  // Robustness: re-select the inliers around the refined plane until it settles.
  for (int it = 0; it < options.refine_iterations(); ++it) {
    SelectInliers(points, n_f, d_f, 0.5 * tau, &inliers);
    Eigen::Vector3d n_new, c_new;
    if (inliers.size() < static_cast<size_t>(options.min_inliers()) ||
        !PcaNormal(inliers, &n_new, &c_new)) {
      break;
    }
    const double d_new = n_new.dot(c_new);
    const double change_angle = AngleBetween(n_new, n_f);
    const double change_offset = std::abs(d_new - d_f);
    n_f = n_new;
    d_f = d_new;
    result.iterations = it + 1;
    if (change_angle < 1e-6 && change_offset < 1e-6) break;
  }
  result.ok = true;
  result.plane.normal = n_f;
  result.plane.offset = d_f;
  result.inliers = inliers.size();
  return result;
}

}  // namespace octree
}  // namespace terrain
