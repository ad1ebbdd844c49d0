#pragma once
// Scattered-data interpolation of a 3D displacement with radial basis functions plus an affine term
// (paper 001 section 3.1; method.md pipeline step 2). The kernel is Hardy's multiquadric
// phi(r) = sqrt(r^2 + s_i^2) with per-center stiffness s_i from the minimum-separation rule (distance
// from center i to its nearest other center). The affine term makes any affine map, in particular a
// similarity, reproduced exactly. Also used for detail correction of unmapped vertices.
#include <array>
#include <span>
#include <vector>

#include "core/types.h"

namespace skinbank {

enum class RbfKernel {
  Multiquadric,  //!< sqrt(r^2 + s_i^2), the papers' choice
  Thin_plate,    //!< r^2 log r (no stiffness)
};

struct RbfOptions {
  RbfKernel kernel = RbfKernel::Multiquadric;
  //! Multiplies every stiffness s_i (1 = the papers' minimum-separation rule). Must be >= 0.
  double stiffness_scale = 1.0;
  //! Tikhonov regularization on the kernel diagonal, relative to the mean |kernel value|
  //! (0 = exact interpolation). Must be >= 0. Applied with the sign that keeps the system away from
  //! singular (subtracted for the multiquadric, added for the thin plate); affine data stay exact.
  double regularization = 0.0;
  //! Polynomial term added to the kernel sum. Affine (the default) reproduces any affine map exactly
  //! but needs non-coplanar centers and amplifies noise off a nearly flat set of centers; Constant
  //! (multiquadric only: it is conditionally negative definite of order 1, so a constant suffices for
  //! a well-posed system) keeps a field trained on a surface patch bounded off that patch, which is
  //! what detail correction wants (compute/detail_correction.h).
  enum class Polynomial { Affine, Constant } polynomial = Polynomial::Affine;
};

//! f: R^3 -> R^3 with f(center_i) = target_i (up to regularization):
//!   f(x) = sum_i w_i phi_i(|x - c_i|) + A x + b,  with  sum_i w_i = 0 and sum_i w_i c_i^T = 0,
//! the usual side conditions that make the (n+4) x (n+4) system well posed and the affine part exact.
//! Solved once (dense LU with Eigen, O(n^3), meant for up to a few thousand centers); evaluate() is
//! thread-safe. Internally the centers are shifted and scaled
//! to a unit box, which changes nothing in f (both kernels are invariant up to terms the affine part
//! absorbs) but keeps the system well conditioned for coordinates in millimetres or far from the origin.
class RbfInterpolator {
 public:
  //! \throw InvalidInput on size mismatch, < 4 centers, non-finite values, bad options or duplicate
  //!        centers; SolverError when the system is singular (e.g. all centers on one plane, which
  //!        leaves the affine term undetermined) or the solution fails its residual check.
  RbfInterpolator(std::span<const Vec3d> centers, std::span<const Vec3d> targets,
                  const RbfOptions& options = {});
  Vec3d evaluate(const Vec3d& x) const;
  //! out[i] = f(points[i]), in parallel (TBB).
  //! \throw InvalidInput if out.size() != points.size().
  void evaluate(std::span<const Vec3f> points, std::span<Vec3f> out) const;

  std::size_t center_count() const { return cx_.size(); }

 private:
  // Structure of arrays in the normalized frame (x - origin_) / unit_, so that evaluation runs as
  // vectorized array expressions over blocks of centers.
  std::vector<double> cx_, cy_, cz_;
  std::vector<double> stiffness_sq_;  //!< s_i^2 in the normalized frame
  std::vector<double> wx_, wy_, wz_;  //!< kernel weights per output coordinate
  std::array<Vec3d, 4> affine_{};     //!< rows: x, y, z coefficients and constant (normalized frame)
  RbfKernel kernel_;
  Vec3d origin_{};
  double unit_ = 1.0;
};

}  // namespace skinbank
