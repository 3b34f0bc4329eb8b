#include "terrain/map_types/camera_model.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace terrain {
namespace map_types {

void CameraModel::Validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("camera: " + what); };
  if (!(fx > 0) || !(fy > 0)) fail("fx and fy must be positive [px]");
  if (width <= 0 || height <= 0) fail("width and height must be positive [px]");
  if (!std::isfinite(cx) || !std::isfinite(cy)) fail("cx and cy must be finite [px]");
  if (!(depth_scale > 0)) fail("depth_scale must be positive [units per metre]");
  if (!(min_depth >= 0) || !(max_depth > min_depth)) {
    fail("need 0 <= min_depth < max_depth [m], got " + std::to_string(min_depth) + ", " +
         std::to_string(max_depth));
  }
}

}  // namespace map_types
}  // namespace terrain
