#pragma once
// Least-squares similarity transform between point sets (S. Umeyama, "Least-squares estimation of
// transformation parameters between two point patterns", PAMI 1991): the "normalize" step of method.md.
#include <array>
#include <span>

#include "core/types.h"

namespace skinbank {

//! y = scale * R * x + t, R row-major and a proper rotation (det +1).
struct SimilarityTransform {
  double scale = 1.0;
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  Vec3d translation{};

  Vec3d apply(const Vec3d& x) const;
  Vec3f apply(const Vec3f& x) const { return Vec3f(apply(Vec3d(x))); }
  //! The vector part only (scale * R * x), for offsets and directions.
  Vec3d apply_linear(const Vec3d& x) const;
  SimilarityTransform inverse() const;
  //! this after other: x -> this(other(x)).
  SimilarityTransform compose(const SimilarityTransform& other) const;
};

//! Minimizes sum |to_i - T(from_i)|^2 over similarities T.
//! \pre from.size() == to.size() >= 3, all finite.
//! \throw InvalidInput on mismatched sizes, fewer than 3 points, non-finite values;
//!        SolverError when the points are degenerate (collinear or coincident).
SimilarityTransform fit_similarity(std::span<const Vec3d> from, std::span<const Vec3d> to);

}  // namespace skinbank
