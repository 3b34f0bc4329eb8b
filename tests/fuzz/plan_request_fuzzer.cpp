// Fuzz target: plan requests as the planner library sees them (PlanningSession::Plan on a tiny
// map, plan_fixture.h), built field by field from the input so that the awkward values come
// often: NaN and infinite coordinates, goals far outside the map, huge / negative / NaN class
// weights, unknown class ids, time limits outside [0, 3600] s, A*-only and full plans.
// Checked: Plan never crashes, answers with the query's id and gives a finite path when ok.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <fuzzer/FuzzedDataProvider.h>

#include "fuzz_support.h"
#include "plan_fixture.h"

namespace {

double Value(FuzzedDataProvider& in) {
  static const double kSpecial[] = {
      0.0, 0.3, 0.6, 1.1, -0.5, 2.0, 3.3, 1e3, -1e3, 1e9, 1e300, -1e300,
      std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
      -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::denorm_min(),
      std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest()};
  switch (in.ConsumeIntegralInRange<int>(0, 2)) {
    case 0: return in.PickValueInArray(kSpecial);
    case 1: return in.ConsumeFloatingPointInRange<double>(-3.0, 5.0);  // around the map [m]
    default: return in.ConsumeFloatingPoint<double>();
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  (void)terrain::fuzz::Planner();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  terrain::planner::PlanQuery q;
  q.id = in.ConsumeRandomLengthString(11);
  q.start = {Value(in), Value(in), Value(in)};
  q.goal = {Value(in), Value(in), Value(in)};
  q.geometric_only = in.ConsumeBool();
  q.full_plan = in.ConsumeBool();
  q.time_limit_s = in.ConsumeBool() ? Value(in) : 0.0;
  const int weights = in.ConsumeIntegralInRange<int>(0, 4);
  for (int i = 0; i < weights; ++i) q.weight_overrides[in.ConsumeIntegral<uint8_t>()] = Value(in);
  (void)terrain::fuzz::PlanAndCheck(q);
  return 0;
}
