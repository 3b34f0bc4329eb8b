#pragma once
// The planner's plan (terrain::rrt::PlanStep) as the independent checker's plain structs. Kept
// apart from the checker (tests/plan_check), which must share no code with the planner.
#include <vector>

#include "terrain/plan_check/plan_checker.h"
#include "terrain/rrt/state.h"

namespace terrain {
namespace plan_check {

inline Pose ToCheck(const robot::BodyPose& b) { return {b.x, b.y, b.z, b.roll, b.pitch, b.yaw}; }

inline Plan ToCheck(const std::vector<rrt::PlanStep>& steps) {
  Plan out;
  for (const auto& step : steps) {
    State s;
    s.body = ToCheck(step.state.body);
    s.feet = step.state.feet;
    s.support = step.state.support;
    for (const auto& phase : step.transition.phases) {
      Phase p;
      p.body_start = ToCheck(phase.body_start);
      p.body_end = ToCheck(phase.body_end);
      p.support = phase.support;
      p.swing = phase.swing;
      s.phases.push_back(p);
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace plan_check
}  // namespace terrain
