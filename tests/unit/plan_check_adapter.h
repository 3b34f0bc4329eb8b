#pragma once
// The planner's plan (terrain::rrt::PlanStep) as the independent checker's plain structs. Kept
// apart from plan_checker.*, which must share no code with the planner.
#include <vector>

#include "plan_checker.h"
#include "terrain/rrt/state.h"

namespace plan_check {

inline Pose ToCheck(const terrain::robot::BodyPose& b) { return {b.x, b.y, b.z, b.roll, b.pitch, b.yaw}; }

inline std::vector<State> ToCheck(const std::vector<terrain::rrt::PlanStep>& steps) {
  std::vector<State> out;
  for (const auto& step : steps) {
    State s;
    s.body = ToCheck(step.state.body);
    s.feet = step.state.feet;
    s.support = step.state.support;
    for (const auto& phase : step.transition.phases) {
      Phase p;
      p.body_start = ToCheck(phase.body_start);
      p.body_end = ToCheck(phase.body_end);
      p.feet_start = phase.feet_start;
      p.support = phase.support;
      p.swing = phase.swing;
      s.phases.push_back(p);
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace plan_check
