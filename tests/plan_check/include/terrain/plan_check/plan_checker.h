#pragma once
// Independent checker of full-state motion plans. It shares no code with the
// planner (terrain_rrt, terrain_planner) nor with terrain_robot's kinematics: it reads the
// robot description proto (its numbers only), has its own leg kinematics (leg_ik.h), its own
// terrain model (the grid's cells as flat-topped columns, the 2.5-D model) and takes the plan
// in its own plain structs (plan_json.h reads the JSON plan of `terrain plan`; the tests copy
// the planner's output into them).
//
// What it checks, at every state and at sampled instants of every transition phase (each
// failure is a Finding with a Reason code):
// - kOutOfReach / kJointLimit: every standing foot and every swing sample reachable by the
//   checker's IK, knee up, within the joint limits;
// - kTooFewFeet, kUnstable: at least 3 feet in support and the centre of mass (body frame
//   point of the description) projected at least stability_margin inside the convex hull of
//   the standing feet;
// - kFootOnUnknown, kFootInAir, kFootInTerrain: a standing foot (the centre of the spherical
//   foot) on a known cell, with the sphere's distance from the terrain columns within
//   [-penetration_tolerance, air_tolerance];
// - kBodyCollision, kLegCollision: body box and leg links (coxa, femur, tibia except its last
//   foot_exclusion at the foot; capsules of collision.link_radius) at least min_clearance from
//   the terrain, by sampling the body's bottom and side faces (body_spacing) and the link axes
//   (link_spacing);
// - kSwingCollision: the swinging foot sphere at least min_clearance from the terrain at every
//   swing sample farther than swing_contact_radius horizontally from the swing's lift-off and
//   touch-down points (near them the foot is meant to be at the ground), and the leg links of
//   a swinging leg clear as above;
// - kStepTooHigh: every swing's touch-down z within max_step_height of its lift-off z;
// - kGroundClearance: the body's ground clearance (robot_description.proto, Limits.
//   max_ground_clearance: min over the body's underside of its height above the cell below,
//   unknown cells skipped) at most max_ground_clearance;
// - kTeleport: consecutive states within max_step [m] and max_yaw_step [rad], a transition for
//   every state after the first that starts where the previous state is (body pose and feet)
//   and ends at the state, its phases continuous (each starts with the body where the previous
//   ended; feet move only along swings). A transition's instants are checked with its own
//   feet (derived backward from the state it leads to: before a swing the leg stands where the
//   swing starts), so a broken junction is reported there, as a teleport, not as the bad
//   instants a mix of the two ends would make;
// - kStartMismatch / kGoalNotReached (when Options.start / goal are given): first state at
//   the start, last state at the goal, within the tolerances;
// - kMalformed: non-finite numbers, a standing leg with a swing, a swing of fewer than two
//   points, an empty plan.
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/robot/robot_description.pb.h"

namespace terrain {
namespace grid {
class ElevationGrid;
}
namespace raster {
struct RasterGrid;
}

namespace plan_check {

constexpr int kLegs = 6;  // legs 0..5: LF, LM, LR, RF, RM, RR (DESIGN.md)

struct Pose {
  double x = 0, y = 0, z = 0, roll = 0, pitch = 0, yaw = 0;  // [m], [rad], R = Rz Ry Rx
};
using Feet = std::array<Eigen::Vector3d, kLegs>;  // foot sphere centres, map frame [m]
using Support = std::array<bool, kLegs>;

// One phase of a transition: the body moves linearly (every pose component interpolated,
// yaw along the shorter arc) from body_start to body_end; legs with support[i] stand, the
// others follow swing[i] (polyline [m], first point = the foot before, last = the new foot).
struct Phase {
  Pose body_start, body_end;
  Support support{};
  std::array<std::vector<Eigen::Vector3d>, kLegs> swing;
};

struct State {
  Pose body;
  Feet feet;
  Support support{};
  std::vector<Phase> phases;  // transition from the previous state (empty for the first)
};
using Plan = std::vector<State>;

enum class Reason {
  kMalformed = 0,
  kFootOnUnknown,
  kFootInAir,
  kFootInTerrain,
  kTooFewFeet,
  kUnstable,
  kOutOfReach,
  kJointLimit,
  kBodyCollision,
  kLegCollision,
  kSwingCollision,
  kStepTooHigh,
  kGroundClearance,
  kTeleport,
  kStartMismatch,
  kGoalNotReached,
  kPlanStatus,       // plan_json.h: the plan's status is not "ok" / it has no states
  kReportMismatch,   // plan_json.h: length_m does not match the states
  kCount
};
// "malformed", "foot_on_unknown", "foot_in_air", ... (the --json report's keys).
const char* ReasonName(Reason reason);

struct Finding {
  Reason reason = Reason::kMalformed;
  int state = -1;  // state index (-1: the plan as a whole)
  int phase = -1;  // phase of the transition into `state` (-1: the state itself)
  std::string message;
};

struct Report {
  std::vector<Finding> findings;  // the first Options::max_findings
  std::array<size_t, static_cast<size_t>(Reason::kCount)> counts{};  // all findings
  size_t checked_instants = 0;
  double min_clearance = 1e9;         // [m] over body and links
  double min_stability = 1e9;         // [m] CoM margin inside the support polygon
  double max_ground_clearance = 0;    // [m] body underside above the terrain
  double max_step_height = 0;         // [m] largest |dz| of a swing

