#include "terrain/sim/renderer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "terrain/sim/noise.h"
#include "parallel.h"

namespace terrain {
namespace sim {
namespace {

struct Candidate {
  int primitive;
  double u_min, u_max, v_min, v_max;  // [px]
};

}  // namespace

map_types::CameraModel IntrinsicsOf(const CameraModelOptions& o) {
  map_types::CameraModel k;
  k.width = o.width();
  k.height = o.height();
  k.fx = o.fx();
  k.fy = o.fy();
  k.cx = o.cx() >= 0 ? o.cx() : 0.5 * (o.width() - 1);
  k.cy = o.cy() >= 0 ? o.cy() : 0.5 * (o.height() - 1);
  k.depth_scale = o.depth_scale();
  k.min_depth = o.min_depth();
  k.max_depth = o.max_depth();
  return k;
}

Renderer::Renderer(const World& world, CameraModelOptions options, uint64_t seed, int threads)
    : world_(world), options_(std::move(options)), intrinsics_(IntrinsicsOf(options_)), seed_(seed) {
  try {
    intrinsics_.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("sim ") + e.what());
  }
  threads_ = threads > 0 ? threads : DefaultThreads();
}

double Renderer::DepthSigma(double z, double cos_incidence, double sun_infrared) const {
  const auto& n = options_.noise();
  const double c = std::max(cos_incidence, 1e-3);
  const double angle = std::min(4.0, 1.0 + n.sigma_incidence() * (1.0 / c - 1.0));
  return (n.sigma_base() + n.sigma_quadratic() * z * z) * angle * (1.0 + n.sunlight_noise() * sun_infrared);
}

dataset::Frame Renderer::Render(const Eigen::Isometry3d& camera_to_world, int64_t stamp_ns,
                                uint64_t frame_index, const std::vector<Primitive>& moving) const {
  const auto& k = intrinsics_;
  const int W = k.width, H = k.height;
  const size_t n = static_cast<size_t>(W) * H;
  const Eigen::Matrix3d R = camera_to_world.linear();
  const Eigen::Vector3d origin = camera_to_world.translation();
  const double far = k.max_depth + options_.colour_extra_range();
  const double near = 0.01;

  // Image-space bounds of every primitive's bounding sphere.
  std::vector<Candidate> cands;
  const auto& prims = world_.primitives();
  for (size_t p = 0; p < prims.size(); ++p) {
    const Eigen::Vector3d c = R.transpose() * (prims[p].centre - origin);
    const double r = prims[p].bounding_radius;
    if (c.z() + r < near || c.z() - r > far) continue;
    Candidate cd{static_cast<int>(p), -1e9, 1e9, -1e9, 1e9};
    if (c.z() - r > 0.05) {
      double umin = 1e18, umax = -1e18, vmin = 1e18, vmax = -1e18;
      for (double z : {c.z() - r, c.z() + r}) {
        for (double x : {c.x() - r, c.x() + r}) {
          umin = std::min(umin, k.cx + k.fx * x / z);
          umax = std::max(umax, k.cx + k.fx * x / z);
        }
        for (double y : {c.y() - r, c.y() + r}) {
          vmin = std::min(vmin, k.cy + k.fy * y / z);
          vmax = std::max(vmax, k.cy + k.fy * y / z);
        }
      }
      if (umax < 0 || umin > W - 1 || vmax < 0 || vmin > H - 1) continue;
      cd = Candidate{static_cast<int>(p), umin - 1, umax + 1, vmin - 1, vmax + 1};
    }
    cands.push_back(cd);
  }

  // Pass 1: cast a ray per pixel.
  std::vector<float> true_depth(n, 0.0f);  // 0 = no hit within `far`
  std::vector<float> cos_inc(n, 1.0f);
  std::vector<float> albedo_v(n, 1.0f);
  std::vector<float> sun_ir(n, 0.0f);
  std::vector<Eigen::Vector3f> colour(n);
  std::vector<uint8_t> labels(n, 255);  // unknown: nothing within range
  const Lighting& light = world_.lighting();
  ParallelRows(H, threads_, [&](int v) {
    std::vector<int> row_cands, pixel_cands;
    for (const Candidate& c : cands)
      if (v >= c.v_min && v <= c.v_max) row_cands.push_back(static_cast<int>(&c - cands.data()));
    for (int u = 0; u < W; ++u) {
      const size_t i = static_cast<size_t>(v) * W + u;
      pixel_cands.clear();
      for (int ci : row_cands) {
        const Candidate& c = cands[ci];
        if (u >= c.u_min && u <= c.u_max) pixel_cands.push_back(c.primitive);
      }
      const Eigen::Vector3d dc((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
      const Eigen::Vector3d d = R * dc;
      Hit hit;
      if (world_.Intersect(origin, d, near, far, &pixel_cands, &hit)) {
        true_depth[i] = static_cast<float>(hit.t);
        cos_inc[i] = static_cast<float>(std::abs(hit.normal.dot(d)) / d.norm());
        colour[i] = world_.Shade(hit, &albedo_v[i], &sun_ir[i]);
        if (light.wetness > 0.0 && light.sun > 0.0 && light.infrared > 0.0) {
          // Wet surfaces: a Phong glint of the sun where it reaches the surface (sun_ir / the
          // unshadowed direct irradiance = the lit fraction).
          const Eigen::Vector3d l = light.sun_direction.normalized();
          const Eigen::Vector3d dn = d.normalized();
          const double n_l = hit.normal.dot(l);
          if (n_l > 1e-3) {
            const double lit = std::clamp(sun_ir[i] / (light.sun * light.infrared * n_l), 0.0, 1.0);
            const Eigen::Vector3d r = dn - 2.0 * dn.dot(hit.normal) * hit.normal;
            const double spec = 0.35 * light.wetness * light.sun * lit * std::pow(std::max(0.0, r.dot(l)), 60.0);
            colour[i] += light.tint * static_cast<float>(spec);
          }
        }
        labels[i] = hit.class_id;
      } else {
        const double up = d.z() / d.norm();
        colour[i] = light.sky_colour * static_cast<float>(1.05 + 0.15 * up);
      }
      // Moving objects in front of what the world shows.
      for (const Primitive& m : moving) {
        const double t_max = true_depth[i] > 0.0f ? static_cast<double>(true_depth[i]) : far;
        double t = 0.0;
        Eigen::Vector3d normal;
        if (!World::IntersectPrimitive(m, origin, d, near, t_max, &t, &normal)) continue;
        true_depth[i] = static_cast<float>(t);
        cos_inc[i] = static_cast<float>(std::abs(normal.dot(d)) / d.norm());
        const Eigen::Vector3f a = HsvToRgb(m.material.base);
        const double direct = light.sun * std::max(0.0, normal.dot(light.sun_direction.normalized()));
        const double sky = light.ambient * (0.55 + 0.45 * normal.z());
        colour[i] = (a * static_cast<float>(direct + sky)).cwiseProduct(light.tint);
        albedo_v[i] = a.maxCoeff();
        sun_ir[i] = static_cast<float>(direct * light.infrared);
        labels[i] = m.class_id;
      }
    }
  });

  // Pass 2: the sensor model.
  dataset::Frame f;
  f.stamp_ns = stamp_ns;
  f.width = W;
  f.height = H;
  f.depth_scale = k.depth_scale;
  f.depth.assign(n, 0);
  f.rgb.assign(n * 3, 0);
  f.labels = std::move(labels);
  f.camera_to_world = camera_to_world;
  const auto& nz = options_.noise();
  const bool noisy = nz.enabled();
  const uint64_t frame_key = Hash(seed_, 0xf4a3e, frame_index);
  const double exposure = noisy ? 1.0 + nz.exposure_sigma() * HashRng(Hash(frame_key, 1)).Normal() : 1.0;
  const double r_max2 = 0.25 * (static_cast<double>(W) * W + static_cast<double>(H) * H);
  ParallelRows(H, threads_, [&](int v) {
    for (int u = 0; u < W; ++u) {
      const size_t i = static_cast<size_t>(v) * W + u;
      HashRng rng(Hash(frame_key, 2, i));
      // Colour.
      const double du = u - 0.5 * (W - 1), dv = v - 0.5 * (H - 1);
      const double vignette = 1.0 - 0.15 * (du * du + dv * dv) / r_max2;
      double noise[4] = {0, 0, 0, 0};
      if (noisy) rng.FastNormals4(noise);
      for (int ch = 0; ch < 3; ++ch) {
        const double c = colour[i][ch] * exposure * vignette * 255.0 + nz.colour_sigma() * noise[ch];
        f.rgb[3 * i + ch] = static_cast<uint8_t>(std::clamp(static_cast<int>(c + 0.5), 0, 255));
      }
      // Depth.
      double z = true_depth[i];
      if (z <= 0.0) continue;
      if (noisy) {
        if (cos_inc[i] < nz.grazing_cos()) continue;
        const double p_drop = nz.dropout() + nz.dark_dropout() * std::max(0.0, 1.0 - albedo_v[i] / 0.2) +
                              nz.sunlight_dropout() * sun_ir[i];
        if (rng.Uniform() < p_drop) continue;
        // Flying pixels: mix with the neighbour across a depth edge.
        double jump_to = 0.0;
        bool edge_to_nothing = false;
        const int nu[4] = {u - 1, u + 1, u, u}, nv[4] = {v, v, v - 1, v + 1};
        for (int q = 0; q < 4; ++q) {
          if (nu[q] < 0 || nv[q] < 0 || nu[q] >= W || nv[q] >= H) continue;
          const double zn = true_depth[static_cast<size_t>(nv[q]) * W + nu[q]];
          if (zn <= 0.0) {
            edge_to_nothing = true;
          } else if (std::abs(zn - z) > nz.edge_jump() * z && std::abs(zn - z) > std::abs(jump_to - z)) {
            jump_to = zn;
          }
        }
        if ((jump_to > 0.0 || edge_to_nothing) && rng.Uniform() < nz.flying_pixel_probability()) {
          if (jump_to <= 0.0) continue;  // next to empty space: no return
          z = z + rng.Uniform() * (jump_to - z);
        }
        z += DepthSigma(z, cos_inc[i], sun_ir[i]) * noise[3];
      }
      if (z < k.min_depth || z > k.max_depth) continue;
      f.depth[i] = static_cast<uint16_t>(std::min(65535.0, z * k.depth_scale + 0.5));
    }
  });
  return f;
}

}  // namespace sim
}  // namespace terrain
