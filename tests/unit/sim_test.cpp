// Simulator: determinism, ground truth against the rendering, sensor model, presets,
// trajectory coverage.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "terrain/testing/files.h"
#include "terrain/classes/catalogue.h"
#include "terrain/dataset/reader.h"
#include "terrain/raster/raster.h"
#include "terrain/sim/simulator.h"

namespace fs = std::filesystem;
using terrain::sim::SimOptions;
using terrain::sim::Simulator;

namespace {

// A small world and a quarter-resolution Kinect v2 (same field of view) keep the tests fast.
SimOptions Small(const std::string& scene, uint64_t seed, int frames) {
  SimOptions o;
  o.mutable_world()->set_scene(scene);
  o.mutable_world()->set_seed(seed);
  if (scene != "lab") {
    o.mutable_world()->set_size_x(8.0);
    o.mutable_world()->set_size_y(8.0);
  }
  auto* cam = o.mutable_camera();
  cam->set_width(128);
  cam->set_height(106);
  cam->set_fx(365.0 / 4);
  cam->set_fy(365.0 / 4);
  o.mutable_trajectory()->set_frames(frames);
  o.set_threads(2);
  return o;
}

std::map<std::string, std::string> Files(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    out[fs::relative(e.path(), dir).string()] =
        std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  return out;
}

}  // namespace

TEST(Sim, SameSeedGivesByteIdenticalDatasets) {
  const fs::path a = terrain::testing::FreshTempDir("terrain_sim_test_seed7a", false), b = terrain::testing::FreshTempDir("terrain_sim_test_seed7b", false), c = terrain::testing::FreshTempDir("terrain_sim_test_seed8", false);
  SimOptions o = Small("campus", 7, 3);
  terrain::sim::WriteDataset(Simulator(o), a.string());
  o.set_threads(1);  // thread count must not matter either
  terrain::sim::WriteDataset(Simulator(o), b.string());
  terrain::sim::WriteDataset(Simulator(Small("campus", 8, 3)), c.string());
  const auto fa = Files(a), fb = Files(b), fc = Files(c);
  ASSERT_EQ(fa.size(), 3u * 3u + 8u);  // rgb, depth, labels per frame; 3 index files, camera, 3 gt, options
  EXPECT_TRUE(fa.count("gt/height.tiff") && fa.count("gt/classes.png") && fa.count("gt/grid.json"));
  EXPECT_TRUE(fa.count("groundtruth.txt") && fa.count("camera.json") && fa.count("rgb.txt"));
  for (const auto& [name, bytes] : fa) {
    ASSERT_TRUE(fb.count(name)) << name;
    if (name == "sim_options.pbtxt") continue;  // records the thread count
    EXPECT_EQ(bytes, fb.at(name)) << name << " differs between runs with the same seed";
  }
  size_t differing = 0;
  for (const auto& [name, bytes] : fa) {
    if (fc.count(name) && fc.at(name) != bytes) ++differing;
  }
  EXPECT_GT(differing, fa.size() / 2) << "a different seed should change most files";
  EXPECT_NE(fa.at("gt/classes.png"), fc.at("gt/classes.png"));
  // The dataset reads back with our reader: labels, poses, camera.json.
  terrain::dataset::DatasetReader reader(a.string(), terrain::dataset::DatasetOptions());
  ASSERT_EQ(reader.size(), 3u);
  const auto f = reader.Read(1);
  EXPECT_EQ(f.width, 128);
  EXPECT_FALSE(f.labels.empty());
  EXPECT_TRUE(f.camera_to_world.has_value());
  EXPECT_DOUBLE_EQ(reader.camera().depth_scale, 5000.0);
  const auto gt = terrain::raster::ReadRaster((a / "gt").string());
  EXPECT_TRUE(gt.start && gt.goal);
  EXPECT_EQ(gt.classes, terrain::classes::Catalogue::Outdoor().Names());
}

