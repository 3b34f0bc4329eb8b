#pragma once
// Transition-feasibility predictor of the A* (paper section 5, after [5]): a kernel-density
// estimate of P(feasible | transition features), trained on transitions over random terrain
// that the robot model checked.
//
// Training data: each sample is a synthetic piece of terrain — a slope along the direction of
// motion, a step between the two cells, and a bump under the body at the destination — with
// its features (step height, slope, height range under the body; the same quantities the cost
// map computes) and a label from the robot model: the transition is feasible when the robot can
// stand both straddling the step and at the destination, i.e. some body height within
// nominal ± body_height_range and pitch within ± roll_pitch_range puts every nominal foothold
// within reach of its leg's inverse kinematics (joint limits included) with the body's
// underside at least min_clearance and at most max_ground_clearance above the terrain, and the
// slope is at most max_slope.
// The KDE (Gaussian kernels, bandwidth a fraction of each feature's standard deviation) is
// tabulated on a regular grid over the feature box after training, so a query is a trilinear
// lookup.
#include <array>
#include <vector>

#include "services/planner/lib/planner_options.pb.h"
#include "terrain/planner/cost_map.h"
#include "terrain/robot/robot.h"

namespace terrain {
namespace planner {

// Height of synthetic terrain at (x, y) [m] for the training generator.
struct SyntheticTransition {
  double step = 0;        // [m] height of the step at x = 0 (x > 0 is higher)
  double slope = 0;       // [rad] along x
  double bump = 0;        // [m] bump height under the destination body centre
  double bump_x = 0.09;   // [m] destination body centre
  double HeightAt(double x, double y) const;
};

// The robot model's verdict on a stance with the body centred at (x, y), heading along +x.
bool StanceFeasible(const robot::Robot& robot, const SyntheticTransition& terrain, double x, double y);
// Label of a training transition (stance across the step and at the destination, slope limit).
bool TransitionFeasible(const robot::Robot& robot, const SyntheticTransition& terrain);

class FeasibilityPredictor {
 public:
  // Trains on options.training_samples() seeded random transitions.
  static FeasibilityPredictor Train(const robot::Robot& robot, const FeasibilityOptions& options);

  // P(feasible) in [0, 1].
  double Probability(const TransitionFeatures& features) const;
  bool Feasible(const TransitionFeatures& features) const { return Probability(features) >= threshold_; }

  size_t positives() const { return positives_; }
  size_t negatives() const { return negatives_; }
  // Accuracy of the tabulated predictor on a fresh seeded validation set.
  double validation_accuracy() const { return validation_accuracy_; }

 private:
  static constexpr int kBins = 24;
  static constexpr std::array<double, 3> kMax = {0.40, 1.0, 0.50};  // step [m], slope [rad], range [m]
  double threshold_ = 0.5;
  size_t positives_ = 0, negatives_ = 0;
  double validation_accuracy_ = 0;
  std::vector<float> table_;  // kBins^3, P(feasible)
};

}  // namespace planner
}  // namespace terrain
