#pragma once
// The full robot state of the lower planning tier (24-D: body pose + six footholds, plus
// which legs are in support) and the transition that leads to it (paper section 5: "the new
// node contains information about the full state of the robot ... and transition path for
// body and legs from the current node to the neighbouring node").
//
// Conventions (the plan checker in tests/plan_check/ re-implements them on its own):
// - Legs 0..5 = LF, LM, LR, RF, RM, RR (DESIGN.md).
// - A foot position is the centre of the spherical foot (radius = foot_radius of the robot
//   description) in the map frame [m]; a supporting foot rests on the terrain, so its z is
//   the local terrain height + foot_radius (within the roughness of the foot disc).
// - Body pose: centre of the body box, R = Rz(yaw) Ry(pitch) Rx(roll) (terrain::robot).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "terrain/robot/robot.h"

namespace terrain {
namespace rrt {

using Feet = std::array<Eigen::Vector3d, robot::kLegCount>;  // foot sphere centres [m]
using Support = std::array<bool, robot::kLegCount>;

struct RobotState {
  robot::BodyPose body;  // [m], [rad]
  Feet feet;             // map frame [m]
  Support support{{true, true, true, true, true, true}};
};

// One phase of a transition. During a phase the body moves linearly (every pose component
// interpolated) from body_start to body_end; the legs with support[i] stay at feet_start[i];
// the others follow their swing waypoints (polyline, first = feet_start[i], last = the new
// foothold). Swing phases keep the body still; body-shift phases have every leg in support.
struct Phase {
  robot::BodyPose body_start;
  robot::BodyPose body_end;
  Feet feet_start;
  Support support{{true, true, true, true, true, true}};
  std::array<std::vector<Eigen::Vector3d>, robot::kLegCount> swing;  // [m]
};

// Motion from the previous state to this one: phases in execution order. Empty for the first
// state of a plan.
struct Transition {
  std::vector<Phase> phases;
};

struct PlanStep {
  RobotState state;
  Transition transition;  // from the previous step's state to `state`
};

enum class PlanStatus {
  kOk = 0,
  kNoPath,        // the search space is exhausted / no stable collision-free way was found
  kTimeout,       // the time limit ran out first
  kCancelled,     // the cancel flag was raised
  kInvalidStart,  // no stable, collision-free, reachable stance at the start
  kInvalidGoal,   // no stable, collision-free, reachable stance at the goal
};
const char* PlanStatusName(PlanStatus status);

// Gait groups: legs that swing together, in swing order.
enum class Gait { kTripod, kWave };
const char* GaitName(Gait gait);
// Tripod: {LF, LR, RM} = {0, 2, 4} then {LM, RF, RR} = {1, 3, 5}. Wave: one leg at a time,
// rear to front on each side: RR, RM, RF, LR, LM, LF.
std::vector<std::vector<int>> GaitGroups(Gait gait);

}  // namespace rrt
}  // namespace terrain