TEST(Sim, BackProjectedDepthLandsOnTheSurfaceAndLabelsMatchGroundTruth) {
  for (const std::string scene : {"campus", "plaza", "lab"}) {
    const SimOptions o = Small(scene, 3, 6);
    const Simulator sim(o);
    const auto gt = sim.GroundTruth();
    const auto& k = sim.camera();
    size_t valid = 0, on_surface = 0, inside = 0, top = 0, label_ok = 0, label_near = 0;
    size_t outside = 0, outside_unknown = 0;
    for (size_t i = 0; i < sim.size(); ++i) {
      const auto f = sim.RenderFrame(i);
      const Eigen::Isometry3d T = *f.camera_to_world;
      for (int v = 0; v < f.height; v += 2) {
        for (int u = 0; u < f.width; u += 2) {
          const double z = f.DepthAt(u, v);
          if (z <= 0) continue;
          ++valid;
          // The true surface along the pixel's ray.
          const Eigen::Vector3d d = T.linear() * Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
          terrain::sim::Hit hit;
          ASSERT_TRUE(sim.world().Intersect(T.translation(), d, 0.01, 20.0, nullptr, &hit));
          const double cosi = std::abs(hit.normal.dot(d.normalized()));
          float albedo = 0, sun_ir = 0;
          sim.world().Shade(hit, &albedo, &sun_ir);
          if (std::abs(z - hit.t) <= 4.0 * sim.renderer().DepthSigma(hit.t, cosi, sun_ir) + 1.0 / k.depth_scale) ++on_surface;
          // Back-projection with the GT pose, compared with the GT top-down raster.
          const Eigen::Vector3d p = T * terrain::map_types::BackProject(k, u, v, z);
          const auto cell = gt.CellAt(p.x(), p.y());
          if (!gt.Contains(cell)) {  // the unlabelled plain around the world (or noise across its edge)
            ++outside;
            if (f.labels[static_cast<size_t>(v) * f.width + u] == terrain::classes::kUnknown) ++outside_unknown;
            continue;
          }
          ++inside;
          if (std::abs(p.z() - gt.HeightAt(cell)) > 0.02) continue;  // not the top surface (e.g. under a canopy)
          ++top;
          const uint8_t label = f.labels[static_cast<size_t>(v) * f.width + u];
          if (label == gt.ClassAt(cell)) ++label_ok;
          // The depth noise (a few mm) may move the point into the next cell at a class border.
          bool near = false;
          for (int dr = -1; dr <= 1 && !near; ++dr)
            for (int dc = -1; dc <= 1 && !near; ++dc) {
              const terrain::raster::Cell q{cell.row + dr, cell.col + dc};
              near = gt.Contains(q) && gt.ClassAt(q) == label;
            }
          if (near) ++label_near;
        }
      }
    }
    ASSERT_GT(valid, 1000u) << scene;
    EXPECT_GT(static_cast<double>(on_surface) / valid, 0.95) << scene;  // flying pixels and edges aside
    EXPECT_GT(static_cast<double>(top) / inside, 0.6) << scene;
    if (outside > 100) {
      EXPECT_GT(static_cast<double>(outside_unknown) / outside, 0.95) << scene;
    }
    EXPECT_GT(static_cast<double>(label_ok) / top, 0.9) << scene;
    EXPECT_GT(static_cast<double>(label_near) / top, 0.99) << scene;
    std::cout << scene << ": " << valid << " valid pixels, " << 100.0 * on_surface / valid
              << " % on the surface within 4 sigma, labels = GT cell " << 100.0 * label_ok / top
              << " %, within one cell " << 100.0 * label_near / top << " %\n";
  }
}

