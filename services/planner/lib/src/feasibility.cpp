#include "terrain/planner/feasibility.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace terrain {
namespace planner {

constexpr std::array<double, 3> FeasibilityPredictor::kMax;

double SyntheticTransition::HeightAt(double x, double y) const {
  double z = std::tan(slope) * x + (x > 0 ? step : 0.0);
  // A flat-topped bump of 0.12 m x 0.12 m under the destination body centre.
  if (std::abs(x - bump_x) <= 0.06 && std::abs(y) <= 0.06) z += bump;
  return z;
}

bool StanceFeasible(const robot::Robot& robot, const SyntheticTransition& terrain, double x, double y) {
  const auto& d = robot.description();
  const auto& limits = d.limits();
  const double ground = terrain.HeightAt(x, y);
  const double half_length = d.body().length() / 2, half_width = d.body().width() / 2;
  for (int ih = -3; ih <= 3; ++ih) {
    const double body_z = ground + limits.nominal_body_height() + ih * limits.body_height_range() / 3.0;
    for (int ip = -3; ip <= 3; ++ip) {
      robot::BodyPose pose;
      pose.x = x;
      pose.y = y;
      pose.z = body_z;
      pose.pitch = ip * limits.roll_pitch_range() / 3.0;
      const Eigen::Isometry3d body_to_map = pose.ToIsometry();
      // Underside of the body clear of the terrain, and not higher above it than
      // max_ground_clearance (the smallest gap is the ground clearance).
      bool clear = true;
      double ground_clearance = std::numeric_limits<double>::infinity();
      for (int i = 0; i <= 4 && clear; ++i) {
        for (int j = 0; j <= 4 && clear; ++j) {
          const Eigen::Vector3d p = body_to_map * Eigen::Vector3d(-half_length + i * half_length / 2,
                                                                  -half_width + j * half_width / 2,
                                                                  -d.body().height() / 2);
          const double gap = p.z() - terrain.HeightAt(p.x(), p.y());
          ground_clearance = std::min(ground_clearance, gap);
          if (gap < limits.min_clearance()) clear = false;
        }
      }
      if (!clear || ground_clearance > limits.max_ground_clearance()) continue;
      bool reachable = true;
      const Eigen::Isometry3d map_to_body = body_to_map.inverse();
      for (int leg = 0; leg < robot::kLegCount && reachable; ++leg) {
        const Eigen::Vector3d nominal = body_to_map * robot.NominalFoot(leg);
        const Eigen::Vector3d foot(nominal.x(), nominal.y(),
                                   terrain.HeightAt(nominal.x(), nominal.y()) + d.foot_radius());
        reachable = robot.leg(leg).Inverse(map_to_body * foot).status == robot::IkStatus::kOk;
      }
      if (reachable) return true;
    }
  }
  return false;
}

bool TransitionFeasible(const robot::Robot& robot, const SyntheticTransition& terrain) {
  if (terrain.slope > robot.description().limits().max_slope()) return false;
  return StanceFeasible(robot, terrain, 0.0, 0.0) && StanceFeasible(robot, terrain, terrain.bump_x, 0.0);
}

namespace {

struct Sample {
  std::array<double, 3> f;
  bool feasible;
};

std::vector<Sample> MakeSamples(const robot::Robot& robot, size_t count, uint64_t seed,
                                const std::array<double, 3>& max) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Sample> samples;
  samples.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    SyntheticTransition t;
    // Half the samples concentrate on small values, where the boundary is.
    const double shrink = (i % 2 == 0) ? 1.0 : 0.5;
    t.step = u(rng) * max[0] * shrink;
    t.slope = u(rng) * max[1] * shrink;
    t.bump = u(rng) * max[2] * shrink;
    Sample s;
    // The features the cost map would see: step, slope, body height range (the bump on the
    // slope within a 3-cell window).
    s.f = {t.step, t.slope, t.bump + std::tan(t.slope) * 0.18};
    s.feasible = TransitionFeasible(robot, t);
    samples.push_back(s);
  }
  return samples;
}

}  // namespace

FeasibilityPredictor FeasibilityPredictor::Train(const robot::Robot& robot, const FeasibilityOptions& options) {
  FeasibilityPredictor p;
  p.threshold_ = options.threshold();
  const auto samples = MakeSamples(robot, static_cast<size_t>(options.training_samples()), options.seed(), kMax);
  std::array<double, 3> mean{}, sd{};
  for (const auto& s : samples) {
    for (int k = 0; k < 3; ++k) mean[k] += s.f[k];
    (s.feasible ? p.positives_ : p.negatives_)++;
  }
  for (int k = 0; k < 3; ++k) mean[k] /= samples.size();
  for (const auto& s : samples) for (int k = 0; k < 3; ++k) sd[k] += (s.f[k] - mean[k]) * (s.f[k] - mean[k]);
  std::array<double, 3> h{};
  for (int k = 0; k < 3; ++k) h[k] = std::max(1e-6, options.bandwidth() * std::sqrt(sd[k] / samples.size()));
  // Tabulate the KDE: P = sum_pos K / (sum_pos K + sum_neg K).
  p.table_.assign(static_cast<size_t>(kBins) * kBins * kBins, 0.f);
  for (int i = 0; i < kBins; ++i) {
    for (int j = 0; j < kBins; ++j) {
      for (int k = 0; k < kBins; ++k) {
        const std::array<double, 3> x = {kMax[0] * i / (kBins - 1), kMax[1] * j / (kBins - 1),
                                         kMax[2] * k / (kBins - 1)};
        // Where the training data says nothing, the prior (infeasible) wins.
        double pos = 0.0, neg = 1e-6;
        for (const auto& s : samples) {
          double e = 0;
          for (int m = 0; m < 3; ++m) {
            const double z = (x[m] - s.f[m]) / h[m];
            e += z * z;
          }
          if (e > 30) continue;
          const double w = std::exp(-0.5 * e);
          (s.feasible ? pos : neg) += w;
        }
        p.table_[(static_cast<size_t>(i) * kBins + j) * kBins + k] = static_cast<float>(pos / (pos + neg));
      }
    }
  }
  const auto validation = MakeSamples(robot, 1000, options.seed() + 1, kMax);
  size_t correct = 0;
  for (const auto& s : validation) {
    if (p.Feasible(TransitionFeatures{s.f[0], s.f[1], s.f[2]}) == s.feasible) ++correct;
  }
  p.validation_accuracy_ = static_cast<double>(correct) / validation.size();
  return p;
}

double FeasibilityPredictor::Probability(const TransitionFeatures& features) const {
  const std::array<double, 3> f = {features.step, features.slope, features.body_range};
  std::array<int, 3> i0{};
  std::array<double, 3> t{};
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(f[k])) return 0.0;
    // Beyond the trained box the last bin's verdict holds (it is infeasible there).
    const double g = std::clamp(f[k] / kMax[k], 0.0, 1.0) * (kBins - 1);
    i0[k] = std::min(static_cast<int>(g), kBins - 2);
    t[k] = g - i0[k];
  }
  double value = 0;
  for (int c = 0; c < 8; ++c) {
    double w = 1;
    std::array<int, 3> idx{};
    for (int k = 0; k < 3; ++k) {
      const int bit = (c >> k) & 1;
      idx[k] = i0[k] + bit;
      w *= bit ? t[k] : 1 - t[k];
    }
    value += w * table_[(static_cast<size_t>(idx[0]) * kBins + idx[1]) * kBins + idx[2]];
  }
  return value;
}

}  // namespace planner
}  // namespace terrain
