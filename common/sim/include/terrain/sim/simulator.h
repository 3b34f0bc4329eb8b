#pragma once
// The simulator facade: scene + trajectory + renderer, and the dataset writer
// (TUM layout + labels + camera.json + gt/ rasters with start and goal).
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/sim/sim_options.pb.h"
#include "terrain/classes/catalogue.h"
#include "terrain/dataset/frame.h"
#include "terrain/raster/raster.h"
#include "terrain/sim/moving_objects.h"
#include "terrain/sim/renderer.h"
#include "terrain/sim/scenes.h"
#include "terrain/sim/trajectory.h"

namespace terrain {
namespace sim {

class Simulator {
 public:
  // Builds the world and the trajectory; throws std::invalid_argument on bad options.
  explicit Simulator(const SimOptions& options);

  const SimOptions& options() const { return options_; }
  const Scene& scene() const { return scene_; }
  const World& world() const { return *scene_.world; }
  const classes::Catalogue& catalogue() const;
  const std::vector<CameraPose>& trajectory() const { return trajectory_; }
  size_t size() const { return trajectory_.size(); }
  const map_types::CameraModel& camera() const { return renderer_->intrinsics(); }
  const Renderer& renderer() const { return *renderer_; }
  // The moving objects of options().moving() (empty by default).
  const std::vector<MovingObject>& moving_objects() const { return moving_; }
  // Whether a moving object stands on the ground point (x, y) [m] at `stamp_ns`.
  bool MovingObjectAt(double x, double y, int64_t stamp_ns) const;

  // Frame i of the trajectory (thread-safe; parallel inside).
  dataset::Frame RenderFrame(size_t index) const;
  // Top-down ground truth at the world resolution, with class names, start and goal.
  raster::RasterGrid GroundTruth() const;

 private:
  SimOptions options_;
  Scene scene_;
  std::vector<CameraPose> trajectory_;
  std::vector<MovingObject> moving_;
  std::unique_ptr<Renderer> renderer_;
};

struct WriteStats {
  size_t frames = 0;
  double render_seconds = 0.0;  // [s] spent rendering
  double total_seconds = 0.0;   // [s] including encoding and writing
};

// Writes the simulated dataset into `directory`. `progress(done, total)` is called after every
// frame (may be empty).
WriteStats WriteDataset(const Simulator& sim, const std::string& directory,
                        const std::function<void(size_t, size_t)>& progress = {});

// A top-down class map as a PNG, one fixed colour per class (Catalogue::colour), unknown
// black; scaled (nearest) so that the longer side is at most `max_side` [px] (small grids are
// enlarged by an integer factor).
void WriteClassMapPng(const raster::RasterGrid& grid, const classes::Catalogue& catalogue,
                      const std::string& path, int max_side);
// The frame's colour image as a PNG, downscaled (area averaging) so that the longer side is at
// most `max_side` [px] (0 = full size).
void WriteRgbPng(const dataset::Frame& frame, const std::string& path, int max_side = 0);

}  // namespace sim
}  // namespace terrain