TEST(Sim, NoiseFreeDepthIsExactAndNoiseGrowsWithRange) {
  SimOptions o = Small("park", 5, 4);
  o.mutable_camera()->mutable_noise()->set_enabled(false);
  const Simulator exact(o);
  o.mutable_camera()->mutable_noise()->set_enabled(true);
  o.mutable_camera()->mutable_noise()->set_flying_pixel_probability(0.0);
  const Simulator noisy(o);
  double near_sq = 0, far_sq = 0;
  size_t near_n = 0, far_n = 0, missing = 0, total = 0;
  for (size_t i = 0; i < exact.size(); ++i) {
    const auto a = exact.RenderFrame(i), b = noisy.RenderFrame(i);
    EXPECT_EQ(a.labels, b.labels);
    for (size_t p = 0; p < a.depth.size(); ++p) {
      if (a.depth[p] == 0) continue;
      ++total;
      if (b.depth[p] == 0) { ++missing; continue; }
      const double za = a.depth[p] / a.depth_scale, e = b.depth[p] / b.depth_scale - za;
      if (std::abs(e) > 0.2) continue;  // edge pixel whose neighbour moved it
      if (za < 1.5) { near_sq += e * e; ++near_n; }
      if (za > 3.0) { far_sq += e * e; ++far_n; }
    }
  }
  ASSERT_GT(near_n, 100u);
  ASSERT_GT(far_n, 100u);
  const double near_sigma = std::sqrt(near_sq / near_n), far_sigma = std::sqrt(far_sq / far_n);
  EXPECT_GT(far_sigma, 2.0 * near_sigma) << near_sigma << " vs " << far_sigma;
  EXPECT_LT(near_sigma, 0.01);
  EXPECT_GT(missing, total / 200) << "missing returns";
  EXPECT_LT(missing, total / 3);
}

TEST(Sim, PresetsHaveTheirClassesStartAndGoal) {
  const std::map<std::string, std::vector<std::string>> expected = {
      {"campus", {"grass", "pavement", "leaves", "bushes", "trees"}},
      {"park", {"grass", "pavement", "asphalt", "trees", "leaves", "concrete"}},
      {"plaza", {"pavement", "grass", "wall", "concrete"}},
      {"lab", {"floor", "grass", "asphalt", "wood", "sandstone"}},
  };
  for (const auto& [scene, names] : expected) {
    terrain::sim::WorldOptions w;
    w.set_scene(scene);
    w.set_seed(11);
    const auto s = terrain::sim::BuildScene(w);
    const auto gt = s.world->TopDown();
    const auto& cat = terrain::classes::Catalogue::ByName(s.catalogue);
    std::set<uint8_t> present(gt.class_ids.begin(), gt.class_ids.end());
    for (const auto& n : names) EXPECT_TRUE(present.count(cat.IdOf(n))) << scene << " lacks " << n;
    EXPECT_FALSE(present.count(terrain::classes::kUnknown)) << scene;
    for (const auto* p : {&s.start, &s.goal}) {
      EXPECT_GT(p->x, 0.0);
      EXPECT_LT(p->x, s.world->size_x());
      EXPECT_GT(p->y, 0.0);
      EXPECT_LT(p->y, s.world->size_y());
    }
    EXPECT_GT(std::hypot(s.goal.x - s.start.x, s.goal.y - s.start.y), 0.5 * s.world->size_x()) << scene;
    // Walls are 1-2 m high, raised concrete 5-20 cm above the ground around it.
    for (const auto& p : s.world->primitives()) {
      const double ground = s.world->GroundHeight(p.centre.x(), p.centre.y());
      const double h = p.box_max.z() - ground;
      if (s.catalogue == "outdoor" && p.class_id == terrain::classes::outdoor::kWall) {
        EXPECT_GE(h, 0.9) << scene;
        EXPECT_LE(h, 2.1) << scene;
      }
      if (s.catalogue == "outdoor" && p.class_id == terrain::classes::outdoor::kConcrete) {
        EXPECT_GE(h, 0.02) << scene;
        EXPECT_LE(h, 0.25) << scene;
      }
    }
  }
  terrain::sim::WorldOptions bad;
  bad.set_scene("moon");
  try {
    terrain::sim::BuildScene(bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("moon"), std::string::npos);
  }
}