  bool ok() const;
  bool Has(Reason reason) const { return counts[static_cast<size_t>(reason)] > 0; }
  // Reasons with at least one finding, in enum order.
  std::vector<Reason> Reasons() const;
  void Add(Reason reason, int state, int phase, std::string message, size_t max_findings = 50);
  std::string Summary() const;
};

struct Options {
  double air_tolerance = 0.01;          // [m] standing foot sphere above the terrain at most
  double penetration_tolerance = 0.01;  // [m] standing foot sphere inside the terrain at most
  double foot_exclusion = 0.05;         // [m] tibia length at the foot not checked for clearance
  double swing_contact_radius = 0.02;   // [m] see kSwingCollision
  double body_spacing = 0.004;          // [m] samples on the body faces
  double link_spacing = 0.002;          // [m] samples along a link
  double swing_spacing = 0.005;         // [m] samples along a swing polyline
  int phase_samples = 4;                // interior body poses checked per moving phase
  double tolerance = 1e-6;              // numeric slack on the limits [m] / [rad]
  size_t max_findings = 50;
  // Expected start and goal (x [m], y [m], yaw [rad]); unchecked when absent.
  std::optional<Eigen::Vector3d> start, goal;
  double position_tolerance = 0.05;     // [m]
  double yaw_tolerance = 0.2;           // [rad]
};

// The terrain as the checker sees it: cell (col, row) covers [origin_x + col r, + r) x
// [origin_y + row r, + r) with height heights[row * size_x + col] [m] (NaN = unknown, no
// geometry).
struct HeightField {
  double origin_x = 0, origin_y = 0, resolution = 0.015;  // [m]
  int size_x = 0, size_y = 0;
  std::vector<float> heights;

  // The fine cells of `grid` intersecting [min_x, max_x) x [min_y, max_y) [m].
  static HeightField FromGrid(const grid::ElevationGrid& grid, double min_x, double min_y,
                              double max_x, double max_y);
  // A raster exchange folder's heights (row 0 = largest y there; flipped here).
  static HeightField FromRaster(const raster::RasterGrid& raster);
  float At(int col, int row) const {
    if (col < 0 || row < 0 || col >= size_x || row >= size_y) return kUnknown;
    return heights[static_cast<size_t>(row) * static_cast<size_t>(size_x) + static_cast<size_t>(col)];
  }
  int Col(double x) const;
  int Row(double y) const;
  static constexpr float kUnknown = std::numeric_limits<float>::quiet_NaN();
};

// Checks `plan` for the robot `description` on `terrain`. Throws std::invalid_argument for a
// description the checker cannot use (not six legs, bad limits).
Report CheckPlan(const robot::RobotDescription& description, const HeightField& terrain,
                 const Plan& plan, const Options& options = Options());
// Same, on the grid's cells around the plan (its bounding box + 1 m).
Report CheckPlan(const robot::RobotDescription& description, const grid::ElevationGrid& grid,
                 const Plan& plan, const Options& options = Options());

// The body's ground clearance at `pose` [m] (definition: robot_description.proto,
// Limits.max_ground_clearance), sampled every `spacing` [m] over the underside; +inf when no
// known cell lies under the body.
double GroundClearance(const robot::RobotDescription& description, const HeightField& terrain,
                       const Pose& pose, double spacing = 0.004);

}  // namespace plan_check
}  // namespace terrain
