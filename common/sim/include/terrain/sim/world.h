#pragma once
// The simulated world: a heightfield with one class per cell plus analytic 3-D primitives
// (ellipsoids, vertical cylinders, yawed boxes), each with one class. Colours are albedo
// with global lighting baked into the ground cells (sun, ambient, object shadows); objects
// are shaded at hit time. World frame: x east, y north, z up [m].
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "terrain/raster/raster.h"

namespace terrain {
namespace sim {

struct Hsv {
  double h = 0.0;  // hue [deg]
  double s = 0.0;  // saturation [0, 1]
  double v = 0.0;  // value [0, 1]
};
Eigen::Vector3f HsvToRgb(const Hsv& hsv);  // RGB in [0, 1]

enum class Pattern : uint8_t { kPlain, kBark, kFoliage, kWoodGrain, kPanels, kConcrete };

struct Material {
  Hsv base;
  double point_variation = 0.05;  // relative brightness variation per ~1 cm spot
  double patch_variation = 0.1;   // relative brightness variation over ~0.3 m patches
  double hue_variation = 4.0;     // [deg] per patch
  Pattern pattern = Pattern::kPlain;
  uint64_t seed = 0;
};

enum class Shape : uint8_t { kEllipsoid, kCylinder, kBox };

struct Primitive {
  Shape shape = Shape::kBox;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // [m]
  // Ellipsoid: radii; cylinder: (radius, radius, half height); box: half extents in its frame [m].
  Eigen::Vector3d half = Eigen::Vector3d::Ones();
  double yaw = 0.0;  // box rotation about z [rad]
  uint8_t class_id = 0;
  Material material;
  double shadow_transmittance = 0.0;  // fraction of sun passing (foliage > 0)
  // Derived by World::AddPrimitive.
  Eigen::Vector3d box_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d box_max = Eigen::Vector3d::Zero();
  double cos_yaw = 1.0;
  double sin_yaw = 0.0;
  double bounding_radius = 0.0;
};

// Fills a primitive's derived fields (box_min, box_max, cos_yaw, sin_yaw, bounding_radius)
// from its shape, centre, half extents and yaw (World::AddPrimitive does it for the world's).
void DeriveBounds(Primitive* p);

struct Lighting {
  Eigen::Vector3d sun_direction = Eigen::Vector3d(0.3, 0.2, 0.93).normalized();  // towards the sun
  double sun = 0.8;      // direct intensity
  double ambient = 0.4;  // sky intensity
  Eigen::Vector3f tint = Eigen::Vector3f::Ones();  // white balance of the scene
  Eigen::Vector3f sky_colour = Eigen::Vector3f(0.62f, 0.74f, 0.88f);
  // Infrared share of the direct light (sunlight 1, indoor lamps 0): it raises time-of-flight
  // depth noise and missing returns on sunlit surfaces.
  double infrared = 1.0;
  // Wet surfaces (LightingOptions.wetness): albedo times (1 - 0.4 wetness) and a specular
  // reflection of the sun (strength 0.35 wetness, Phong exponent 60) added by the renderer.
  double wetness = 0.0;
};

struct Hit {
  double t = 0.0;  // ray parameter; with a camera ray (x, y, 1) in the optical frame, the depth [m]
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  uint8_t class_id = 255;
  int primitive = -1;  // -1 = heightfield, -2 = the plain around the world (class 255)
};

class World {
 public:
  // A flat world of nx * ny cells of `resolution` [m] with its lower-left corner at the origin.
  World(int nx, int ny, double resolution, std::vector<std::string> class_names);

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double resolution() const { return res_; }
  double size_x() const { return nx_ * res_; }
  double size_y() const { return ny_ * res_; }
  const std::vector<std::string>& class_names() const { return class_names_; }

  // Cells: (i, j) = (row from the south, column from the west).
  float& HeightCell(int i, int j) { return height_[Index(i, j)]; }
  float HeightCell(int i, int j) const { return height_[Index(i, j)]; }
  uint8_t& ClassCell(int i, int j) { return class_[Index(i, j)]; }
  uint8_t ClassCell(int i, int j) const { return class_[Index(i, j)]; }
  Eigen::Vector3f& AlbedoCell(int i, int j) { return albedo_[Index(i, j)]; }
  double CellX(int j) const { return (j + 0.5) * res_; }
  double CellY(int i) const { return (i + 0.5) * res_; }

