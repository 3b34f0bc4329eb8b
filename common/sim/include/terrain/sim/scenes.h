#pragma once
// Scene presets modelled on the paper's experiments:
//   campus  pavement path bending around a lawn, leaves and bushes at its edges, trees;
//           start and goal on opposite sides of the lawn (outdoor experiment 1)
//   park    asphalt road and pavement route, grass, trees, leaves, a concrete construction
//           (experiment 2)
//   plaza   pavement area with grass beds, walls and raised concrete (manholes, slabs)
//           (experiment 3)
//   lab     indoor mock-up: floor, grass, asphalt, wood and sandstone patches, a wooden box
//           between start and goal and a rough-terrain patch (indoor experiments)
//   passage pavement yard (8 x 6 m) split by a 0.45 m wall whose only gap, 1.2 m wide, lies
//           between start and goal (not from the paper: for moving people who block the way)
// Layout, colours and lighting follow the seed; sizes scale the layout. WorldOptions.lighting
// (preset noon, evening, overcast, wet, autumn) changes light and season of outdoor scenes
// without changing their layout.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/sim/sim_options.pb.h"
#include "terrain/raster/raster.h"
#include "terrain/sim/world.h"

namespace terrain {
namespace sim {

struct Rect {
  double min_x = 0.0, min_y = 0.0, max_x = 0.0, max_y = 0.0;  // [m]
};

struct Scene {
  std::string name;
  std::string catalogue;  // "outdoor" or "indoor" (terrain::classes::Catalogue::ByName)
  std::unique_ptr<World> world;
  raster::Pose2D start;
  raster::Pose2D goal;
  Rect planning_area;           // start, goal and every route between them [m]
  double lane_spacing = 1.5;    // default sweep lane distance of this preset [m]
  // Centre of the preset's narrow passage on the ground (x, y) [m], where
  // MovingObjectsOptions.blocker_until puts a person; none in presets without one.
  std::optional<Eigen::Vector2d> passage;
  double passage_heading = 0.0;  // direction of travel through the passage [rad]
  double passage_width = 0.0;    // its free width across that direction [m]
};

std::vector<std::string> SceneNames();
// Light and season presets of LightingOptions.preset (noon, evening, overcast, wet, autumn).
std::vector<std::string> LightingPresetNames();
// Throws std::invalid_argument naming the scene (and listing the valid ones) or a bad size.
Scene BuildScene(const WorldOptions& options);

}  // namespace sim
}  // namespace terrain
