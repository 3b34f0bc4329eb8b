#pragma once
// Independent checker of full-state motion plans (issue 9, "Must show"). It shares no code
// with the planner (terrain_rrt): it reads only the robot description / leg kinematics
// (terrain_robot) and the elevation grid, and takes the plan in its own plain structs (the
// tests copy the planner's output into them).
//
// What it checks, at every state and at sampled instants of every transition phase:
// - every standing foot and every swing waypoint reachable by IK within the joint limits;
// - at least 3 feet in support; the centre of mass projected inside the support polygon of
//   the standing feet with the description's stability margin;
// - every standing foot on the terrain surface: the foot position is the centre of the
//   spherical foot, so |z - foot_radius - h(cell under the foot)| <= 0.02 m;
// - body box and leg links at least min_clearance from the terrain, computed here from the
//   grid heights with each cell a flat-topped column (the 2.5-D model), by sampling the body
//   surface (4 mm) and the link axes (2 mm; capsules of collision.link_radius). Links: coxa,
//   femur, and the tibia except its last `foot_exclusion` (0.05 m) at the foot, which touches
//   the ground around the contact; a swinging foot sphere must be clear on the lifted part of
//   its swing (all but the first and last waypoint segments);
// - consecutive states within max_step [m] and max_yaw_step [rad]; phases continuous (body
//   and feet of one phase start where the previous one ended, the last ends at the state).
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/robot/robot.h"

namespace plan_check {

struct Pose {
  double x = 0, y = 0, z = 0, roll = 0, pitch = 0, yaw = 0;  // [m], [rad], R = Rz Ry Rx
};
using Feet = std::array<Eigen::Vector3d, 6>;

struct Phase {
  Pose body_start, body_end;
  Feet feet_start;
  std::array<bool, 6> support{};
  std::array<std::vector<Eigen::Vector3d>, 6> swing;
};

struct State {
  Pose body;
  Feet feet;
  std::array<bool, 6> support{};
  std::vector<Phase> phases;  // transition from the previous state (empty for the first)
};

struct Options {
  double foot_surface_tolerance = 0.02;  // [m]
  double foot_exclusion = 0.05;          // [m]
  double body_spacing = 0.004;           // [m]
  double link_spacing = 0.002;           // [m]
  int phase_samples = 4;                 // interior body poses checked per moving phase
  double tolerance = 1e-6;               // numeric slack on the limits [m] / [rad]
};

struct Report {
  bool ok = true;
  std::vector<std::string> errors;  // first few problems
  size_t checked_instants = 0;
  double min_clearance = 1e9;       // [m] over body and links
  double min_stability = 1e9;       // [m]
  std::string Summary() const;
};

Report CheckPlan(const terrain::robot::Robot& robot, const terrain::grid::ElevationGrid& grid,
                 const std::vector<State>& plan, const Options& options = Options());

}  // namespace plan_check
