#pragma once
// Deterministic, order-independent randomness for the simulator: hashes of integer
// coordinates (so a pixel's or a cell's value never depends on thread scheduling), smooth
// value noise, and a few distributions on std::mt19937_64 that are the same on every
// standard library.
#include <cmath>
#include <cstdint>
#include <random>

namespace terrain {
namespace sim {

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

inline uint64_t Hash(uint64_t a, uint64_t b) { return SplitMix64(a ^ SplitMix64(b)); }
inline uint64_t Hash(uint64_t a, uint64_t b, uint64_t c) { return Hash(Hash(a, b), c); }
inline uint64_t Hash(uint64_t a, uint64_t b, uint64_t c, uint64_t d) { return Hash(Hash(a, b, c), d); }

// Uniform in [0, 1) from the top 53 bits.
inline double ToUnit(uint64_t h) { return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0); }

// Standard normal from 16 bits of a hash by table lookup (inverse CDF at 65536 midpoints,
// Acklam's rational approximation; tails end at about +-4.3). Fast and the same everywhere.
double NormalFromBits(uint16_t bits);

// A small counter-based generator: the n-th draw of stream `key`.
class HashRng {
 public:
  explicit HashRng(uint64_t key) : key_(key) {}
  double Uniform() { return ToUnit(Hash(key_, counter_++)); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Four table-based standard normals from one hash (for per-pixel sensor noise).
  void FastNormals4(double out[4]) {
    const uint64_t h = Hash(key_, counter_++);
    for (int k = 0; k < 4; ++k) out[k] = NormalFromBits(static_cast<uint16_t>(h >> (16 * k)));
  }
  // Two independent standard normals by Box-Muller.
  void NormalPair(double* a, double* b) {
    const double u1 = 1.0 - Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1)), phi = 6.283185307179586 * Uniform();
    *a = r * std::cos(phi);
    *b = r * std::sin(phi);
  }
  // Standard normal by Box-Muller.
  double Normal() {
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t key_;
  uint64_t counter_ = 0;
};

// Distributions on mt19937_64 with fixed algorithms (std::*_distribution are not portable).
inline double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0));
}
inline int UniformInt(std::mt19937_64& rng, int lo, int hi) {  // inclusive
  return lo + static_cast<int>(rng() % static_cast<uint64_t>(hi - lo + 1));
}
inline double Normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - Uniform(rng, 0.0, 1.0);
  const double u2 = Uniform(rng, 0.0, 1.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

inline double SmoothStep(double t) { return t * t * (3.0 - 2.0 * t); }

// Value noise in [-1, 1] on a unit lattice, smoothly interpolated.
inline double ValueNoise2(uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  const double tx = SmoothStep(x - fx), ty = SmoothStep(y - fy);
  auto v = [&](int64_t i, int64_t j) {
    return 2.0 * ToUnit(Hash(seed, static_cast<uint64_t>(i), static_cast<uint64_t>(j))) - 1.0;
  };
  const double a = v(ix, iy) + tx * (v(ix + 1, iy) - v(ix, iy));
  const double b = v(ix, iy + 1) + tx * (v(ix + 1, iy + 1) - v(ix, iy + 1));
  return a + ty * (b - a);
}

inline double ValueNoise3(uint64_t seed, double x, double y, double z) {
  const double fz = std::floor(z);
  const double tz = SmoothStep(z - fz);
  const uint64_t iz = static_cast<uint64_t>(static_cast<int64_t>(fz));
  const double a = ValueNoise2(Hash(seed, iz), x, y);
  const double b = ValueNoise2(Hash(seed, iz + 1), x, y);
  return a + tz * (b - a);
}

// Fractal sum of `octaves` value-noise layers; `scale` is the largest feature size [m].
inline double Fbm2(uint64_t seed, double x, double y, double scale, int octaves) {
  double sum = 0.0, amp = 1.0, norm = 0.0, f = 1.0 / scale;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * ValueNoise2(Hash(seed, static_cast<uint64_t>(o)), x * f, y * f);
    norm += amp;
    amp *= 0.5;
    f *= 2.0;
  }
  return sum / norm;
}

// Hash noise in [-1, 1] of a point quantised to `cell` [m].
inline double CellNoise3(uint64_t seed, double x, double y, double z, double cell) {
  const auto q = [cell](double v) { return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v / cell))); };
  return 2.0 * ToUnit(Hash(seed, q(x), q(y), q(z))) - 1.0;
}

}  // namespace sim
}  // namespace terrain
