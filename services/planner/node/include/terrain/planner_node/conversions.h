#pragma once
// Plan request / result wire types <-> the planner library (grid_map-style converter layer).
#include <string>

#include <terrain_idl/terrain_plan.h>

#include "terrain/classes/catalogue.h"
#include "terrain/planner/planning_session.h"

namespace terrain {
namespace planner_node {

// A request as a query. Returns false (and why) for a request that cannot be a query: empty
// id, a class weight for an id outside the catalogue. NaN poses and out-of-map goals are left
// to the session, which answers them with PLAN_INVALID_REQUEST.
bool FromMessage(const msg::plan::PlanRequest& request, const classes::Catalogue& catalogue,
                 planner::PlanQuery* query, std::string* error);

msg::plan::PlanStatus ToWire(planner::PlanStatus status);
planner::PlanStatus FromWire(msg::plan::PlanStatus status);

void ToMessage(const planner::PlanReport& report, msg::plan::PlanResult* result);
// Back to a report (for clients that write the JSON plan).
planner::PlanReport FromMessage(const msg::plan::PlanResult& result, size_t class_count);

}  // namespace planner_node
}  // namespace terrain
