#pragma once
// Perceptually uniform colour map for per-vertex scalar heat maps.
#include "compute/render/image.h"

namespace skinbank::render {

//! The viridis colour map (van der Walt and Smith, matplotlib 2015) at t in [0, 1] (clamped), as a
//! linear-light colour; the published table sampled at 10 equally spaced points, interpolated linearly
//! in sRGB. Lightness rises monotonically, so low and high values read apart also in grey.
Rgb viridis(float t);

}  // namespace skinbank::render
