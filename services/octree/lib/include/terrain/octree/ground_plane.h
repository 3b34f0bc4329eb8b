#pragma once
// Ground plane estimation, the paper's Algorithm 1 (section 4):
//   1. [n_c, c_c] = PCA(P): the eigenvector of the smallest eigenvalue of the covariance.
//   2. Histogram of p . n_c with bin width tau_g; d* = centre of the fullest bin (eqs. 5-6).
//   3. Inliers: the points of O_f (one central point per occupied fine voxel) with
//      |p . n_c - d*| < 0.5 tau_g.
//   4. [n_f, c_f] = PCA(inliers); plane n_f . p = n_f . c_f.
// Here P = O_f = the occupied voxel centres (the map keeps no raw points; one point per
// voxel is also what the paper asks for in step 3).
//
// Robustness (walls and bushes tilt the raw PCA normal, and walls make every horizontal slab
// look planar, so re-fitting a slab of a tilted ground that also cuts walls converges to a
// wrong, self-consistent plane):
//   - normal search: step 2 is repeated for candidate normals in a cone (search_angle) around
//     +z (use_gravity_prior: the map frame is gravity aligned) or around the raw PCA normal,
//     coarse to fine (2 deg, 0.25 deg, 0.05 deg grids) on a seeded subsample; the normal with
//     the fullest bin (two bin phases, so a plane on a bin edge is not halved) is n_c. The centre
//     and the raw PCA normal (if inside the cone) are candidates too, so with the gravity
//     prior a wall can never be taken for the ground. search_angle = 0 gives Algorithm 1 verbatim.
//   - refine_iterations: after step 4 the inliers are re-selected around the refined plane
//     (|n_f . p - d_f| < 0.5 tau_g) and step 4 repeated until the plane stops changing; this
//     centres the window on the ground layer (a histogram bin can split it, biasing d).
//   The normal is always returned pointing up (n.z >= 0).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "services/octree/lib/octree_options.pb.h"
#include "terrain/octree/types.h"

namespace terrain {
namespace octree {

struct GroundPlaneResult {
  bool ok = false;
  Plane plane;
  size_t inliers = 0;
  int iterations = 0;               // refinement iterations done
  bool gravity_prior_used = false;  // the search was centred on +z
  double search_tilt = 0.0;         // angle between the raw PCA normal and the chosen n_c [rad]
  double coarse_normal_tilt = 0.0;  // angle of the raw PCA normal from +z [rad]
  std::string message;              // why it failed, if it did
};

// Algorithm 1 on `points` [m] (one central point per occupied fine voxel).
GroundPlaneResult EstimateGroundPlane(const std::vector<Eigen::Vector3d>& points,
                                      const GroundPlaneOptions& options);

// PCA of points: centroid and the unit eigenvector of the smallest covariance eigenvalue.
bool PcaNormal(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* normal,
               Eigen::Vector3d* centroid);

}  // namespace octree
}  // namespace terrain