TEST(Sim, DefaultTrajectoryCoversThePlanningArea) {
  for (const std::string scene : {"campus", "park", "plaza", "lab"}) {
  SCOPED_TRACE(scene);
  SimOptions o;
  o.mutable_world()->set_scene(scene);
  o.mutable_world()->set_seed(2);
  const Simulator sim(o);
  const auto& traj = sim.trajectory();
  ASSERT_GT(traj.size(), 20u);
  const auto& k = sim.camera();
  const auto& area = sim.scene().planning_area;
  size_t cells = 0, seen = 0;
  const double grid = scene == "lab" ? 0.05 : 0.25;
  for (double y = area.min_y; y <= area.max_y; y += grid) {
    for (double x = area.min_x; x <= area.max_x; x += grid) {
      const Eigen::Vector3d p(x, y, sim.world().GroundHeight(x, y));
      ++cells;
      for (const auto& pose : traj) {
        const Eigen::Vector3d c = pose.camera_to_world.inverse() * p;
        if (c.z() < k.min_depth || c.z() > k.max_depth) continue;
        const double u = k.fx * c.x() / c.z() + k.cx, v = k.fy * c.y() / c.z() + k.cy;
        if (u >= 0 && v >= 0 && u < k.width && v < k.height) { ++seen; break; }
      }
    }
  }
  EXPECT_GT(static_cast<double>(seen) / cells, 0.97);
  // Hand-held: 0.5-1.5 m above the ground (higher only when lifted over an object).
  size_t in_band = 0;
  for (size_t i = 1; i < traj.size(); ++i) {
    const auto t = traj[i].camera_to_world.translation();
    const double h = t.z() - sim.world().GroundHeight(t.x(), t.y());
    if (h >= 0.45 && h <= 1.55) ++in_band;
    EXPECT_GT(traj[i].stamp_ns, traj[i - 1].stamp_ns);
    // Looking down: the optical axis points below the horizon.
    EXPECT_LT(traj[i].camera_to_world.linear().col(2).z(), -0.2);
  }
  EXPECT_GT(static_cast<double>(in_band) / traj.size(), 0.9);
  // --frames overrides the count.
  if (scene == "lab") {
    o.mutable_trajectory()->set_frames(37);
    EXPECT_EQ(Simulator(o).size(), 37u);
  }
  }
}

// Moving objects: a person crossing the camera's path is drawn in front of the world with
// label 255 (no class), where the ground truth says it stands; frames before it arrives and
// after it left are byte-identical to the static world's; the same seed gives the same walk.
TEST(Sim, AMovingPersonCrossesInFrontLabelledNoClassAndLeaves) {
  SimOptions with = Small("campus", 3, 40);
  with.mutable_moving()->set_people(1);
  with.mutable_moving()->set_cross_distance(2.0);
  const SimOptions without = Small("campus", 3, 40);
  const Simulator moving(with), still(without);
  ASSERT_EQ(moving.moving_objects().size(), 1u);
  const terrain::sim::MovingObject& person = moving.moving_objects()[0];
  ASSERT_EQ(moving.size(), still.size());

  size_t in_front_frames = 0, identical_frames = 0;
  for (size_t i = 0; i < moving.size(); ++i) {
    const terrain::dataset::Frame a = moving.RenderFrame(i);
    const terrain::dataset::Frame b = still.RenderFrame(i);
    const int64_t t = a.stamp_ns;
    if (!person.PresentAt(t)) {
      EXPECT_EQ(a.depth, b.depth) << "frame " << i;
      EXPECT_EQ(a.rgb, b.rgb) << "frame " << i;
      EXPECT_EQ(a.labels, b.labels) << "frame " << i;
      ++identical_frames;
      continue;
    }
    // Pixels that changed: nearer than the world (where both measured) and labelled 255.
    size_t changed = 0, nearer = 0, no_class = 0;
    for (size_t k = 0; k < a.depth.size(); ++k) {
      if (a.labels[k] == b.labels[k] && a.depth[k] == b.depth[k]) continue;
      ++changed;
      if (a.labels[k] == 255) ++no_class;
      if (a.depth[k] > 0 && b.depth[k] > 0 && a.depth[k] < b.depth[k]) ++nearer;
    }
    if (changed > 200) {
      ++in_front_frames;
      EXPECT_GT(no_class, changed * 9 / 10) << "frame " << i;
      EXPECT_GT(nearer, changed / 2) << "frame " << i;
    }
  }
  EXPECT_GE(in_front_frames, 2u);
  EXPECT_GE(identical_frames, 10u);

  // Ground truth: it stands halfway at the meeting time, nowhere after it left.
  const int64_t middle = person.start_ns + (person.end_ns() - person.start_ns) / 2;
  const Eigen::Vector2d at = person.PositionAt(middle);
  EXPECT_TRUE(moving.MovingObjectAt(at.x(), at.y(), middle));
  EXPECT_FALSE(moving.MovingObjectAt(at.x() + 1.0, at.y() + 1.0, middle));
  EXPECT_FALSE(moving.MovingObjectAt(at.x(), at.y(), person.end_ns() + 1000000000));
  EXPECT_NEAR((person.PositionAt(middle) - 0.5 * (person.from + person.to)).norm(), 0.0, 0.05);

  // Same seed, same walk.
  const Simulator again(with);
  ASSERT_EQ(again.moving_objects().size(), 1u);
  EXPECT_EQ(again.moving_objects()[0].from, person.from);
  EXPECT_EQ(again.moving_objects()[0].start_ns, person.start_ns);
}

