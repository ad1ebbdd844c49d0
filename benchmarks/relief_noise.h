#pragma once
// Band-limited 3D gradient noise used as SYNTHETIC pore-scale relief for benchmark scans.
//
// Gradient noise after K. Perlin, "Improving noise", SIGGRAPH 2002 (quintic fade, 12 edge-direction
// gradients), with the lattice hash replaced by a seeded 64-bit mixer so that different seeds give
// independent fields. Three octaves with lattice spacings 2F, F and F/2 and weights 1/4, 1/2, 1/4
// put most of the energy at wavelengths around the feature size F; the sum is scaled so that its
// peaks reach about +-1 (RMS about 0.26) and clamped to [-1, 1], so callers can state a hard bound.
//
// The field is a pure function of (seed, feature size, point): no state, no threads, so evaluating it
// in any order or on any number of threads gives bit-identical results.
#include <cstdint>

#include "core/types.h"

namespace skinbank::bench {

class ReliefNoise {
 public:
  //! \pre feature_size > 0 and finite (checked by the callers that take it from users).
  ReliefNoise(std::uint64_t seed, double feature_size);

  //! The noise at p (same units as feature_size), in [-1, 1]; zero mean over large regions, RMS ~0.26.
  double operator()(const Vec3d& p) const;

 private:
  static constexpr int kOctaves = 3;
  double inv_spacing_[kOctaves];
  double weight_[kOctaves];
  std::uint64_t octave_seed_[kOctaves];
  Vec3d offset_[kOctaves];  //!< per-octave lattice shift (in lattice units) so octaves do not align
};

}  // namespace skinbank::bench
