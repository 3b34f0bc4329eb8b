#pragma once
// The JSON plan of `terrain plan` / `terrain request` (services/planner/README.md, "The JSON
// plan") as the checker's structs, and the checks that need the JSON's own fields: the status,
// the start and goal it was asked for, and length_m against the states.
#include <string>

#include <Eigen/Core>

#include "terrain/plan_check/plan_checker.h"

namespace terrain {
namespace plan_check {

struct PlanFile {
  std::string status;   // "ok", "no_path", ...
  std::string message;
  std::string method;   // "semantic" / "geometric"
  Eigen::Vector3d start{0, 0, 0}, goal{0, 0, 0};  // x [m], y [m], yaw [rad]
  double length_m = 0;  // [m] as reported
  Plan plan;            // empty when the JSON has no states
};

// Parses the text of a JSON plan. Throws std::invalid_argument naming the key when the JSON
// is not a plan (missing or mistyped fields, a transition that does not link state i-1 to i,
// a phase without body_start / body_end, a swing leg outside 0..5).
PlanFile ParsePlanJson(const std::string& text);
// Reads and parses a file; throws std::invalid_argument naming the file.
PlanFile ReadPlanJson(const std::string& path);

// CheckPlan on the file's states with its start and goal as the expected endpoints, plus
// kPlanStatus when the status is not "ok" or there are no states, and kReportMismatch when
// length_m differs from the states' body path by more than 1 mm.
Report CheckPlanFile(const robot::RobotDescription& description, const HeightField& terrain,
                     const PlanFile& file, Options options = Options());

// The report as JSON text: {"ok", "reasons": {name: count}, "findings": [{reason, state,
// phase, message}], "checked_instants", "min_clearance_m", "min_stability_margin_m",
// "max_ground_clearance_m", "max_step_height_m", "states"}.
std::string ReportToJson(const Report& report, size_t states);

}  // namespace plan_check
}  // namespace terrain
