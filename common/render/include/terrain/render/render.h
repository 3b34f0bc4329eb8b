#pragma once
// Pictures of grid maps (paper Figs. 4, 14, 16): class map with a legend, elevation map with a
// colour bar in metres, spherical-variance map, optional hillshade, and overlays of paths,
// start / goal markers and footholds, with a scale bar in metres. OpenCV only; the output is
// deterministic (same input and options -> same pixels).
//
// Input layers are cv::Mat rasters in picture order: row 0 = the row of largest y, column 0 =
// smallest x (the raster exchange layout), with the lower-left corner and cell size in
// MapGeometry. Heights / scalars are CV_32FC1 with NaN = unknown; class ids CV_8UC1 with
// 255 = unknown.
//
// Layout of every image (sizes in px):
//   width  = margin + map_width + margin + panel_width
//   height = max(margin + map_height + scale_bar_height, panel content height + margin)
//   map_width = round(cols * pixels_per_cell), map_height = round(rows * pixels_per_cell)
// The map is drawn at (margin, margin); the legend / colour bar panel is on the right; the
// scale bar is under the map. When the panel needs more room (a long colour bar, legend
// entries added by DrawPaths / DrawFootholds) the image grows downwards with white rows.
// Background white; unknown cells dark grey (64, 64, 64). Class maps: panel content height
// = title (24 px, if any) + 20 px per legend entry (classes + "unknown").
#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "terrain/classes/catalogue.h"

namespace terrain {
namespace render {

struct MapGeometry {
  double origin_x = 0.0;    // lower-left corner of the lower-left cell [m]
  double origin_y = 0.0;    // [m]
  double resolution = 0.0;  // cell edge [m]
};

struct RenderOptions {
  // Pixels per map cell; <= 0: chosen so that the longer map side is max_map_size_px
  // (at most 1 px per cell when the map is larger, nearest / area resampling).
  double pixels_per_cell = 0.0;   // [px]
  int max_map_size_px = 1200;     // [px]
  int margin = 16;                // [px]
  int panel_width = 190;          // [px]
  int scale_bar_height = 40;      // [px]
  int colormap = 20;              // cv::ColormapTypes; 20 = cv::COLORMAP_TURBO
  // Elevation range of the colour scale [m]; min >= max: the data's range.
  double min_value = 0.0;
  double max_value = 0.0;
  bool hillshade = false;         // multiply the elevation colours by a hillshade
  double hillshade_azimuth = 5.497787143782138;  // light direction, from +x CCW [rad] (NW)
  double hillshade_altitude = 0.7853981633974483; // light elevation [rad]
  std::string title;              // drawn at the top of the panel when not empty
};

// Where a legend entry was drawn (tests and callers that annotate further).
struct LegendEntry {
  std::string label;
  cv::Rect swatch;     // [px] in the image
  cv::Scalar colour;   // BGR
};

// A rendered picture and its map-to-pixel transform, for overlays.
struct Rendering {
  cv::Mat image;                    // CV_8UC3, BGR
  MapGeometry geometry;
  int rows = 0;                     // map cells along y
  int cols = 0;                     // map cells along x
  double pixels_per_cell = 1.0;     // [px]
  cv::Rect map_area;                // [px]
  std::vector<LegendEntry> legend;
  int panel_cursor_y = 0;           // first free panel row [px] (for further legends)
  // Pixel position (sub-pixel) of a map point (x, y) [m].
  cv::Point2d ToPixel(double x, double y) const;
};

// Class map: one fixed colour per class of the catalogue, unknown dark grey, legend of all
// class names plus "unknown". class_ids: CV_8UC1; ids outside the catalogue drawn as unknown.
Rendering RenderClassMap(const cv::Mat& class_ids, const MapGeometry& geometry,
                         const classes::Catalogue& catalogue,
                         const RenderOptions& options = RenderOptions());

// Elevation map: heights (CV_32FC1) through the colormap, colour bar labelled in metres,
// optional hillshade.
Rendering RenderElevation(const cv::Mat& heights, const MapGeometry& geometry,
                          const RenderOptions& options = RenderOptions());

// Any scalar map (e.g. spherical variance, options.min/max_value = 0 / 1), colour bar
// labelled "<label>" with values printed with `unit` ("" for dimensionless).
Rendering RenderScalarMap(const cv::Mat& values, const MapGeometry& geometry,
                          const std::string& label, const std::string& unit,
                          const RenderOptions& options = RenderOptions());

struct Path {
  std::vector<std::array<double, 2>> points;  // [x, y] [m]
  std::string label;                          // legend text ("path 1" etc. when empty)
  bool mark_start_goal = true;                // start: filled circle, goal: filled square
};

// Draws the paths as polylines, each in its own colour (fixed palette, cycled), with start /
// goal markers, and appends a legend entry per path to the panel.
void DrawPaths(Rendering& rendering, const std::vector<Path>& paths, int thickness = 2);
// Draws points [x, y] [m] as small circles (footholds); adds one legend entry if `label` is
// not empty.
void DrawFootholds(Rendering& rendering, const std::vector<std::array<double, 2>>& points,
                   const cv::Scalar& colour_bgr = cv::Scalar(255, 0, 255),
                   const std::string& label = "footholds");

// Colour of the i-th path (BGR).
cv::Scalar PathColour(size_t i);
// BGR colour of a class (catalogue RGB swapped); unknown / outside: dark grey.
cv::Scalar ClassColour(const classes::Catalogue& catalogue, uint8_t id);
// Writes a PNG; throws std::runtime_error naming the file on failure.
void WritePng(const std::string& path, const cv::Mat& image);

}  // namespace render
}  // namespace terrain
