// Fuzz target: the plan topics decoded from arbitrary bytes with our subscribers' type support,
// then what the consumers do with them:
//   PlanRequest -> terrain-planner: planner_node FromMessage (id, class ids against the
//                  catalogue) and, when it is a query, PlanningSession::Plan on a tiny map
//                  (plan_fixture.h): NaN poses, out-of-map goals, weights and time limits from
//                  the wire are the session's to refuse (PLAN_INVALID_REQUEST).
//   PlanResult  -> `terrain request`: FromMessage back to a report and the JSON plan.
//   PlanCancel, PlanProgress, Heartbeat -> decoded (their consumers only read fields).
// Input: first byte selects the type (modulo 5: request, result, cancel, progress,
// heartbeat), the rest is the payload.
#include <cstddef>
#include <cstdint>
#include <string>

#include <terrain_idl/terrain_plan.h>
#include <terrain_idl/terrain_system.h>

#include "fuzz_support.h"
#include "plan_fixture.h"
#include "terrain/planner_node/conversions.h"

namespace {

namespace fz = terrain::fuzz;
namespace pn = terrain::planner_node;

void Run(uint8_t selector, const uint8_t* data, size_t size) {
  switch (selector % 5) {
    case 0: {
      terrain::msg::plan::PlanRequest m;
      if (!fz::Deserialize(data, size, &m)) return;
      terrain::planner::PlanQuery query;
      std::string error;
      if (!pn::FromMessage(m, fz::Planner().catalogue, &query, &error)) {
        if (error.empty()) __builtin_trap();
        return;
      }
      (void)fz::PlanAndCheck(query);
      break;
    }
    case 1: {
      terrain::msg::plan::PlanResult m;
      if (!fz::Deserialize(data, size, &m)) return;
      const auto& catalogue = fz::Planner().catalogue;
      const terrain::planner::PlanReport report = pn::FromMessage(m, catalogue.size());
      (void)terrain::planner::PlanToJson(report, catalogue);
      break;
    }
    case 2: {
      terrain::msg::plan::PlanCancel m;
      if (fz::Deserialize(data, size, &m)) (void)m.request_id().to_string();
      break;
    }
    case 3: {
      terrain::msg::plan::PlanProgress m;
      (void)fz::Deserialize(data, size, &m);
      break;
    }
    case 4: {
      terrain::msg::system::Heartbeat m;
      (void)fz::Deserialize(data, size, &m);
      break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fz::QuietLogging();
  (void)fz::Planner();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  Run(data[0], data + 1, size - 1);
  return 0;
}
