#pragma once
// A plane n . p = offset (IDL terrain::msg::common::Plane); the local ground of a region.
#include <Eigen/Core>

namespace terrain {
namespace map_types {

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit length; n.z > 0 for a ground plane
  double offset = 0.0;                                // [m]
  // Signed distance of p above the plane [m].
  double Height(const Eigen::Vector3d& p) const { return normal.dot(p) - offset; }
  // z of the plane above (x [m], y [m]) [m]; requires normal.z() > 0.
  double HeightAt(double x, double y) const {
    return (offset - normal.x() * x - normal.y() * y) / normal.z();
  }
};

}  // namespace map_types
}  // namespace terrain
