// Per-frame colour normalisation of the semantic octree (OctreeOptions.colour_normalisation):
// a frame tinted and darkened by known gains gives the block colours of the untinted frame,
// mode NONE changes nothing, and inconsistent options are refused with the field named.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "terrain/octree/semantic_map.h"

namespace terrain {
namespace octree {
namespace {

constexpr int kWidth = 160;
constexpr int kHeight = 120;
constexpr int kTile = 10;  // [px] edge of a patch of one colour

// A camera 1.2 m above the floor z = 0, looking straight down; the floor is a mosaic of
// seeded colour patches (greens, browns and greys, as a terrain is) with a few bright ones.
RgbdFrame FloorFrame() {
  RgbdFrame f;
  f.camera.fx = f.camera.fy = 120.0;
  f.camera.cx = (kWidth - 1) / 2.0;
  f.camera.cy = (kHeight - 1) / 2.0;
  f.camera.width = kWidth;
  f.camera.height = kHeight;
  f.camera.depth_scale = 1000.0;
  f.tracked = true;
  f.camera_to_map.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();  // optical axis -z
  f.camera_to_map.translation() = Eigen::Vector3d(0.0, 0.0, 1.2);
  f.depth = cv::Mat(kHeight, kWidth, CV_16UC1, cv::Scalar(1200));
  f.rgb = cv::Mat(kHeight, kWidth, CV_8UC3);
  std::mt19937_64 rng(23);
  const std::array<std::array<int, 3>, 6> palette{{
      {{70, 140, 50}}, {{110, 90, 60}}, {{130, 130, 125}}, {{90, 160, 80}}, {{200, 190, 170}}, {{60, 70, 75}}}};
  std::uniform_int_distribution<size_t> pick(0, palette.size() - 1);
  std::uniform_int_distribution<int> jitter(-12, 12);
  for (int ty = 0; ty < kHeight; ty += kTile) {
    for (int tx = 0; tx < kWidth; tx += kTile) {
      const auto& base = palette[pick(rng)];
      for (int v = ty; v < ty + kTile; ++v)
        for (int u = tx; u < tx + kTile; ++u) {
          cv::Vec3b& c = f.rgb.at<cv::Vec3b>(v, u);
          for (int k = 0; k < 3; ++k) c[k] = static_cast<uint8_t>(std::clamp(base[static_cast<size_t>(k)] + jitter(rng), 0, 255));
        }
    }
  }
  return f;
}

// `frame` under another light: each channel multiplied by its gain, rounded, clipped at 255.
RgbdFrame Tinted(const RgbdFrame& frame, const std::array<double, 3>& gain) {
  RgbdFrame t = frame;
  t.rgb = frame.rgb.clone();
  for (int v = 0; v < t.rgb.rows; ++v)
    for (int u = 0; u < t.rgb.cols; ++u) {
      cv::Vec3b& c = t.rgb.at<cv::Vec3b>(v, u);
      for (int k = 0; k < 3; ++k) c[k] = static_cast<uint8_t>(std::min(255L, std::lround(c[k] * gain[static_cast<size_t>(k)])));
    }
  return t;
}

// The frame's points in the map frame, as IntegratePointCloud takes them.
PointCloud CloudOf(const RgbdFrame& f) {
  PointCloud cloud;
  cloud.origin = f.camera_to_map.translation();
  for (int v = 0; v < f.rgb.rows; ++v)
    for (int u = 0; u < f.rgb.cols; ++u) {
      const double z = f.depth.at<uint16_t>(v, u) / f.camera.depth_scale;
      const Eigen::Vector3d pc((u - f.camera.cx) / f.camera.fx * z, (v - f.camera.cy) / f.camera.fy * z, z);
      cloud.points.push_back((f.camera_to_map * pc).cast<float>());
      const cv::Vec3b& c = f.rgb.at<cv::Vec3b>(v, u);
      cloud.colours.push_back({{c[0], c[1], c[2]}});
    }
  return cloud;
}

OctreeOptions Options(ColourNormalisationOptions::Mode mode) {
  OctreeOptions o;
  o.set_resolution(0.02);
  o.set_block_size_voxels(6);
  o.mutable_colour_normalisation()->set_mode(mode);
  return o;
}

// Block key -> features of every block of the map.
std::map<BlockKey, BlockFeatures> Blocks(SemanticMap& map) {
  map.SetGroundPlane(Plane{Eigen::Vector3d::UnitZ(), 0.0});
  std::map<BlockKey, BlockFeatures> out;
  for (const RegionKey& r : map.AllRegions())
    for (const BlockFeatures& b : map.ExtractRegion(r).blocks) out[b.key] = b;
  return out;
}

// Largest difference of a block's mean colour channel [8-bit value] between two maps of the
// same blocks.
double MaxColourDifference(const std::map<BlockKey, BlockFeatures>& a,
                           const std::map<BlockKey, BlockFeatures>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0.0;
  for (const auto& [key, fa] : a) {
    const auto it = b.find(key);
    if (it == b.end()) {
      ADD_FAILURE() << "block missing";
      continue;
    }
    for (size_t k = 0; k < 3; ++k)
      worst = std::max(worst, std::abs(static_cast<double>(fa.mean_rgb[k]) - it->second.mean_rgb[k]));
  }
  return worst;
}

const std::array<double, 3> kEvening{{0.78, 0.55, 0.36}};  // warm and about half the light

TEST(ColourNormalisation, ATintedDarkenedFrameGivesTheBlockColoursOfTheUntintedFrame) {
  const RgbdFrame frame = FloorFrame();
  const RgbdFrame tinted = Tinted(frame, kEvening);
  for (const auto mode : {ColourNormalisationOptions::GRAY_WORLD, ColourNormalisationOptions::GEOMETRIC})
  for (const bool cloud : {false, true}) {
    SCOPED_TRACE(std::string(cloud ? "IntegratePointCloud " : "IntegrateFrame ") + ColourNormalisationOptions::Mode_Name(mode));
    const auto integrate = [&](SemanticMap& map, const RgbdFrame& f) {
      ASSERT_EQ(cloud ? map.IntegratePointCloud(CloudOf(f)) : map.IntegrateFrame(f), FrameStatus::kIntegrated);
    };
    // Without normalisation the tint is in every block (the test can fail).
    SemanticMap raw(Options(ColourNormalisationOptions::NONE)), raw_tinted(Options(ColourNormalisationOptions::NONE));
    integrate(raw, frame);
    integrate(raw_tinted, tinted);
    const auto raw_blocks = Blocks(raw);
    ASSERT_GT(raw_blocks.size(), 100u);
    EXPECT_GT(MaxColourDifference(raw_blocks, Blocks(raw_tinted)), 60.0);

    SemanticMap plain(Options(mode));
    SemanticMap evening(Options(mode));
    integrate(plain, frame);
    integrate(evening, tinted);
    // The gains of the two frames differ by the tint.
    for (size_t k = 0; k < 3; ++k) {
      EXPECT_NEAR(evening.stats().last_colour_gains[k] / plain.stats().last_colour_gains[k],
                  1.0 / kEvening[k], 0.02 / kEvening[k]);
    }
    const auto a = Blocks(plain), b = Blocks(evening);
    // Within the 8-bit rounding of the tinted frame (up to 0.5 / 0.36 of a value in blue).
    EXPECT_LT(MaxColourDifference(a, b), 2.5);
    for (const auto& [key, fa] : a) {
      const BlockFeatures& fb = b.at(key);
      EXPECT_NEAR(fa.mean_saturation, fb.mean_saturation, 0.02);
      EXPECT_NEAR(fa.mean_hue, fb.mean_hue, 0.01);
      EXPECT_EQ(fa.point_count, fb.point_count);
    }
  }
}

// The frame's green patches in shadow (x 0.3), the rest lit, all under the tint: the white
// balance of GEOMETRIC (the ratios of its gains) is the untinted frame's divided by the tint,
// whatever the shadows; GRAY_WORLD's arithmetic means weigh the lit patches more and miss it.
TEST(ColourNormalisation, GeometricWhiteBalanceDoesNotDependOnWhereTheShadowsFall) {
  const RgbdFrame frame = FloorFrame();
  RgbdFrame shaded = Tinted(frame, kEvening);
  for (int v = 0; v < kHeight; ++v)
    for (int u = 0; u < kWidth; ++u) {
      const cv::Vec3b o = frame.rgb.at<cv::Vec3b>(v, u);
      if (o[1] < o[0] + 40) continue;  // not a green patch
      cv::Vec3b& c = shaded.rgb.at<cv::Vec3b>(v, u);
      for (int k = 0; k < 3; ++k) c[k] = static_cast<uint8_t>(std::lround(0.3 * o[k] * kEvening[static_cast<size_t>(k)]));
    }
  const auto balance_error = [&](ColourNormalisationOptions::Mode mode) {
    OctreeOptions o = Options(mode);
    o.mutable_colour_normalisation()->set_trim_fraction(0.0);  // the trimming is not the point here
    o.mutable_colour_normalisation()->set_max_gain(20.0);      // nor the clamping
    SemanticMap lit(o), dusk(o);
    EXPECT_EQ(lit.IntegrateFrame(frame), FrameStatus::kIntegrated);
    EXPECT_EQ(dusk.IntegrateFrame(shaded), FrameStatus::kIntegrated);
    const auto& a = lit.stats().last_colour_gains;
    const auto& b = dusk.stats().last_colour_gains;
    double worst = 0.0;  // relative error of the red / green and blue / green gain ratios
    for (size_t k : {size_t{0}, size_t{2}}) {
      const double want = (a[k] / a[1]) * (kEvening[1] / kEvening[k]);
      worst = std::max(worst, std::abs((b[k] / b[1]) / want - 1.0));
    }
    return worst;
  };
  const double geometric = balance_error(ColourNormalisationOptions::GEOMETRIC);
  const double arithmetic = balance_error(ColourNormalisationOptions::GRAY_WORLD);
  EXPECT_LT(geometric, 0.03);
  EXPECT_GT(arithmetic, 0.05);
}

TEST(ColourNormalisation, ExposureRemovesBrightnessButKeepsTheTint) {
  const RgbdFrame frame = FloorFrame();
  SemanticMap plain(Options(ColourNormalisationOptions::EXPOSURE));
  SemanticMap darker(Options(ColourNormalisationOptions::EXPOSURE));
  SemanticMap tinted(Options(ColourNormalisationOptions::EXPOSURE));
  ASSERT_EQ(plain.IntegrateFrame(frame), FrameStatus::kIntegrated);
  ASSERT_EQ(darker.IntegrateFrame(Tinted(frame, {{0.5, 0.5, 0.5}})), FrameStatus::kIntegrated);
  ASSERT_EQ(tinted.IntegrateFrame(Tinted(frame, kEvening)), FrameStatus::kIntegrated);
  const auto gains = darker.stats().last_colour_gains;
  EXPECT_EQ(gains[0], gains[1]);
  EXPECT_EQ(gains[1], gains[2]);
  EXPECT_LT(MaxColourDifference(Blocks(plain), Blocks(darker)), 2.5);
  EXPECT_GT(MaxColourDifference(Blocks(plain), Blocks(tinted)), 20.0);
}

TEST(ColourNormalisation, NoneChangesNothingWhateverTheOtherFields) {
  const RgbdFrame frame = Tinted(FloorFrame(), kEvening);
  SemanticMap defaults(Options(ColourNormalisationOptions::NONE));
  OctreeOptions o = Options(ColourNormalisationOptions::NONE);
  o.mutable_colour_normalisation()->set_target(200);
  o.mutable_colour_normalisation()->set_trim_fraction(0.3);
  o.mutable_colour_normalisation()->set_max_gain(50);
  SemanticMap none(o);
  SemanticMap gray(Options(ColourNormalisationOptions::GRAY_WORLD));
  for (SemanticMap* map : {&defaults, &none, &gray}) {
    ASSERT_EQ(map->IntegrateFrame(frame), FrameStatus::kIntegrated);
    ASSERT_EQ(map->IntegratePointCloud(CloudOf(FloorFrame())), FrameStatus::kIntegrated);
  }
  EXPECT_EQ(none.ContentDigest(), defaults.ContentDigest());
  EXPECT_NE(gray.ContentDigest(), defaults.ContentDigest());
  EXPECT_EQ(none.stats().last_colour_gains, (std::array<double, 3>{{1.0, 1.0, 1.0}}));
}

TEST(ColourNormalisation, GainsAreClampedAndSmallFramesKeepTheirColours) {
  RgbdFrame dark = FloorFrame();
  dark.rgb.setTo(cv::Scalar(2, 40, 200));
  OctreeOptions o = Options(ColourNormalisationOptions::GRAY_WORLD);
  o.mutable_colour_normalisation()->set_min_gain(0.5);
  o.mutable_colour_normalisation()->set_max_gain(3.0);
  SemanticMap map(o);
  ASSERT_EQ(map.IntegrateFrame(dark), FrameStatus::kIntegrated);
  const auto g = map.stats().last_colour_gains;
  EXPECT_DOUBLE_EQ(g[0], 3.0);          // 80 / 2 clamped
  EXPECT_DOUBLE_EQ(g[1], 80.0 / 40.0);  // within the bounds
  EXPECT_DOUBLE_EQ(g[2], 0.5);          // 80 / 200 clamped

  // Fewer points than min_points: gains 1.
  o.mutable_colour_normalisation()->set_min_points(kWidth * kHeight + 1);
  SemanticMap small(o);
  ASSERT_EQ(small.IntegrateFrame(dark), FrameStatus::kIntegrated);
  EXPECT_EQ(small.stats().last_colour_gains, (std::array<double, 3>{{1.0, 1.0, 1.0}}));
}

TEST(ColourNormalisation, InconsistentOptionsAreRefusedNamingTheField) {
  const auto message = [](const ColourNormalisationOptions& c) -> std::string {
    OctreeOptions o;
    *o.mutable_colour_normalisation() = c;
    try {
      SemanticMap map(o);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "accepted";
  };
  ColourNormalisationOptions c;
  c.set_mode(ColourNormalisationOptions::GRAY_WORLD);
  EXPECT_EQ(message(c), "accepted");
  ColourNormalisationOptions bad = c;
  bad.set_trim_fraction(0.5);
  EXPECT_EQ(message(bad), "octree: colour_normalisation.trim_fraction must be in [0, 0.5), is 0.500000");
  bad = c;
  bad.set_min_gain(1.5);
  EXPECT_EQ(message(bad),
            "octree: colour_normalisation needs 0 < min_gain <= 1 <= max_gain (finite), has min_gain "
            "1.500000, max_gain 12.000000");
  bad = c;
  bad.set_max_gain(0.8);
  EXPECT_NE(message(bad).find("min_gain <= 1 <= max_gain"), std::string::npos);
  bad = c;
  bad.set_target(0.0);
  EXPECT_EQ(message(bad), "octree: colour_normalisation.target must be in [1, 254] (8-bit colour value), is 0.000000");
  bad = c;
  bad.set_min_points(0);
  EXPECT_EQ(message(bad), "octree: colour_normalisation.min_points must be >= 1, is 0");
  // Checked whatever the mode: a config that switches the mode on later must not fail then.
  bad.set_mode(ColourNormalisationOptions::NONE);
  EXPECT_EQ(message(bad), "octree: colour_normalisation.min_points must be >= 1, is 0");
}

}  // namespace
}  // namespace octree
}  // namespace terrain
