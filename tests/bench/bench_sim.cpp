// bench_sim: frames rendered per second at 512x424 (Kinect v2) for each scene preset, as JSON
// (wall clock with all threads, and per CPU second, which other load does not change).
//   bench_sim [--frames N] [--threads T]
#include <chrono>
#include <ctime>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

#include "terrain/sim/simulator.h"

int main(int argc, char** argv) {
  int frames = 20, threads = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--frames") frames = std::atoi(argv[i + 1]);
    else if (a == "--threads") threads = std::atoi(argv[i + 1]);
    else {
      std::cerr << "usage: bench_sim [--frames N] [--threads T]\n";
      return 2;
    }
  }
  using Clock = std::chrono::steady_clock;
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::cout << "{\n  \"benchmark\": \"sim_render\",\n  \"width\": 512,\n  \"height\": 424,\n"
            << "  \"threads\": " << (threads > 0 ? threads : hw) << ",\n  \"frames\": " << frames
            << ",\n  \"presets\": {\n";
  const char* scenes[] = {"campus", "park", "plaza", "lab"};
  for (int s = 0; s < 4; ++s) {
    terrain::sim::SimOptions o;
    o.mutable_world()->set_scene(scenes[s]);
    o.mutable_world()->set_seed(7);
    o.set_threads(threads);
    const auto t0 = Clock::now();
    terrain::sim::Simulator sim(o);
    const double build = std::chrono::duration<double>(Clock::now() - t0).count();
    // Frames spread over the whole trajectory.
    size_t valid = 0;
    const auto t1 = Clock::now();
    const std::clock_t c1 = std::clock();
    for (int i = 0; i < frames; ++i) {
      const auto f = sim.RenderFrame(static_cast<size_t>(i) * (sim.size() - 1) / std::max(1, frames - 1));
      for (uint16_t d : f.depth) valid += d > 0;
    }
    const double secs = std::chrono::duration<double>(Clock::now() - t1).count();
    // CPU time of all threads: a figure that does not depend on other load on the machine.
    const double cpu = static_cast<double>(std::clock() - c1) / CLOCKS_PER_SEC;
    std::cout << "    \"" << scenes[s] << "\": {\"frames_per_second\": " << frames / secs
              << ", \"frames_per_cpu_second\": " << frames / cpu
              << ", \"world_build_seconds\": " << build << ", \"trajectory_frames\": " << sim.size()
              << ", \"valid_depth_fraction\": " << static_cast<double>(valid) / (frames * 512.0 * 424.0)
              << "}" << (s < 3 ? "," : "") << "\n";
  }
  std::cout << "  }\n}\n";
  return 0;
}
