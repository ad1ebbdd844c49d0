#include "benchmarks/relief_noise.h"

#include <algorithm>
#include <cmath>

namespace skinbank::bench {
namespace {

// SplitMix64 finaliser (Steele, Lea, Flood, "Fast splittable pseudorandom number generators", 2014):
// a cheap bijective mixer with good avalanche, enough to decorrelate neighbouring lattice cells.
std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

std::uint64_t cell_hash(std::int64_t ix, std::int64_t iy, std::int64_t iz, std::uint64_t seed) {
  std::uint64_t h = mix64(seed ^ static_cast<std::uint64_t>(ix));
  h = mix64(h ^ static_cast<std::uint64_t>(iy));
  return mix64(h ^ static_cast<std::uint64_t>(iz));
}

// Perlin's 12 gradients (edge midpoints of a cube): dot products need no multiplications by random
// values and the field has no axis-aligned bias.
double gradient_dot(std::uint64_t h, double x, double y, double z) {
  switch (h % 12) {
    case 0:
      return x + y;
    case 1:
      return -x + y;
    case 2:
      return x - y;
    case 3:
      return -x - y;
    case 4:
      return x + z;
    case 5:
      return -x + z;
    case 6:
      return x - z;
    case 7:
      return -x - z;
    case 8:
      return y + z;
    case 9:
      return -y + z;
    case 10:
      return y - z;
    default:
      return -y - z;
  }
}

double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
double lerp(double t, double a, double b) { return a + t * (b - a); }

// One octave of gradient noise at p in lattice units; range about [-1, 1].
double gradient_noise(const Vec3d& p, std::uint64_t seed) {
  const double fx = std::floor(p.x), fy = std::floor(p.y), fz = std::floor(p.z);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy),
             iz = static_cast<std::int64_t>(fz);
  const double x = p.x - fx, y = p.y - fy, z = p.z - fz;
  const double u = fade(x), v = fade(y), w = fade(z);
  auto g = [&](int dx, int dy, int dz) {
    return gradient_dot(cell_hash(ix + dx, iy + dy, iz + dz, seed), x - dx, y - dy, z - dz);
  };
  const double x00 = lerp(u, g(0, 0, 0), g(1, 0, 0));
  const double x10 = lerp(u, g(0, 1, 0), g(1, 1, 0));
  const double x01 = lerp(u, g(0, 0, 1), g(1, 0, 1));
  const double x11 = lerp(u, g(0, 1, 1), g(1, 1, 1));
  return lerp(w, lerp(v, x00, x10), lerp(v, x01, x11));
}

// A uniform double in [0, 1) from 53 random bits.
double unit_double(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

}  // namespace

ReliefNoise::ReliefNoise(std::uint64_t seed, double feature_size) {
  constexpr double kSpacing[kOctaves] = {2.0, 1.0, 0.5};
  constexpr double kWeight[kOctaves] = {0.25, 0.5, 0.25};
  std::uint64_t state = mix64(seed);
  for (int k = 0; k < kOctaves; ++k) {
    inv_spacing_[k] = 1.0 / (kSpacing[k] * feature_size);
    weight_[k] = kWeight[k];
    octave_seed_[k] = state = mix64(state);
    double o[3];
    for (double& c : o) c = 1024.0 * unit_double(state = mix64(state));
    offset_[k] = {o[0], o[1], o[2]};
  }
}

double ReliefNoise::operator()(const Vec3d& p) const {
  double sum = 0.0;
  for (int k = 0; k < kOctaves; ++k)
    sum += weight_[k] * gradient_noise(p * inv_spacing_[k] + offset_[k], octave_seed_[k]);
  // The weighted sum has RMS about 0.165 and rarely exceeds 0.6 in magnitude; the gain makes the
  // peaks reach about +-1 (RMS about 0.26), and the clamp (almost never active) makes 1 a hard bound.
  constexpr double kGain = 1.6;
  return std::clamp(kGain * sum, -1.0, 1.0);
}

}  // namespace skinbank::bench
