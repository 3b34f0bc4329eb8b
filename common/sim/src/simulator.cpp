#include "terrain/sim/simulator.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "terrain/config/options_file.h"
#include "terrain/dataset/image_io.h"
#include "terrain/dataset/writer.h"
#include "terrain/sim/noise.h"

namespace terrain {
namespace sim {
namespace fs = std::filesystem;

Simulator::Simulator(const SimOptions& options) : options_(options) {
  try {
    config::Validate(options_, "sim options");
  } catch (const config::ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
  scene_ = BuildScene(options_.world());
  trajectory_ = MakeTrajectory(scene_, options_.trajectory(), options_.world().seed());
  moving_ = MakeMovingObjects(options_.moving(), trajectory_, options_.world().seed(), scene_);
  renderer_ = std::make_unique<Renderer>(*scene_.world, options_.camera(),
                                         Hash(options_.world().seed(), 0xca3e7a), options_.threads());
}

const classes::Catalogue& Simulator::catalogue() const { return classes::Catalogue::ByName(scene_.catalogue); }

dataset::Frame Simulator::RenderFrame(size_t index) const {
  if (index >= trajectory_.size()) {
    throw std::out_of_range("frame " + std::to_string(index) + " of " + std::to_string(trajectory_.size()));
  }
  const CameraPose& p = trajectory_[index];
  return renderer_->Render(p.camera_to_world, p.stamp_ns, index,
                           MovingPrimitivesAt(moving_, p.stamp_ns, *scene_.world));
}

bool Simulator::MovingObjectAt(double x, double y, int64_t stamp_ns) const {
  for (const MovingObject& o : moving_) {
    if (o.Occupies(x, y, stamp_ns)) return true;
  }
  return false;
}

raster::RasterGrid Simulator::GroundTruth() const {
  raster::RasterGrid g = scene_.world->TopDown();
  g.start = scene_.start;
  g.goal = scene_.goal;
  return g;
}

WriteStats WriteDataset(const Simulator& sim, const std::string& directory,
                        const std::function<void(size_t, size_t)>& progress) {
  using Clock = std::chrono::steady_clock;
  const auto t_begin = Clock::now();
  WriteStats stats;
  dataset::DatasetWriter writer(directory, sim.camera());
  // Render frame i+1 while frame i is encoded and written.
  std::future<void> pending;
  std::unique_ptr<dataset::Frame> in_flight;
  for (size_t i = 0; i < sim.size(); ++i) {
    const auto t0 = Clock::now();
    auto frame = std::make_unique<dataset::Frame>(sim.RenderFrame(i));
    stats.render_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    if (pending.valid()) pending.get();  // rethrows write errors
    in_flight = std::move(frame);
    pending = std::async(std::launch::async, [&writer, f = in_flight.get()]() { writer.Write(*f); });
    ++stats.frames;
    if (progress) progress(i + 1, sim.size());
  }
  if (pending.valid()) pending.get();
  writer.Close();
  raster::WriteRaster((fs::path(directory) / "gt").string(), sim.GroundTruth());
  if (!sim.moving_objects().empty()) {
    // The moving objects' crossings: what stood where when (MovingObject::PositionAt).
    std::ofstream out(fs::path(directory) / "gt" / "moving_objects.json");
    out << "[\n";
    for (size_t k = 0; k < sim.moving_objects().size(); ++k) {
      const MovingObject& o = sim.moving_objects()[k];
      out << "  {\"kind\": \"" << (o.kind == MovingObject::Kind::kPerson ? "person" : "cart")
          << "\", \"from\": [" << o.from.x() << ", " << o.from.y() << "], \"to\": [" << o.to.x()
          << ", " << o.to.y() << "], \"start_ns\": " << o.start_ns << ", \"end_ns\": " << o.end_ns()
          << ", \"speed_m_s\": " << o.speed << ", \"stand_s\": " << o.stand_s
          << ", \"footprint_radius_m\": " << o.footprint_radius << "}"
          << (k + 1 < sim.moving_objects().size() ? "," : "") << "\n";
    }
    out << "]\n";
    if (!out) throw std::runtime_error(directory + "/gt/moving_objects.json: cannot write");
  }
  {
    std::ofstream out(fs::path(directory) / "sim_options.pbtxt");
    out << "# terrain sim options that produced this dataset (terrain.sim.SimOptions)\n"
        << config::ToText(sim.options());
  }
  stats.total_seconds = std::chrono::duration<double>(Clock::now() - t_begin).count();
  return stats;
}

void WriteClassMapPng(const raster::RasterGrid& grid, const classes::Catalogue& catalogue,
                      const std::string& path, int max_side) {
  cv::Mat img(grid.height, grid.width, CV_8UC3);
  for (int r = 0; r < grid.height; ++r) {
    for (int c = 0; c < grid.width; ++c) {
      const uint8_t id = grid.class_ids[static_cast<size_t>(r) * grid.width + c];
      cv::Vec3b bgr(0, 0, 0);
      if (catalogue.Contains(id)) {
        const auto& rgb = catalogue.at(id).colour;
        bgr = cv::Vec3b(rgb[2], rgb[1], rgb[0]);
      }
      img.at<cv::Vec3b>(r, c) = bgr;
    }
  }
  const int side = std::max(grid.width, grid.height);
  if (max_side > 0 && side > max_side) {
    const double s = static_cast<double>(max_side) / side;
    cv::resize(img, img, cv::Size(std::max(1, static_cast<int>(grid.width * s)), std::max(1, static_cast<int>(grid.height * s))),
               0, 0, cv::INTER_NEAREST);
  } else if (max_side > 0 && 2 * side <= max_side) {  // small grids (the lab): enlarge by an integer factor
    const int f = max_side / side;
    cv::resize(img, img, cv::Size(grid.width * f, grid.height * f), 0, 0, cv::INTER_NEAREST);
  }
  if (!cv::imwrite(path, img, {cv::IMWRITE_PNG_COMPRESSION, 9})) {
    throw std::runtime_error(path + ": cannot write");
  }
}

void WriteRgbPng(const dataset::Frame& frame, const std::string& path, int max_side) {
  const int side = std::max(frame.width, frame.height);
  if (max_side <= 0 || side <= max_side) {
    dataset::WriteRgb(path, dataset::RgbImage{frame.width, frame.height, frame.rgb});
    return;
  }
  const cv::Mat rgb(frame.height, frame.width, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
  cv::Mat small, bgr;
  const double s = static_cast<double>(max_side) / side;
  cv::resize(rgb, small, cv::Size(static_cast<int>(frame.width * s), static_cast<int>(frame.height * s)), 0, 0,
             cv::INTER_AREA);
  cv::cvtColor(small, bgr, cv::COLOR_RGB2BGR);
  if (!cv::imwrite(path, bgr, {cv::IMWRITE_PNG_COMPRESSION, 9})) throw std::runtime_error(path + ": cannot write");
}

}  // namespace sim
}  // namespace terrain
