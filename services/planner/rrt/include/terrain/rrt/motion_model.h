#pragma once
// The legged EXTEND of the lower tier (paper section 5, ref. [5]): foothold selection on the
// fine grid, posture optimisation (body height, roll, pitch) for kinematic margin under static
// stability, clearance checks (FCL distance against the local terrain mesh, after cheap
// height-based pre-checks) and leg swings lifted over the terrain profile.
//
// Transition from state A to state B with gait groups g_0 .. g_{n-1} (tripod: 2, wave: 6):
// body pose P_k = interpolation of A.body and B.body at t_k = k / (n - 1) (t_0 = 0 for n = 1);
// phase "swing g_k" at P_k (legs of g_k lift, the others stand), then "shift" P_k -> P_{k+1}
// with all six feet down, ... Legs whose foothold does not change do not swing. Valid only if
// at every phase the standing feet hold the centre of mass at least stability_margin inside
// their support polygon, every foot (standing or on a swing waypoint) is reachable by IK within
// the joint limits, body and links keep min_clearance from the terrain, and the body's ground
// clearance (robot_description.proto, Limits.max_ground_clearance) is at most
// max_ground_clearance - collision.ground_clearance_margin; the posture optimisation keeps the
// body that low.
#include <array>
#include <optional>
#include <string>

#include "services/planner/rrt/rrt_options.pb.h"
#include "terrain/robot/robot.h"
#include "terrain/rrt/state.h"
#include "terrain/rrt/terrain_model.h"

namespace terrain {
namespace rrt {

// Why a stance or transition was rejected (statistics and test messages).
enum class Reject {
  kNone = 0,
  kFoothold,     // no valid foothold candidate (unknown, rough, steep, step too high)
  kKinematics,   // a foot out of reach / joint limits, or below the kinematic margin
  kStability,    // CoM not inside the support polygon with the margin
  kBodyCollision,
  kLegCollision,
  kSwing,        // a swing waypoint unreachable or in collision
  kOutside,      // pose outside the terrain window
  kGroundClearance,  // body higher above the terrain under it than max_ground_clearance
  kCount
};
const char* RejectName(Reject reason);

// Target of an EXTEND: x, y [m], yaw [rad].
struct Pose2 {
  double x = 0, y = 0, yaw = 0;
};

class MotionModel {
 public:
  // Throws std::invalid_argument for inconsistent options.
  MotionModel(const robot::Robot& robot, const RrtOptions& options);

  const robot::Robot& robot() const { return robot_; }
  const RrtOptions& options() const { return options_; }
  double max_step() const { return max_step_; }          // [m]
  double max_yaw_step() const { return max_yaw_step_; }  // [rad]

  // Full stance at (x, y, yaw): footholds, optimised posture, stability and clearance.
  // `previous`: the neighbouring state the transition connects to (footholds within the step
  // height of it; its feet that stand while the body is at the new pose count in the posture
  // objective); `forward`: true if the robot walks previous -> new, false for new -> previous.
  std::optional<RobotState> Stance(const TerrainModel& terrain, const Pose2& pose,
                                   const RobotState* previous, bool forward,
                                   Reject* reason = nullptr) const;

  // Transition from `from` to `to` (both full states); nullopt if invalid.
  std::optional<Transition> MakeTransition(const TerrainModel& terrain, const RobotState& from,
                                           const RobotState& to, Reject* reason = nullptr) const;

  // One EXTEND step from `near` toward `target` (at most max_step / max_yaw_step). With
  // forward = true the robot walks near -> new (start tree); otherwise new -> near (goal tree).
  // `reached` tells whether the new pose is the target itself.
  struct Extension {
    RobotState state;
    Transition transition;  // from near to state (forward) or from state to near (backward)
    bool reached = false;
  };
  std::optional<Extension> Extend(const TerrainModel& terrain, const RobotState& near,
                                  const Pose2& target, bool forward,
                                  Reject* reason = nullptr) const;

  // Checks of a single configuration (used by Stance and MakeTransition).
  bool Reachable(const robot::BodyPose& body, const Eigen::Vector3d& foot_map, int leg) const;
  double StabilityMargin(const robot::BodyPose& body, const Feet& feet, const Support& support) const;
  bool BodyClear(const TerrainModel& terrain, const robot::BodyPose& body) const;
  // Ground clearance of the body at `body` [m]: the smallest height of the underside above the
  // cell below it, sampled once per cell; +inf when no known cell lies below.
  double GroundClearance(const TerrainModel& terrain, const robot::BodyPose& body) const;
  // Largest ground clearance a stance may have [m] (max_ground_clearance - margin).
  double max_ground_clearance() const { return max_ground_clearance_; }
  bool LegClear(const TerrainModel& terrain, const Eigen::Isometry3d& body, int leg,
                const Eigen::Vector3d& foot_map, bool check_foot_sphere) const;

  Gait GaitFor(const TerrainModel& terrain, const RobotState& from, const RobotState& to) const;
  // Every foot reachable, CoM inside the support polygon of the `support` feet with the
  // stability margin, body and standing legs clear of the terrain.
  bool CheckStance(const TerrainModel& terrain, const robot::BodyPose& body, const Feet& feet,
                   const Support& support, Reject* reason = nullptr) const;
  // Largest horizontal distance of a foothold candidate from the body centre [m].
  double Reach() const;

  // Reject counters since construction (not thread-safe; one model per planning thread).
  const std::array<uint64_t, static_cast<size_t>(Reject::kCount)>& rejects() const { return rejects_; }

 private:
  bool SelectFoothold(const TerrainModel& terrain, int leg, const Eigen::Vector2d& nominal,
                      const Eigen::Vector3d* previous, Eigen::Vector3d* foot) const;
  // Returns the min kinematic margin over `feet` (and `context` feet where used[i]) [m].
  double PostureObjective(const robot::BodyPose& body, const Feet& feet, const Feet* context,
                          const std::array<bool, robot::kLegCount>& context_used,
                          const TerrainModel& terrain) const;
  bool SegmentClear(const TerrainModel& terrain, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                    double radius) const;
  std::vector<Eigen::Vector3d> SwingWaypoints(const TerrainModel& terrain, const Eigen::Vector3d& p0,
                                              const Eigen::Vector3d& p1) const;
  void Count(Reject reason, Reject* out) const;

  const robot::Robot& robot_;
  RrtOptions options_;
  double max_step_;       // [m]
  double max_yaw_step_;   // [rad]
  double foot_radius_;    // [m]
  double clearance_;      // min_clearance + mesh_margin [m]
  double link_radius_;    // [m]
  Eigen::Vector3d body_size_;  // [m]
  double max_ground_clearance_;  // [m] limit - margin
  mutable std::array<uint64_t, static_cast<size_t>(Reject::kCount)> rejects_{};
};

// Linear interpolation of every pose component (yaw along the shorter arc).
robot::BodyPose Interpolate(const robot::BodyPose& a, const robot::BodyPose& b, double t);
double WrapAngle(double a);

}  // namespace rrt
}  // namespace terrain