  // Bilinear height between cell centres [m] (clamped at the border).
  double GroundHeight(double x, double y) const;
  // Unit normal of the bilinear ground surface at (x, y).
  Eigen::Vector3d GroundNormal(double x, double y) const;
  // Class of the cell containing (x, y); 255 outside.
  uint8_t GroundClass(double x, double y) const;

  void AddPrimitive(Primitive p);
  const std::vector<Primitive>& primitives() const { return primitives_; }
  void set_lighting(const Lighting& l) { lighting_ = l; }
  // Relative brightness variation of a class's ground texture below the cell size (~3 mm).
  void set_fine_texture(uint8_t class_id, float amplitude) { fine_texture_[class_id] = amplitude; }
  // Colour of the unlabelled plain that continues the ground beyond the world's edge.
  void set_apron_colour(const Eigen::Vector3f& rgb) { apron_colour_ = rgb; }
  const Lighting& lighting() const { return lighting_; }
  // Season (before Finalize): hue of the ground cells of the classes in `vegetation` and of
  // the primitives of those classes moved towards `target_hue` [deg] by up to `shift` [deg],
  // saturation times `saturation_scale`.
  void ShiftVegetationHue(const std::vector<uint8_t>& vegetation, double target_hue, double shift,
                          double saturation_scale);

  // Call once after heights, classes, albedos and primitives are final: builds the
  // acceleration structure and bakes lighting and object shadows into the ground colours.
  void Finalize();

  // Nearest intersection with t in (t_min, t_max) of the ray o + t d (d need not be unit).
  // `candidates` restricts the primitives tested (nullptr: all).
  bool Intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                 const std::vector<int>* candidates, Hit* hit) const;
  bool IntersectHeightfield(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                            double t_max, Hit* hit) const;
  static bool IntersectPrimitive(const Primitive& p, const Eigen::Vector3d& o,
                                 const Eigen::Vector3d& d, double t_min, double t_max, double* t,
                                 Eigen::Vector3d* normal);

  // Shaded colour of a hit [0, 1] (before exposure and sensor noise), its albedo value and
  // the direct infrared irradiance on it (0 in shadow or indoors, up to `sun`).
  Eigen::Vector3f Shade(const Hit& hit, float* albedo_value, float* sun_infrared) const;

  // Top surface seen from above at cell resolution (ground or the highest object) with its
  // class, as a raster (row 0 = largest y).
  raster::RasterGrid TopDown() const;

 private:
  size_t Index(int i, int j) const { return static_cast<size_t>(i) * nx_ + j; }
  void BuildBlocks();
  void BakeLighting();
  Eigen::Vector3f ObjectAlbedo(const Primitive& p, const Eigen::Vector3d& point,
                               const Eigen::Vector3d& normal) const;

  int nx_, ny_;
  double res_;
  std::vector<std::string> class_names_;
  std::vector<float> height_;
  std::vector<uint8_t> class_;
  std::vector<Eigen::Vector3f> albedo_;  // after Finalize: lit colour
  std::vector<float> albedo_value_;      // brightness of the unlit albedo (for dark dropout)
  std::vector<float> sun_ir_;            // direct infrared irradiance per cell (sun, shadows)
  std::vector<Primitive> primitives_;
  Lighting lighting_;
  std::array<float, 256> fine_texture_{};
  Eigen::Vector3f apron_colour_ = Eigen::Vector3f(0.35f, 0.3f, 0.25f);
  float apron_height_ = 0.0f;  // mean height of the world's border cells [m]
  // Acceleration: blocks of kBlock x kBlock cells with max height and a slope bound.
  static constexpr int kBlock = 8;
  int bnx_ = 0, bny_ = 0;
  std::vector<float> block_max_;
  std::vector<float> block_slope_;
  float global_max_ = 0.0f;
  bool finalized_ = false;
};

}  // namespace sim
}  // namespace terrain