TEST(Sim, AStandingPersonWaitsHalfwayForStandSeconds) {
  SimOptions o = Small("campus", 3, 10);
  o.mutable_moving()->set_people(1);
  o.mutable_moving()->set_stand_s(4.0);
  const Simulator sim(o);
  const terrain::sim::MovingObject& p = sim.moving_objects()[0];
  const Eigen::Vector2d middle = 0.5 * (p.from + p.to);
  const int64_t arrive = p.start_ns + static_cast<int64_t>((p.to - p.from).norm() / 2 / p.speed * 1e9);
  EXPECT_NEAR((p.PositionAt(arrive + 1000000000) - middle).norm(), 0.0, 1e-6);
  EXPECT_NEAR((p.PositionAt(arrive + 3900000000LL) - middle).norm(), 0.0, 1e-6);
  EXPECT_GT((p.PositionAt(arrive + 5000000000LL) - middle).norm(), 0.5);
  EXPECT_EQ(p.end_ns() - p.start_ns,
            static_cast<int64_t>(((p.to - p.from).norm() / p.speed + 4.0) * 1e9));
}

TEST(Sim, PeopleBlockThePassageUntilBlockerUntilThenLeave) {
  SimOptions o = Small("passage", 3, 40);
  o.mutable_world()->clear_size_x();
  o.mutable_world()->clear_size_y();
  o.mutable_moving()->set_blocker_until(0.5);
  const Simulator sim(o);
  ASSERT_TRUE(sim.scene().passage.has_value());
  const Eigen::Vector2d gap = *sim.scene().passage;
  EXPECT_NEAR(sim.scene().passage_width, 1.2, 1e-9);
  // Side by side across the 1.2 m gap: no way through for a 0.5 m wide body.
  ASSERT_EQ(sim.moving_objects().size(), 3u);
  const int64_t t0 = sim.trajectory().front().stamp_ns, t1 = sim.trajectory().back().stamp_ns;
  const int64_t middle = t0 + (t1 - t0) / 2;
  for (double y = gap.y() - 0.55; y <= gap.y() + 0.55; y += 0.05) {
    EXPECT_TRUE(sim.MovingObjectAt(gap.x(), y, t0)) << y;
    EXPECT_TRUE(sim.MovingObjectAt(gap.x(), y, middle - 1000000000)) << y;
  }
  // Gone some seconds after blocker_until of the walk, and the walls still stand either side.
  const int64_t later = middle + 5000000000LL;
  for (double y = gap.y() - 0.55; y <= gap.y() + 0.55; y += 0.05) EXPECT_FALSE(sim.MovingObjectAt(gap.x(), y, later));
  const auto top = [&](double x, double y) {  // height of the first surface seen from above [m]
    terrain::sim::Hit hit;
    EXPECT_TRUE(sim.scene().world->Intersect(Eigen::Vector3d(x, y, 5.0), Eigen::Vector3d(0, 0, -1), 0.0, 10.0,
                                             nullptr, &hit));
    return hit.point.z();
  };
  EXPECT_GT(top(gap.x(), gap.y() + 1.0), 0.4);
  EXPECT_GT(top(gap.x(), gap.y() - 1.0), 0.4);
  EXPECT_LT(top(gap.x(), gap.y()), 0.05);

  // A preset without a passage refuses blocker_until.
  SimOptions campus = Small("campus", 3, 5);
  campus.mutable_moving()->set_blocker_until(0.5);
  try {
    Simulator bad(campus);
    FAIL() << "campus has no passage";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("needs a scene with a narrow passage"), std::string::npos) << e.what();
  }
}

