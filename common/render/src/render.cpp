#include "terrain/render/render.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace terrain {
namespace render {
namespace {

const cv::Scalar kUnknownColour(64, 64, 64);
const cv::Scalar kBackground(255, 255, 255);
const cv::Scalar kText(0, 0, 0);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.42;
constexpr int kSwatch = 14;       // legend swatch edge [px]
constexpr int kRowHeight = 20;    // legend row pitch [px]
constexpr int kTitleHeight = 24;  // [px]
constexpr int kColourBarWidth = 20;  // [px]

void CheckLayer(const cv::Mat& m, int type, const MapGeometry& g, const char* what) {
  if (m.empty()) throw std::invalid_argument(std::string(what) + ": empty raster");
  if (m.type() != type) throw std::invalid_argument(std::string(what) + ": wrong raster type");
  if (!(g.resolution > 0.0) || !std::isfinite(g.origin_x) || !std::isfinite(g.origin_y)) {
    throw std::invalid_argument(std::string(what) + ": resolution must be positive and origin finite");
  }
}

double PixelsPerCell(int rows, int cols, const RenderOptions& o) {
  if (o.pixels_per_cell > 0.0) return o.pixels_per_cell;
  const double fit = static_cast<double>(std::max(1, o.max_map_size_px)) / std::max(rows, cols);
  return fit >= 1.0 ? std::floor(fit) : fit;
}

// A rendering with the layout of the header; `panel_height` is the panel's content height.
Rendering MakeCanvas(int rows, int cols, const MapGeometry& g, const RenderOptions& o,
                     int panel_height) {
  Rendering r;
  r.geometry = g;
  r.rows = rows;
  r.cols = cols;
  r.pixels_per_cell = PixelsPerCell(rows, cols, o);
  const int map_w = std::max(1, static_cast<int>(std::lround(cols * r.pixels_per_cell)));
  const int map_h = std::max(1, static_cast<int>(std::lround(rows * r.pixels_per_cell)));
  r.map_area = cv::Rect(o.margin, o.margin, map_w, map_h);
  const int width = o.margin + map_w + o.margin + o.panel_width;
  const int height = std::max(o.margin + map_h + o.scale_bar_height, panel_height + o.margin);
  r.image = cv::Mat(height, width, CV_8UC3, kBackground);
  r.panel_cursor_y = o.margin;
  if (!o.title.empty()) {
    cv::putText(r.image, o.title, cv::Point(o.margin + map_w + o.margin, o.margin + 12), kFont,
                0.5, kText, 1, cv::LINE_8);
    r.panel_cursor_y += kTitleHeight;
  }
  return r;
}

int PanelX(const Rendering& r) { return r.map_area.x + r.map_area.width + r.map_area.x; }

// Places a cell-resolution BGR picture into the map area.
void BlitMap(Rendering& r, const cv::Mat& cells_bgr, bool continuous) {
  cv::Mat scaled;
  const int interp = (r.pixels_per_cell < 1.0 && continuous) ? cv::INTER_AREA : cv::INTER_NEAREST;
  cv::resize(cells_bgr, scaled, r.map_area.size(), 0, 0, interp);
  scaled.copyTo(r.image(r.map_area));
  cv::rectangle(r.image, r.map_area, cv::Scalar(0, 0, 0), 1, cv::LINE_8);
}

void AddLegendEntry(Rendering& r, const std::string& label, const cv::Scalar& colour) {
  const int needed = r.panel_cursor_y + kRowHeight;
  if (needed > r.image.rows) {
    cv::copyMakeBorder(r.image, r.image, 0, needed - r.image.rows + r.map_area.y, 0, 0,
                       cv::BORDER_CONSTANT, kBackground);
  }
  const int x = PanelX(r);
  const cv::Rect swatch(x, r.panel_cursor_y, kSwatch, kSwatch);
  cv::rectangle(r.image, swatch, colour, cv::FILLED, cv::LINE_8);
  cv::rectangle(r.image, swatch + cv::Point(-1, -1) + cv::Size(2, 2), cv::Scalar(0, 0, 0), 1,
                cv::LINE_8);
  cv::putText(r.image, label, cv::Point(x + kSwatch + 8, r.panel_cursor_y + kSwatch - 2), kFont,
              kFontScale, kText, 1, cv::LINE_8);
  r.legend.push_back(LegendEntry{label, swatch, colour});
  r.panel_cursor_y += kRowHeight;
}

std::string FormatLength(double metres) {
  char buf[32];
  if (metres >= 1.0) {
    std::snprintf(buf, sizeof buf, "%g m", metres);
  } else if (metres >= 0.01) {
    std::snprintf(buf, sizeof buf, "%g cm", metres * 100.0);
  } else {
    std::snprintf(buf, sizeof buf, "%g mm", metres * 1000.0);
  }
  return buf;
}

void DrawScaleBar(Rendering& r, const RenderOptions& o) {
  const double map_width_m = r.cols * r.geometry.resolution;
  const double target = map_width_m / 5.0;
  const double p = std::pow(10.0, std::floor(std::log10(target)));
  double length = p;
  for (const double m : {2.0, 5.0, 10.0}) {
    if (m * p <= target) length = m * p;
  }
  const int px = std::max(1, static_cast<int>(std::lround(length / r.geometry.resolution * r.pixels_per_cell)));
  const int y = r.map_area.y + r.map_area.height + 10;
  const int x = r.map_area.x;
  cv::rectangle(r.image, cv::Rect(x, y, px, 6), cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_8);
  cv::line(r.image, cv::Point(x, y - 3), cv::Point(x, y + 8), cv::Scalar(0, 0, 0), 1, cv::LINE_8);
  cv::line(r.image, cv::Point(x + px - 1, y - 3), cv::Point(x + px - 1, y + 8), cv::Scalar(0, 0, 0),
           1, cv::LINE_8);
  cv::putText(r.image, FormatLength(length), cv::Point(x + px + 8, y + 7), kFont, kFontScale, kText,
              1, cv::LINE_8);
}

// Scalar values -> 8-bit colormap indices; mask of known cells; range actually used.
void Normalise(const cv::Mat& values, const RenderOptions& o, cv::Mat* index, cv::Mat* known,
               double* lo, double* hi) {
  *known = cv::Mat(values.size(), CV_8UC1, cv::Scalar(0));
  double mn = std::numeric_limits<double>::infinity(), mx = -mn;
  for (int r = 0; r < values.rows; ++r) {
    const float* v = values.ptr<float>(r);
    uint8_t* k = known->ptr<uint8_t>(r);
    for (int c = 0; c < values.cols; ++c) {
      if (!std::isfinite(v[c])) continue;
      k[c] = 255;
      mn = std::min(mn, double(v[c]));
      mx = std::max(mx, double(v[c]));
    }
  }
  if (o.min_value < o.max_value) {
    mn = o.min_value;
    mx = o.max_value;
  } else if (!std::isfinite(mn)) {
    mn = 0.0;
    mx = 1.0;
  }
  if (!(mx > mn)) mx = mn + 1e-3;
  *lo = mn;
  *hi = mx;
  *index = cv::Mat(values.size(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < values.rows; ++r) {
    const float* v = values.ptr<float>(r);
    uint8_t* d = index->ptr<uint8_t>(r);
    for (int c = 0; c < values.cols; ++c) {
      if (!std::isfinite(v[c])) continue;
      const double t = std::min(1.0, std::max(0.0, (v[c] - mn) / (mx - mn)));
      d[c] = static_cast<uint8_t>(std::lround(t * 255.0));
    }
  }
}

void DrawColourBar(Rendering& r, const RenderOptions& o, double lo, double hi,
                   const std::string& label, const std::string& unit) {
  const int x = PanelX(r);
  cv::putText(r.image, label, cv::Point(x, r.panel_cursor_y + 10), kFont, kFontScale, kText, 1,
              cv::LINE_8);
  const int top = r.panel_cursor_y + 20;
  const int bar_h = std::max(120, std::min(400, r.map_area.height - 40));
  const int needed = top + bar_h + 10;
  if (needed > r.image.rows) {
    cv::copyMakeBorder(r.image, r.image, 0, needed - r.image.rows, 0, 0, cv::BORDER_CONSTANT,
                       kBackground);
  }
  cv::Mat ramp(bar_h, 1, CV_8UC1);
  for (int i = 0; i < bar_h; ++i) {
    ramp.at<uint8_t>(i) =
        static_cast<uint8_t>(std::lround(255.0 * (bar_h - 1 - i) / std::max(1, bar_h - 1)));
  }
  cv::Mat ramp_bgr;
  cv::applyColorMap(ramp, ramp_bgr, o.colormap);
  cv::Mat bar;
  cv::resize(ramp_bgr, bar, cv::Size(kColourBarWidth, bar_h), 0, 0, cv::INTER_NEAREST);
  bar.copyTo(r.image(cv::Rect(x, top, kColourBarWidth, bar_h)));
  cv::rectangle(r.image, cv::Rect(x - 1, top - 1, kColourBarWidth + 2, bar_h + 2),
                cv::Scalar(0, 0, 0), 1, cv::LINE_8);
  const double range = hi - lo;
  const int decimals = range >= 10.0 ? 1 : (range >= 0.1 ? 2 : 3);
  constexpr int kTicks = 5;
  for (int t = 0; t < kTicks; ++t) {
    const double frac = static_cast<double>(t) / (kTicks - 1);
    const int y = top + static_cast<int>(std::lround((1.0 - frac) * (bar_h - 1)));
    cv::line(r.image, cv::Point(x + kColourBarWidth, y), cv::Point(x + kColourBarWidth + 4, y),
             cv::Scalar(0, 0, 0), 1, cv::LINE_8);
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.*f%s%s", decimals, lo + frac * range, unit.empty() ? "" : " ",
                  unit.c_str());
    cv::putText(r.image, buf, cv::Point(x + kColourBarWidth + 8, y + 4), kFont, kFontScale, kText,
                1, cv::LINE_8);
  }
  r.panel_cursor_y = top + bar_h + 16;
}

cv::Mat Hillshade(const cv::Mat& heights, double resolution, const RenderOptions& o) {
  cv::Mat shade(heights.size(), CV_32FC1, cv::Scalar(1.0f));
  const double lx = std::cos(o.hillshade_altitude) * std::cos(o.hillshade_azimuth);
  const double ly = std::cos(o.hillshade_altitude) * std::sin(o.hillshade_azimuth);
  const double lz = std::sin(o.hillshade_altitude);
  const auto at = [&](int r, int c, float fallback) {
    if (r < 0 || c < 0 || r >= heights.rows || c >= heights.cols) return fallback;
    const float v = heights.at<float>(r, c);
    return std::isfinite(v) ? v : fallback;
  };
  for (int r = 0; r < heights.rows; ++r) {
    for (int c = 0; c < heights.cols; ++c) {
      const float h = heights.at<float>(r, c);
      if (!std::isfinite(h)) continue;
      const double dzdx = (at(r, c + 1, h) - at(r, c - 1, h)) / (2.0 * resolution);
      const double dzdy = (at(r - 1, c, h) - at(r + 1, c, h)) / (2.0 * resolution);  // row 0 = max y
      const double norm = std::sqrt(dzdx * dzdx + dzdy * dzdy + 1.0);
      const double s = std::max(0.0, (-dzdx * lx - dzdy * ly + lz) / norm);
      shade.at<float>(r, c) = static_cast<float>(0.4 + 0.6 * s / std::max(1e-9, lz));
    }
  }
  return shade;
}

Rendering RenderScalar(const cv::Mat& values, const MapGeometry& g, const std::string& label,
                       const std::string& unit, const RenderOptions& o, bool hillshade) {
  CheckLayer(values, CV_32FC1, g, "render");
  const int bar_h = 0;  // the colour bar grows the canvas itself if needed
  Rendering r = MakeCanvas(values.rows, values.cols, g, o, bar_h);
  cv::Mat index, known;
  double lo, hi;
  Normalise(values, o, &index, &known, &lo, &hi);
  cv::Mat bgr;
  cv::applyColorMap(index, bgr, o.colormap);
  cv::Mat shade;
  if (hillshade) shade = Hillshade(values, g.resolution, o);
  for (int row = 0; row < bgr.rows; ++row) {
    cv::Vec3b* p = bgr.ptr<cv::Vec3b>(row);
    const uint8_t* k = known.ptr<uint8_t>(row);
    for (int c = 0; c < bgr.cols; ++c) {
      if (!k[c]) {
        p[c] = cv::Vec3b(64, 64, 64);
      } else if (hillshade) {
        const float s = std::min(1.0f, shade.at<float>(row, c));
        for (int ch = 0; ch < 3; ++ch) p[c][ch] = cv::saturate_cast<uint8_t>(p[c][ch] * s);
      }
    }
  }
  BlitMap(r, bgr, true);
  DrawColourBar(r, o, lo, hi, label, unit);
  AddLegendEntry(r, "unknown", kUnknownColour);
  DrawScaleBar(r, o);
  return r;
}

}  // namespace

cv::Point2d Rendering::ToPixel(double x, double y) const {
  const double cx = (x - geometry.origin_x) / geometry.resolution;
  const double cy = (y - geometry.origin_y) / geometry.resolution;
  return cv::Point2d(map_area.x + cx * pixels_per_cell, map_area.y + (rows - cy) * pixels_per_cell);
}

cv::Scalar ClassColour(const classes::Catalogue& catalogue, uint8_t id) {
  if (!catalogue.Contains(id)) return kUnknownColour;
  const auto& rgb = catalogue.at(id).colour;
  return cv::Scalar(rgb[2], rgb[1], rgb[0]);
}

cv::Scalar PathColour(size_t i) {
  static const cv::Scalar kPalette[] = {
      cv::Scalar(0, 0, 230),     // red
      cv::Scalar(230, 80, 0),    // blue
      cv::Scalar(220, 0, 220),   // magenta
      cv::Scalar(230, 230, 0),   // cyan
      cv::Scalar(0, 140, 255),   // orange
      cv::Scalar(0, 0, 0),       // black
      cv::Scalar(130, 0, 75),    // indigo
      cv::Scalar(255, 255, 255), // white
  };
  return kPalette[i % (sizeof kPalette / sizeof kPalette[0])];
}

Rendering RenderClassMap(const cv::Mat& class_ids, const MapGeometry& g,
                         const classes::Catalogue& catalogue, const RenderOptions& o) {
  CheckLayer(class_ids, CV_8UC1, g, "RenderClassMap");
  const int panel_h = (o.title.empty() ? 0 : kTitleHeight) +
                      static_cast<int>(catalogue.size() + 1) * kRowHeight;
  Rendering r = MakeCanvas(class_ids.rows, class_ids.cols, g, o, panel_h);
  cv::Vec3b lut[256];
  for (int i = 0; i < 256; ++i) {
    const cv::Scalar s = ClassColour(catalogue, static_cast<uint8_t>(i));
    lut[i] = cv::Vec3b(static_cast<uint8_t>(s[0]), static_cast<uint8_t>(s[1]), static_cast<uint8_t>(s[2]));
  }
  cv::Mat bgr(class_ids.size(), CV_8UC3);
  for (int row = 0; row < class_ids.rows; ++row) {
    const uint8_t* id = class_ids.ptr<uint8_t>(row);
    cv::Vec3b* p = bgr.ptr<cv::Vec3b>(row);
    for (int c = 0; c < class_ids.cols; ++c) p[c] = lut[id[c]];
  }
  BlitMap(r, bgr, false);
  for (const auto& info : catalogue.classes()) AddLegendEntry(r, info.name, ClassColour(catalogue, info.id));
  AddLegendEntry(r, "unknown", kUnknownColour);
  DrawScaleBar(r, o);
  return r;
}

Rendering RenderElevation(const cv::Mat& heights, const MapGeometry& g, const RenderOptions& o) {
  return RenderScalar(heights, g, "elevation", "m", o, o.hillshade);
}

Rendering RenderScalarMap(const cv::Mat& values, const MapGeometry& g, const std::string& label,
                          const std::string& unit, const RenderOptions& o) {
  return RenderScalar(values, g, label, unit, o, false);
}

void DrawPaths(Rendering& r, const std::vector<Path>& paths, int thickness) {
  for (size_t i = 0; i < paths.size(); ++i) {
    const Path& path = paths[i];
    const cv::Scalar colour = PathColour(i);
    std::vector<cv::Point> px;
    px.reserve(path.points.size());
    for (const auto& p : path.points) {
      if (!std::isfinite(p[0]) || !std::isfinite(p[1])) {
        throw std::invalid_argument("DrawPaths: path " + std::to_string(i) + " has a non-finite point");
      }
      const cv::Point2d q = r.ToPixel(p[0], p[1]);
      px.emplace_back(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
    }
    if (px.size() >= 2) cv::polylines(r.image, px, false, colour, thickness, cv::LINE_AA);
    if (path.mark_start_goal && !px.empty()) {
      const int rad = std::max(4, thickness + 3);
      cv::circle(r.image, px.front(), rad, colour, cv::FILLED, cv::LINE_AA);
      cv::circle(r.image, px.front(), rad, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      const cv::Rect goal(px.back().x - rad, px.back().y - rad, 2 * rad + 1, 2 * rad + 1);
      cv::rectangle(r.image, goal, colour, cv::FILLED, cv::LINE_8);
      cv::rectangle(r.image, goal, cv::Scalar(0, 0, 0), 1, cv::LINE_8);
    }
    AddLegendEntry(r, path.label.empty() ? "path " + std::to_string(i + 1) : path.label, colour);
  }
}

void DrawFootholds(Rendering& r, const std::vector<std::array<double, 2>>& points,
                   const cv::Scalar& colour, const std::string& label) {
  const int rad = std::max(2, static_cast<int>(std::lround(0.02 / r.geometry.resolution * r.pixels_per_cell)));
  for (const auto& p : points) {
    if (!std::isfinite(p[0]) || !std::isfinite(p[1])) continue;
    const cv::Point2d q = r.ToPixel(p[0], p[1]);
    const cv::Point c(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
    cv::circle(r.image, c, rad, colour, cv::FILLED, cv::LINE_AA);
    cv::circle(r.image, c, rad, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  if (!label.empty()) AddLegendEntry(r, label, colour);
}

void WritePng(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": cannot write PNG: " + e.what());
  }
  if (!ok) throw std::runtime_error(path + ": cannot write PNG");
}

}  // namespace render
}  // namespace terrain
