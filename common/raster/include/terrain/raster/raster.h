#pragma once
// The raster exchange format (DESIGN.md): a folder with
//   height.tiff  32-bit float heights [m], NaN = unknown
//   classes.png  8-bit class ids, 255 = unknown
//   grid.json    origin_x, origin_y (lower-left corner of the lower-left cell) [m],
//                resolution [m], width, height [cells], classes (names in id order),
//                optional start / goal as [x, y, yaw] ([m], [m], [rad]).
// Row 0 of the images is the row of largest y (north up, as a picture). In memory the grid
// is stored the same way: index = row * width + col with row 0 at the largest y.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace terrain {
namespace raster {

// Bad or unreadable raster input; the message names the file.
class RasterError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Pose2D {
  double x = 0.0;    // [m]
  double y = 0.0;    // [m]
  double yaw = 0.0;  // [rad], 0 = +x, counter-clockwise
};

struct Cell {
  int row = 0;  // 0 = largest y
  int col = 0;  // 0 = smallest x
};

struct RasterGrid {
  double origin_x = 0.0;    // lower-left corner of the lower-left cell [m]
  double origin_y = 0.0;    // [m]
  double resolution = 0.0;  // cell side [m]
  int width = 0;            // cells along x
  int height = 0;           // cells along y
  std::vector<std::string> classes;  // class names in id order
  std::vector<float> heights;        // [m], NaN = unknown; width*height, row 0 = largest y
  std::vector<uint8_t> class_ids;    // 255 = unknown; same layout
  std::optional<Pose2D> start;
  std::optional<Pose2D> goal;

  // Allocates width*height cells of unknown height and class.
  void Resize(int w, int h);
  bool Contains(const Cell& c) const { return c.row >= 0 && c.col >= 0 && c.row < height && c.col < width; }
  // The cell containing the point (x, y) [m]; may be outside the grid (check Contains).
  Cell CellAt(double x, double y) const;
  // Centre of a cell [m].
  double CentreX(int col) const { return origin_x + (col + 0.5) * resolution; }
  double CentreY(int row) const { return origin_y + (height - row - 0.5) * resolution; }
  size_t Index(const Cell& c) const { return static_cast<size_t>(c.row) * width + c.col; }
  float HeightAt(const Cell& c) const { return heights[Index(c)]; }
  uint8_t ClassAt(const Cell& c) const { return class_ids[Index(c)]; }
};

// Writes the three files into `dir` (created if missing). Throws RasterError naming the file.
void WriteRaster(const std::string& dir, const RasterGrid& grid);
// Reads and validates a raster folder (sizes agree with grid.json, image types, JSON fields).
// Throws RasterError naming the file and what was wrong.
RasterGrid ReadRaster(const std::string& dir);

}  // namespace raster
}  // namespace terrain