namespace {

SimOptions Lit(const std::string& preset, uint64_t seed = 3) {
  SimOptions o = Small("park", seed, 2);
  o.mutable_world()->mutable_lighting()->set_preset(preset);
  return o;
}

struct ImageStats {
  double mean = 0.0;        // mean of R, G, B over the valid pixels [0, 255]
  double red_blue = 0.0;    // mean R / mean B
  double green_red = 0.0;   // over the grass pixels: mean G / mean R
};

ImageStats StatsOf(const Simulator& sim) {
  double r = 0, g = 0, b = 0, gr = 0, gg = 0;
  size_t n = 0, ng = 0;
  for (size_t i = 0; i < sim.size(); ++i) {
    const auto f = sim.RenderFrame(i);
    for (size_t p = 0; p < f.labels.size(); ++p) {
      if (f.labels[p] == 255) continue;
      r += f.rgb[3 * p];
      g += f.rgb[3 * p + 1];
      b += f.rgb[3 * p + 2];
      ++n;
      if (f.labels[p] == terrain::classes::outdoor::kGrass) {
        gr += f.rgb[3 * p];
        gg += f.rgb[3 * p + 1];
        ++ng;
      }
    }
  }
  ImageStats s;
  s.mean = (r + g + b) / (3.0 * std::max<size_t>(n, 1));
  s.red_blue = r / std::max(b, 1.0);
  s.green_red = gg / std::max(gr, 1.0);
  EXPECT_GT(ng, 100u) << "the test frames should show grass";
  return s;
}

// Ground points of the world every 4 cm: the shaded colour (what the renderer puts into the
// image before the sensor) and whether the point lies in a cast shadow (direct infrared well
// below that of an unshadowed point with the same normal).
struct GroundLight {
  double shadow_fraction = 0.0;     // of the sunlit-facing ground points
  double shadow_to_lit = 1.0;       // mean brightness in `shadowed_under` / elsewhere
};

GroundLight GroundLightOf(const Simulator& sim, const std::vector<bool>* shadowed_under,
                          std::vector<bool>* shadowed_out) {
  const auto& w = sim.world();
  const auto& L = w.lighting();
  double in_sum = 0, out_sum = 0;
  size_t in_n = 0, out_n = 0, shadow_n = 0, n = 0, k = 0;
  for (double y = 0.5; y < w.size_y() - 0.5; y += 0.04) {
    for (double x = 0.5; x < w.size_x() - 0.5; x += 0.04, ++k) {
      terrain::sim::Hit hit;
      const Eigen::Vector3d o(x, y, 10.0), d(0, 0, -1);
      const bool ground = w.IntersectHeightfield(o, d, 0.0, 20.0, &hit) && w.GroundClass(x, y) != 255;
      bool shadowed = false;
      if (ground) {
        float albedo = 0, sun_ir = 0;
        const Eigen::Vector3f c = w.Shade(hit, &albedo, &sun_ir);
        const double unshadowed = L.sun * L.infrared * std::max(0.0, hit.normal.dot(L.sun_direction.normalized()));
        shadowed = unshadowed > 0.05 && sun_ir < 0.5 * unshadowed;
        n += unshadowed > 0.05;
        shadow_n += shadowed;
        const bool in = shadowed_under != nullptr ? (*shadowed_under)[k] : shadowed;
        (in ? in_sum : out_sum) += c.maxCoeff() / std::max(albedo, 0.01f);  // the light on it
        (in ? in_n : out_n) += 1;
      }
      if (shadowed_out != nullptr) shadowed_out->push_back(shadowed);
    }
  }
  GroundLight g;
  g.shadow_fraction = static_cast<double>(shadow_n) / std::max<size_t>(n, 1);
  g.shadow_to_lit = (in_sum / std::max<size_t>(in_n, 1)) / (out_sum / std::max<size_t>(out_n, 1));
  return g;
}

}  // namespace

