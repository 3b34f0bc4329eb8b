// Map pictures: layout sizes, legend colours, colour bar, unknown cells, overlays,
// determinism, PNG output.
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "terrain/classes/catalogue.h"
#include "terrain/render/render.h"

namespace fs = std::filesystem;
using terrain::classes::Catalogue;
using terrain::render::MapGeometry;
using terrain::render::RenderOptions;
using terrain::render::Rendering;

namespace {

cv::Vec3b Bgr(const cv::Scalar& s) {
  return cv::Vec3b(static_cast<uint8_t>(s[0]), static_cast<uint8_t>(s[1]), static_cast<uint8_t>(s[2]));
}

cv::Vec3b PixelAt(const cv::Mat& image, const cv::Rect& r) {
  return image.at<cv::Vec3b>(r.y + r.height / 2, r.x + r.width / 2);
}

RenderOptions Fixed(double ppc) {
  RenderOptions o;
  o.pixels_per_cell = ppc;
  return o;
}

cv::Mat ClassIds(int rows, int cols) {
  cv::Mat ids(rows, cols, CV_8UC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) ids.at<uint8_t>(r, c) = static_cast<uint8_t>((c / 5) % 8);
  ids(cv::Rect(0, 0, 5, 5)).setTo(255);
  return ids;
}

cv::Mat Ramp(int rows, int cols) {
  cv::Mat h(rows, cols, CV_32FC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) h.at<float>(r, c) = 0.01f * c + 0.005f * r;
  h.at<float>(rows - 1, cols - 1) = std::numeric_limits<float>::quiet_NaN();
  return h;
}

}  // namespace

TEST(Render, ClassMapSizeLegendAndCells) {
  const Catalogue& cat = Catalogue::Outdoor();
  const MapGeometry geo{-1.0, 2.0, 0.09};
  const Rendering r = terrain::render::RenderClassMap(ClassIds(30, 40), geo, cat, Fixed(4));
  // width = margin + map + margin + panel; height = max(margin + map + scale bar, panel + margin)
  EXPECT_EQ(r.image.cols, 16 + 160 + 16 + 190);
  EXPECT_EQ(r.image.rows, std::max(16 + 120 + 40, 9 * 20 + 16));
  EXPECT_EQ(r.image.type(), CV_8UC3);
  EXPECT_EQ(r.map_area, cv::Rect(16, 16, 160, 120));

  ASSERT_EQ(r.legend.size(), cat.size() + 1);
  for (const auto& info : cat.classes()) {
    const auto& e = r.legend[info.id];
    EXPECT_EQ(e.label, info.name);
    const cv::Vec3b expected(info.colour[2], info.colour[1], info.colour[0]);  // RGB -> BGR
    EXPECT_EQ(PixelAt(r.image, e.swatch), expected) << info.name;
  }
  EXPECT_EQ(r.legend.back().label, "unknown");
  EXPECT_EQ(PixelAt(r.image, r.legend.back().swatch), cv::Vec3b(64, 64, 64));

  // Cell (row 10, col 12) is class 2 (trees); the unknown corner is dark grey.
  const cv::Vec3b trees(cat.at(2).colour[2], cat.at(2).colour[1], cat.at(2).colour[0]);
  EXPECT_EQ(r.image.at<cv::Vec3b>(16 + 10 * 4 + 2, 16 + 12 * 4 + 2), trees);
  EXPECT_EQ(r.image.at<cv::Vec3b>(16 + 2 * 4 + 1, 16 + 2 * 4 + 1), cv::Vec3b(64, 64, 64));

  // Map -> pixel: the lower-left corner of the map is the lower-left of the map area.
  const cv::Point2d ll = r.ToPixel(-1.0, 2.0);
  EXPECT_DOUBLE_EQ(ll.x, 16.0);
  EXPECT_DOUBLE_EQ(ll.y, 16.0 + 120.0);
}

