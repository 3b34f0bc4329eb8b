#include "terrain/plan_check/plan_json.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace terrain {
namespace plan_check {
namespace {

using nlohmann::json;

[[noreturn]] void Bad(const std::string& where, const std::string& what) {
  throw std::invalid_argument("plan JSON: " + where + ": " + what);
}

const json& Get(const json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) Bad(where, std::string("missing '") + key + "'");
  return j.at(key);
}

double Number(const json& j, const std::string& where) {
  if (!j.is_number()) Bad(where, "expected a number");
  return j.get<double>();
}

Eigen::Vector3d Vec3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) Bad(where, "expected [x, y, z]");
  return {Number(j[0], where + "[0]"), Number(j[1], where + "[1]"), Number(j[2], where + "[2]")};
}

Pose ParsePose(const json& j, const std::string& where) {
  Pose p;
  p.x = Number(Get(j, "x", where), where + ".x");
  p.y = Number(Get(j, "y", where), where + ".y");
  p.z = Number(Get(j, "z", where), where + ".z");
  p.roll = Number(Get(j, "roll", where), where + ".roll");
  p.pitch = Number(Get(j, "pitch", where), where + ".pitch");
  p.yaw = Number(Get(j, "yaw", where), where + ".yaw");
  return p;
}

Support ParseSupport(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != kLegs) Bad(where, "expected six booleans");
  Support s{};
  for (size_t i = 0; i < kLegs; ++i) {
    if (!j[i].is_boolean()) Bad(where, "expected six booleans");
    s[i] = j[i].get<bool>();
  }
  return s;
}

}  // namespace

PlanFile ParsePlanJson(const std::string& text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const std::exception& e) {
    Bad("text", std::string("not JSON (") + e.what() + ")");
  }
  if (!j.is_object()) Bad("top level", "expected an object");
  PlanFile f;
  const json& status = Get(j, "status", "top level");
  if (!status.is_string()) Bad("status", "expected a string");
  f.status = status.get<std::string>();
  if (j.contains("message") && j["message"].is_string()) f.message = j["message"].get<std::string>();
  if (j.contains("method") && j["method"].is_string()) f.method = j["method"].get<std::string>();
  f.start = Vec3(Get(j, "start", "top level"), "start");
  f.goal = Vec3(Get(j, "goal", "top level"), "goal");
  if (j.contains("length_m")) f.length_m = Number(j["length_m"], "length_m");
  if (!j.contains("states")) return f;
  const json& states = j["states"];
  if (!states.is_array()) Bad("states", "expected an array");
  for (size_t i = 0; i < states.size(); ++i) {
    const std::string where = "states[" + std::to_string(i) + "]";
    State s;
    s.body = ParsePose(Get(states[i], "body", where), where + ".body");
    const json& feet = Get(states[i], "feet", where);
    if (!feet.is_array() || feet.size() != kLegs) Bad(where + ".feet", "expected six [x, y, z]");
    for (size_t k = 0; k < kLegs; ++k) s.feet[k] = Vec3(feet[k], where + ".feet[" + std::to_string(k) + "]");
    s.support = ParseSupport(Get(states[i], "support", where), where + ".support");
    f.plan.push_back(std::move(s));
  }
  const json empty = json::array();
  const json& transitions = j.contains("transitions") ? j["transitions"] : empty;
  if (!transitions.is_array()) Bad("transitions", "expected an array");
  for (size_t t = 0; t < transitions.size(); ++t) {
    const std::string where = "transitions[" + std::to_string(t) + "]";
    const json& tr = transitions[t];
    const double from = Number(Get(tr, "from", where), where + ".from");
    const double to = Number(Get(tr, "to", where), where + ".to");
    if (!(to >= 1 && to < static_cast<double>(f.plan.size()) && from == to - 1 && to == std::floor(to))) {
      Bad(where, "must link a state i-1 to the state i of the plan");
    }
    State& target = f.plan[static_cast<size_t>(to)];
    if (!target.phases.empty()) Bad(where, "a second transition into state " + std::to_string(static_cast<int>(to)));
    const json& phases = Get(tr, "phases", where);
    if (!phases.is_array()) Bad(where + ".phases", "expected an array");
    for (size_t p = 0; p < phases.size(); ++p) {
      const std::string pw = where + ".phases[" + std::to_string(p) + "]";
      Phase ph;
      ph.support = ParseSupport(Get(phases[p], "support", pw), pw + ".support");
      ph.body_start = ParsePose(Get(phases[p], "body_start", pw), pw + ".body_start");
      ph.body_end = ParsePose(Get(phases[p], "body_end", pw), pw + ".body_end");
      const json& swings = Get(phases[p], "swings", pw);
      if (!swings.is_array()) Bad(pw + ".swings", "expected an array");
      for (size_t k = 0; k < swings.size(); ++k) {
        const std::string sw = pw + ".swings[" + std::to_string(k) + "]";
        const double leg = Number(Get(swings[k], "leg", sw), sw + ".leg");
        if (!(leg >= 0 && leg < kLegs && leg == std::floor(leg))) Bad(sw + ".leg", "expected a leg index 0..5");
        auto& points = ph.swing[static_cast<size_t>(leg)];
        if (!points.empty()) Bad(sw, "a second swing of leg " + std::to_string(static_cast<int>(leg)));
        const json& pts = Get(swings[k], "points", sw);
        if (!pts.is_array()) Bad(sw + ".points", "expected an array");
        for (size_t q = 0; q < pts.size(); ++q) points.push_back(Vec3(pts[q], sw + ".points[" + std::to_string(q) + "]"));
      }
      target.phases.push_back(std::move(ph));
    }
  }
  return f;
}