TEST(SimLighting, NoonIsTheDefaultAndEveryPresetIsDeterministicWithTheSameLayout) {
  const Simulator plain(Small("park", 3, 2));
  const auto base = plain.RenderFrame(1);
  for (const std::string preset : {"noon", "evening", "overcast", "wet", "autumn"}) {
    const auto a = Simulator(Lit(preset)).RenderFrame(1);
    const auto b = Simulator(Lit(preset)).RenderFrame(1);
    EXPECT_EQ(a.rgb, b.rgb) << preset << ": same seed, same bytes";
    EXPECT_EQ(a.depth, b.depth) << preset;
    EXPECT_EQ(a.labels, base.labels) << preset << ": the light must not move the layout";
    if (preset == "noon") {
      EXPECT_EQ(a.rgb, base.rgb) << "noon must be today's default light";
      EXPECT_EQ(a.depth, base.depth);
    } else {
      EXPECT_NE(a.rgb, base.rgb) << preset << " should change the colours";
    }
  }
  EXPECT_NE(Simulator(Lit("evening", 3)).RenderFrame(1).rgb, Simulator(Lit("evening", 4)).RenderFrame(1).rgb);
}

TEST(SimLighting, EveningIsDarkerAndWarmerWithLongerShadows) {
  const Simulator noon(Lit("noon")), evening(Lit("evening"));
  const ImageStats n = StatsOf(noon), e = StatsOf(evening);
  EXPECT_LT(e.mean, 0.8 * n.mean) << "evening mean brightness " << e.mean << " vs noon " << n.mean;
  EXPECT_GT(e.red_blue, 1.2 * n.red_blue) << "evening light should be warmer (R/B)";
  const double sun_elevation = std::asin(evening.world().lighting().sun_direction.normalized().z()) * 180 / M_PI;
  EXPECT_GE(sun_elevation, 7.9);
  EXPECT_LE(sun_elevation, 14.1);
  const GroundLight gn = GroundLightOf(noon, nullptr, nullptr), ge = GroundLightOf(evening, nullptr, nullptr);
  EXPECT_GT(gn.shadow_fraction, 0.005) << "the park has trees that cast shadows at noon";
  EXPECT_GT(ge.shadow_fraction, 1.5 * gn.shadow_fraction) << "a low sun casts longer shadows";
}

TEST(SimLighting, OvercastHasNoHardShadowEdges) {
  const Simulator noon(Lit("noon")), overcast(Lit("overcast"));
  std::vector<bool> shadowed;
  const GroundLight gn = GroundLightOf(noon, nullptr, &shadowed);
  ASSERT_GT(gn.shadow_fraction, 0.005);
  EXPECT_LT(gn.shadow_to_lit, 0.7) << "at noon cast shadows are clearly darker";
  // The same ground points under an overcast sky: as bright as their neighbours.
  const GroundLight go = GroundLightOf(overcast, &shadowed, nullptr);
  EXPECT_EQ(overcast.world().lighting().sun, 0.0);
  EXPECT_EQ(go.shadow_fraction, 0.0);
  EXPECT_NEAR(go.shadow_to_lit, 1.0, 0.1) << "noon's shadows must be gone under an overcast sky";
}

TEST(SimLighting, WetIsDarkerAndAutumnTurnsTheGrassYellow) {
  const ImageStats n = StatsOf(Simulator(Lit("noon"))), w = StatsOf(Simulator(Lit("wet"))),
                   a = StatsOf(Simulator(Lit("autumn")));
  EXPECT_LT(w.mean, 0.85 * n.mean) << "wet surfaces are darker";
  EXPECT_LT(a.green_red, 0.8 * n.green_red) << "autumn grass: less green against red";
  EXPECT_NEAR(a.red_blue, n.red_blue, 0.5 * n.red_blue);
  // Explicit fields override the preset.
  SimOptions o = Lit("wet");
  o.mutable_world()->mutable_lighting()->set_wetness(0.0);
  EXPECT_EQ(Simulator(o).RenderFrame(1).rgb, Simulator(Lit("noon")).RenderFrame(1).rgb);
}

TEST(SimLighting, BadPresetsAreRefused) {
  try {
    Simulator s(Lit("dusk"));
    FAIL() << "an unknown preset must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown lighting preset 'dusk'"), std::string::npos) << e.what();
  }
  SimOptions lab = Small("lab", 1, 1);
  lab.mutable_world()->mutable_lighting()->set_preset("evening");
  EXPECT_THROW(Simulator s(lab), std::invalid_argument);
}