TEST(Render, ElevationColourBarUnknownAndDeterminism) {
  const MapGeometry geo{0.0, 0.0, 0.015};
  const cv::Mat h = Ramp(50, 80);
  const Rendering a = terrain::render::RenderElevation(h, geo, Fixed(3));
  const Rendering b = terrain::render::RenderElevation(h, geo, Fixed(3));
  ASSERT_EQ(a.image.size(), b.image.size());
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.image.cols, 16 + 240 + 16 + 190);
  EXPECT_GE(a.image.rows, 16 + 150 + 40);
  // NaN cell (last row, last col) is drawn dark grey.
  EXPECT_EQ(a.image.at<cv::Vec3b>(16 + 49 * 3 + 1, 16 + 79 * 3 + 1), cv::Vec3b(64, 64, 64));
  // The highest known cell (row 0, col 79) has the top colour of the colormap and of the bar.
  cv::Mat top(1, 1, CV_8UC1, cv::Scalar(255)), top_bgr;
  cv::applyColorMap(top, top_bgr, cv::COLORMAP_TURBO);
  const cv::Vec3b top_colour = top_bgr.at<cv::Vec3b>(0, 0);
  // The bar starts 20 px below the panel top, at the panel's left edge.
  const int bar_x = 16 + 240 + 16 + 10, bar_y = 16 + 20;
  EXPECT_EQ(a.image.at<cv::Vec3b>(bar_y, bar_x), top_colour);
  cv::Mat low(1, 1, CV_8UC1, cv::Scalar(0)), low_bgr;
  cv::applyColorMap(low, low_bgr, cv::COLORMAP_TURBO);
  EXPECT_EQ(a.image.at<cv::Vec3b>(16 + 1, 16 + 1), [&] {
    // cell (0, 0): value 0.005*0 + 0 ... row 0 col 0 = 0.0 -> the lowest colour
    return low_bgr.at<cv::Vec3b>(0, 0);
  }());

  RenderOptions shaded = Fixed(3);
  shaded.hillshade = true;
  const Rendering s = terrain::render::RenderElevation(h, geo, shaded);
  EXPECT_EQ(s.image.size(), a.image.size());
  EXPECT_GT(cv::norm(s.image(s.map_area), a.image(a.map_area), cv::NORM_L1), 0.0);
}

TEST(Render, ScalarMapAndAutoScale) {
  cv::Mat sv(1000, 2000, CV_32FC1, cv::Scalar(0.2f));
  RenderOptions o;  // auto: longer side 1200 px
  o.min_value = 0.0;
  o.max_value = 1.0;
  const Rendering r = terrain::render::RenderScalarMap(sv, MapGeometry{0, 0, 0.015},
                                                       "spherical variance", "", o);
  EXPECT_EQ(r.map_area.width, 1200);
  EXPECT_EQ(r.map_area.height, 600);
  EXPECT_NEAR(r.pixels_per_cell, 0.6, 1e-12);
  EXPECT_THROW(terrain::render::RenderScalarMap(cv::Mat(), MapGeometry{0, 0, 0.1}, "x", "", o),
               std::invalid_argument);
}

TEST(Render, PathsFootholdsLegendAndPng) {
  const Catalogue& cat = Catalogue::Indoor();
  Rendering r = terrain::render::RenderClassMap(ClassIds(40, 40), MapGeometry{0, 0, 0.05}, cat, Fixed(5));
  const size_t before = r.legend.size();
  terrain::render::Path p1{{{0.2, 0.2}, {1.0, 0.2}, {1.0, 1.5}}, "A*", true};
  terrain::render::Path p2{{{0.3, 1.8}, {1.8, 1.8}, {1.8, 0.3}}, "", true};
  terrain::render::DrawPaths(r, {p1, p2});
  terrain::render::DrawFootholds(r, {{0.5, 0.5}, {0.6, 0.55}});
  ASSERT_EQ(r.legend.size(), before + 3);
  EXPECT_EQ(r.legend[before].label, "A*");
  EXPECT_EQ(r.legend[before + 1].label, "path 2");
  EXPECT_EQ(r.legend[before + 2].label, "footholds");
  EXPECT_NE(Bgr(terrain::render::PathColour(0)), Bgr(terrain::render::PathColour(1)));
  EXPECT_EQ(PixelAt(r.image, r.legend[before].swatch), Bgr(terrain::render::PathColour(0)));
  EXPECT_EQ(PixelAt(r.image, r.legend[before + 1].swatch), Bgr(terrain::render::PathColour(1)));
  // Goal markers: filled squares in the path colour.
  const cv::Point2d g1 = r.ToPixel(1.0, 1.5), g2 = r.ToPixel(1.8, 0.3);
  EXPECT_EQ(r.image.at<cv::Vec3b>(static_cast<int>(std::lround(g1.y)) + 2, static_cast<int>(std::lround(g1.x)) + 2),
            Bgr(terrain::render::PathColour(0)));
  EXPECT_EQ(r.image.at<cv::Vec3b>(static_cast<int>(std::lround(g2.y)) + 2, static_cast<int>(std::lround(g2.x)) + 2),
            Bgr(terrain::render::PathColour(1)));
  // Every legend swatch is inside the image (the panel grows when needed).
  for (const auto& e : r.legend) {
    EXPECT_TRUE((e.swatch & cv::Rect(0, 0, r.image.cols, r.image.rows)) == e.swatch) << e.label;
  }

  const fs::path dir = fs::temp_directory_path() / "terrain_render_test";
  fs::create_directories(dir);
  const std::string png = (dir / "paths.png").string();
  terrain::render::WritePng(png, r.image);
  const cv::Mat back = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(back.size(), r.image.size());
  EXPECT_EQ(cv::norm(back, r.image, cv::NORM_INF), 0.0);
  EXPECT_THROW(terrain::render::WritePng((dir / "no_such_dir" / "x.png").string(), r.image),
               std::runtime_error);
  fs::remove_all(dir);
}
