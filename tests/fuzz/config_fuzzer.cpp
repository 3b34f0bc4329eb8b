// Fuzz target: protobuf text option files (common/config/src/options_file.cpp: ParseText, the
// parser behind LoadTextFile, and the range validation), followed by the checks each service
// runs on its options at start-up before it touches the network (constructors and Validate*
// functions that throw std::invalid_argument / std::runtime_error naming the field).
// Input: first byte selects the message (ingest, grid, pose bridge, planner, octree,
// classifier, recorder, robot description), the rest is the text of the file.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "common/robot/robot_description.pb.h"
#include "fuzz_support.h"
#include "services/classifier/classifier_service_options.pb.h"
#include "services/grid_server/grid_service_options.pb.h"
#include "services/planner/planner_service_options.pb.h"
#include "services/recorder/recorder_options.pb.h"
#include "services/octree/octree_service_options.pb.h"
#include "services/ingest/ingest_service_options.pb.h"
#include "services/pose_bridge/pose_bridge_service_options.pb.h"
#include "terrain/classifier_node/classifier_node.h"
#include "terrain/config/options_file.h"
#include "terrain/core/logging.h"
#include "terrain/dataset/reader.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/grid_core.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/planner/cost_map.h"
#include "terrain/planner/planning_session.h"
#include "terrain/pose_bridge/pose_bridge.h"
#include "terrain/recorder/topic_filter.h"
#include "terrain/robot/robot.h"
#include "terrain/transport/participant.h"

namespace {

namespace config = terrain::config;

// What every service does with transport and logging (service_main.h).
template <typename ServiceOptions>
void CheckCommon(const ServiceOptions& o) {
  (void)terrain::transport::WithEnvironmentOverrides(o.transport());
  (void)terrain::log::ParseLevel(o.logging().level());
}

const terrain::robot::Robot& Messor() {
  static const terrain::robot::Robot robot =
      terrain::robot::Robot::Load(terrain::fuzz::SourcePath("deploy/robots/messor2.pbtxt"));
  return robot;
}

void Run(uint8_t selector, const std::string& text) {
  const std::string name = "fuzz.pbtxt";
  switch (selector % 8) {
    case 0: {
      terrain::ingest::IngestServiceOptions o;
      config::ParseText(text, name, &o);
      CheckCommon(o);
      terrain::dataset::CameraFromOptions(o.dataset().camera()).Validate();
      break;
    }
    case 1: {
      terrain::grid::GridServiceOptions o;
      config::ParseText(text, name, &o);
      CheckCommon(o);
      // The description path is the operator's; the fuzzer must not open arbitrary files.
      o.clear_robot_description();
      terrain::grid_server::GridCore core(o);
      (void)core.known_cells();
      break;
    }
    case 2: {
      terrain::pose_bridge::PoseBridgeServiceOptions o;
      config::ParseText(text, name, &o);
      CheckCommon(o);
      terrain::pose_bridge::PoseBridge bridge(o.bridge());
      (void)bridge.map_frame().ready();
      break;
    }
    case 3: {
      terrain::planner::PlannerServiceOptions o;
      config::ParseText(text, name, &o);
      CheckCommon(o);
      terrain::grid::ElevationGrid grid(o.grid());
      // Training the feasibility predictor is the service's start-up work, not parsing.
      o.mutable_planner()->mutable_feasibility()->set_enabled(false);
      terrain::planner::PlanningSession session(o.planner(), Messor(), o.area_margin(), o.rrt());
      (void)session.options();
      break;
    }
    case 4: {
      terrain::octree::OctreeServiceOptions o;
      config::ParseText(text, name, &o);
      CheckCommon(o);
      terrain::octree::SemanticMap map(o.octree());
      (void)map.block_size();
      break;
    }
    case 5: {
      terrain::classifier::ClassifierServiceOptions o;
      config::ParseText(text, name, &o);
      CheckCommon(o);
      terrain::classifier_node::ValidateServiceOptions(o);
      break;
    }
    case 6: {
      terrain::recorder::RecorderOptions o;
      config::ParseText(text, name, &o);
      CheckCommon(o);
      terrain::recorder::TopicFilter filter(o.record().topics());
      (void)filter.Matches("terrain/frames");
      (void)terrain::recorder::ParsePairs(o.replay().qos_map());
      break;
    }
    case 7: {
      terrain::robot::RobotDescription o;
      config::ParseText(text, name, &o);
      terrain::robot::Robot robot(o);
      (void)robot.description();
      break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  (void)Messor();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    Run(data[0], text);
  } catch (const config::ConfigError&) {
    // file:line:column: field ...: the documented outcome of a bad file.
  } catch (const std::exception&) {
    // A component's own invariant check naming the field (std::invalid_argument mostly); the
    // service mains report any std::exception of start-up and exit 1.
  }
  return 0;
}
