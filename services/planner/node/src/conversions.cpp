#include "terrain/planner_node/conversions.h"

namespace terrain {
namespace planner_node {
namespace {

void Put(const robot::BodyPose& p, std::array<double, 6>& out) {
  out = {p.x, p.y, p.z, p.roll, p.pitch, p.yaw};
}
robot::BodyPose Get(const std::array<double, 6>& in) { return {in[0], in[1], in[2], in[3], in[4], in[5]}; }
msg::common::Vector3 Put(const Eigen::Vector3d& v) {
  msg::common::Vector3 out;
  out.x(v.x());
  out.y(v.y());
  out.z(v.z());
  return out;
}
Eigen::Vector3d Get(const msg::common::Vector3& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

bool FromMessage(const msg::plan::PlanRequest& request, const classes::Catalogue& catalogue,
                 planner::PlanQuery* query, std::string* error) {
  const std::string id = request.request_id().to_string();
  if (id.empty()) {
    *error = "empty request_id";
    return false;
  }
  query->id = id;
  query->start = {request.start().x(), request.start().y(), request.start().yaw()};
  query->goal = {request.goal().x(), request.goal().y(), request.goal().yaw()};
  query->geometric_only = request.options().geometric_only();
  query->full_plan = request.options().full_plan();
  query->time_limit_s = request.options().time_limit_s();
  query->weight_overrides.clear();
  for (const auto& w : request.class_weights()) {
    if (!catalogue.Contains(w.class_id())) {
      *error = "class weight for id " + std::to_string(w.class_id()) + ", not in the " + catalogue.name() + " catalogue";
      return false;
    }
    query->weight_overrides[w.class_id()] = w.weight();
  }
  return true;
}

msg::plan::PlanStatus ToWire(planner::PlanStatus status) {
  switch (status) {
    case planner::PlanStatus::kOk: return msg::plan::PLAN_OK;
    case planner::PlanStatus::kNoPath: return msg::plan::PLAN_NO_PATH;
    case planner::PlanStatus::kTimeout: return msg::plan::PLAN_TIMEOUT;
    case planner::PlanStatus::kCancelled: return msg::plan::PLAN_CANCELLED;
    case planner::PlanStatus::kInvalidRequest: return msg::plan::PLAN_INVALID_REQUEST;
  }
  return msg::plan::PLAN_INVALID_REQUEST;
}

planner::PlanStatus FromWire(msg::plan::PlanStatus status) {
  switch (status) {
    case msg::plan::PLAN_OK: return planner::PlanStatus::kOk;
    case msg::plan::PLAN_NO_PATH: return planner::PlanStatus::kNoPath;
    case msg::plan::PLAN_TIMEOUT: return planner::PlanStatus::kTimeout;
    case msg::plan::PLAN_CANCELLED: return planner::PlanStatus::kCancelled;
    default: return planner::PlanStatus::kInvalidRequest;
  }
}

void ToMessage(const planner::PlanReport& report, msg::plan::PlanResult* result) {
  result->request_id(report.id);
  result->status(ToWire(report.status));
  result->message(report.message);
  result->coarse_path().clear();
  for (const auto& p : report.path) {
    msg::common::Point2 point;
    point.x(p.x());
    point.y(p.y());
    result->coarse_path().push_back(point);
  }
  result->states().clear();
  result->transitions().clear();
  for (size_t i = 0; i < report.steps.size(); ++i) {
    const rrt::RobotState& s = report.steps[i].state;
    msg::plan::RobotState state;
    Put(s.body, state.body());
    for (size_t leg = 0; leg < 6; ++leg) {
      state.feet()[leg] = Put(s.feet[leg]);
      state.support()[leg] = s.support[leg];
    }
    result->states().push_back(state);
    if (i == 0) continue;
    msg::plan::Transition transition;
    for (const auto& phase : report.steps[i].transition.phases) {
      msg::plan::TransitionPhase ph;
      Put(phase.body_start, ph.body_start());
      Put(phase.body_end, ph.body_end());
      for (size_t leg = 0; leg < 6; ++leg) {
        ph.feet_start()[leg] = Put(phase.feet_start[leg]);
        ph.support()[leg] = phase.support[leg];
        if (phase.swing[leg].empty()) continue;
        msg::plan::LegSwing swing;
        swing.leg(static_cast<uint8_t>(leg));
        for (const auto& p : phase.swing[leg]) swing.points().push_back(Put(p));
        ph.swings().push_back(swing);
      }
      transition.phases().push_back(ph);
    }
    result->transitions().push_back(transition);
  }
  msg::plan::PlanStatistics& st = result->statistics();
  st.length_m(report.statistics.length_m);
  st.planning_time_s(report.planning_time_s);
  st.mean_spherical_variance(report.statistics.mean_spherical_variance);
  st.class_probability().clear();
  for (size_t c = 0; c < report.statistics.class_probability.size(); ++c) {
    msg::plan::ClassProbability cp;
    cp.class_id(static_cast<uint8_t>(c));
    cp.probability(report.statistics.class_probability[c]);
    st.class_probability().push_back(cp);
  }
  st.rrt_iterations(static_cast<uint32_t>(report.rrt.iterations));
  st.replans(static_cast<uint32_t>(report.rrt.replans));
}

planner::PlanReport FromMessage(const msg::plan::PlanResult& result, size_t class_count) {
  planner::PlanReport report;
  report.id = result.request_id().to_string();
  report.status = FromWire(result.status());
  report.message = result.message();
  for (const auto& p : result.coarse_path()) report.path.emplace_back(p.x(), p.y());
  report.full_plan = !result.states().empty();
  for (size_t i = 0; i < result.states().size(); ++i) {
    rrt::PlanStep step;
    const msg::plan::RobotState& s = result.states()[i];
    step.state.body = Get(s.body());
    for (size_t leg = 0; leg < 6; ++leg) {
      step.state.feet[leg] = Get(s.feet()[leg]);
      step.state.support[leg] = s.support()[leg];
    }
    if (i > 0 && i - 1 < result.transitions().size()) {
      for (const auto& ph : result.transitions()[i - 1].phases()) {
        rrt::Phase phase;
        phase.body_start = Get(ph.body_start());
        phase.body_end = Get(ph.body_end());
        for (size_t leg = 0; leg < 6; ++leg) {
          phase.support[leg] = ph.support()[leg];
          phase.feet_start[leg] = Get(ph.feet_start()[leg]);
        }
        for (const auto& swing : ph.swings()) {
          if (swing.leg() >= 6) continue;
          for (const auto& p : swing.points()) phase.swing[swing.leg()].push_back(Get(p));
        }
        step.transition.phases.push_back(phase);
      }
    }
    report.steps.push_back(step);
  }
  report.statistics.length_m = result.statistics().length_m();
  report.planning_time_s = result.statistics().planning_time_s();
  report.statistics.mean_spherical_variance = result.statistics().mean_spherical_variance();
  report.statistics.class_probability.assign(class_count, 0.0);
  for (const auto& cp : result.statistics().class_probability()) {
    if (cp.class_id() < class_count) report.statistics.class_probability[cp.class_id()] = cp.probability();
  }
  report.rrt.iterations = result.statistics().rrt_iterations();
  report.rrt.replans = static_cast<int>(result.statistics().replans());
  return report;
}

}  // namespace planner_node
}  // namespace terrain