PlanFile ReadPlanJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot read " + path);
  std::stringstream text;
  text << in.rdbuf();
  try {
    return ParsePlanJson(text.str());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

Report CheckPlanFile(const robot::RobotDescription& description, const HeightField& terrain, const PlanFile& file,
                     Options options) {
  const bool ok = file.status == "ok";
  Report report;
  if (!file.plan.empty()) {
    // A failed plan's states (what was planned before the failure) are checked too, but not
    // against the goal.
    options.start = file.start;
    if (ok) options.goal = file.goal;
    report = CheckPlan(description, terrain, file.plan, options);
  }
  if (!ok || file.plan.empty()) {
    report.Add(Reason::kPlanStatus, -1, -1,
               "plan status '" + file.status + "'" + (file.message.empty() ? "" : " (" + file.message + ")") +
                   (file.plan.empty() ? ", no states to check" : ""),
               options.max_findings);
  }
  if (ok && !file.plan.empty()) {
    double length = 0;
    for (size_t i = 1; i < file.plan.size(); ++i) {
      length += std::hypot(file.plan[i].body.x - file.plan[i - 1].body.x, file.plan[i].body.y - file.plan[i - 1].body.y);
    }
    if (!(std::abs(length - file.length_m) <= 1e-3)) {
      std::ostringstream s;
      s << "length_m " << file.length_m << " m, the states' body path is " << length << " m";
      report.Add(Reason::kReportMismatch, -1, -1, s.str(), options.max_findings);
    }
  }
  return report;
}

std::string ReportToJson(const Report& report, size_t states) {
  json j;
  j["ok"] = report.ok();
  json reasons = json::object();
  for (Reason r : report.Reasons()) reasons[ReasonName(r)] = report.counts[static_cast<size_t>(r)];
  j["reasons"] = reasons;
  json findings = json::array();
  for (const Finding& f : report.findings) {
    findings.push_back({{"reason", ReasonName(f.reason)}, {"state", f.state}, {"phase", f.phase}, {"message", f.message}});
  }
  j["findings"] = findings;
  j["states"] = states;
  j["checked_instants"] = report.checked_instants;
  j["min_clearance_m"] = report.min_clearance;
  j["min_stability_margin_m"] = report.min_stability;
  j["max_ground_clearance_m"] = report.max_ground_clearance;
  j["max_step_height_m"] = report.max_step_height;
  return j.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

}  // namespace plan_check
}  // namespace terrain
