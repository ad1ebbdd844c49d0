// RBF interpolation with an affine term. Kernel: R. L. Hardy, "Multiquadric equations of topography
// and other irregular surfaces", JGR 76(8), 1971, with the per-center shape parameter s_i of the
// minimum separation rule (paper 001, "Feature-Based Model Construction"; method.md step 2); the
// thin-plate spline r^2 log r (J. Duchon, 1977) as the alternative. The polynomial (affine) block and
// its side conditions P^T w = 0 follow the standard construction for conditionally positive definite
// kernels (C. A. Micchelli, "Interpolation of scattered data: distance matrices and conditionally
// positive definite functions", Constr. Approx. 1986; used e.g. by Carr et al., SIGGRAPH 2001): with
// distinct, non-coplanar centers the system is nonsingular (proven for one common shape parameter;
// with per-center s_i it is not guaranteed, hence the condition and residual checks) and affine data
// are reproduced exactly.
#include "compute/rbf_deformation.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "core/errors.h"

namespace skinbank {

namespace {

// Reciprocal condition number below which the system is treated as singular (a few hundred ulps:
// beyond this the solution carries no correct digit).
constexpr double kMinRcond = 1e-13;
// Backward error (residual relative to |A| |x| + |b|) above which the LU solution is rejected.
constexpr double kMaxRelativeResidual = 1e-10;
// Centers per block in evaluate(): the kernel values of one block sit in a stack buffer (2 KB).
constexpr Eigen::Index kBlock = 256;

std::string format_g(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

double kernel_value(RbfKernel kernel, double r2, double s2) {
  if (kernel == RbfKernel::Multiquadric) return std::sqrt(r2 + s2);
  // r^2 log r = 0.5 r^2 log r^2, continuous with value 0 at r = 0.
  return r2 > 0 ? 0.5 * r2 * std::log(r2) : 0.0;
}

}  // namespace

RbfInterpolator::RbfInterpolator(std::span<const Vec3d> centers, std::span<const Vec3d> targets,
                                 const RbfOptions& options)
    : kernel_(options.kernel) {
  const std::size_t n = centers.size();
  if (targets.size() != n)
    throw InvalidInput("RbfInterpolator: " + std::to_string(n) + " centers but " +
                       std::to_string(targets.size()) + " targets");
  if (n < 4) throw InvalidInput("RbfInterpolator: " + std::to_string(n) + " centers, at least 4 needed");
  if (!(options.stiffness_scale >= 0) || !std::isfinite(options.stiffness_scale))
    throw InvalidInput("RbfInterpolator: stiffness_scale must be finite and >= 0");
  if (!(options.regularization >= 0) || !std::isfinite(options.regularization))
    throw InvalidInput("RbfInterpolator: regularization must be finite and >= 0");
  if (options.kernel != RbfKernel::Multiquadric && options.kernel != RbfKernel::Thin_plate)
    throw InvalidInput("RbfInterpolator: unknown kernel");
  const bool affine = options.polynomial == RbfOptions::Polynomial::Affine;
  if (!affine && options.kernel != RbfKernel::Multiquadric)
    throw InvalidInput("RbfInterpolator: a constant polynomial term needs the multiquadric kernel");
  // Columns of the polynomial block: (x, y, z, 1) or (1).
  const int np = affine ? 4 : 1;
  Vec3d lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_finite(centers[i]) || !is_finite(targets[i]))
      throw InvalidInput("RbfInterpolator: center or target " + std::to_string(i) + " is not finite");
    lo = cwise_min(lo, centers[i]);
    hi = cwise_max(hi, centers[i]);
  }

  // Normalized frame: the bounding box center at the origin, the largest half-extent 1.
  origin_ = (lo + hi) * 0.5;
  unit_ = 0.5 * std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  if (!(unit_ > 0)) throw InvalidInput("RbfInterpolator: all centers coincide");
  std::vector<Vec3d> c(n);
  for (std::size_t i = 0; i < n; ++i) c[i] = (centers[i] - origin_) / unit_;

  // Minimum separation rule: s_i = distance to the nearest other center (brute force, O(n^2), which
  // is small next to the O(n^3) solve).
  stiffness_sq_.assign(n, 0.0);
  std::vector<std::size_t> nearest(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 64),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        double best = std::numeric_limits<double>::infinity();
                        for (std::size_t j = 0; j < n; ++j) {
                          if (j == i) continue;
                          const double d2 = squared_norm(c[i] - c[j]);
                          if (d2 < best) {
                            best = d2;
                            nearest[i] = j;
                          }
                        }
                        stiffness_sq_[i] = best;
                      }
                    });
  for (std::size_t i = 0; i < n; ++i)
    if (!(stiffness_sq_[i] > 0))
      throw InvalidInput("RbfInterpolator: centers " + std::to_string(std::min(i, nearest[i])) + " and " +
                         std::to_string(std::max(i, nearest[i])) + " coincide");
  const double scale_sq = options.stiffness_scale * options.stiffness_scale;
  for (double& s2 : stiffness_sq_) s2 *= scale_sq;

  // [K P; P^T 0] [w; a] = [y; 0] with K_ij = phi_j(|c_i - c_j|), P_i = (x_i, y_i, z_i, 1) (or (1)).
  const Eigen::Index m = static_cast<Eigen::Index>(n) + np;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(m, m);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m, 3);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, n, 32), [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t j = range.begin(); j != range.end(); ++j)  // column by column: Eigen is column-major
          for (std::size_t i = 0; i < n; ++i)
            a(i, j) = kernel_value(kernel_, squared_norm(c[i] - c[j]), stiffness_sq_[j]);
      });
  // Smoothing moves the kernel's eigenvalues on the side-condition subspace P^T w = 0 away from 0:
  // that subspace is negative definite for the multiquadric (conditionally negative definite of
  // order 1, Micchelli 1986) and positive definite for r^2 log r, hence the sign.
  const double mean_abs = a.topLeftCorner(m - np, m - np).cwiseAbs().sum() / (static_cast<double>(n) * n);
  const double ridge = (kernel_ == RbfKernel::Multiquadric ? -1.0 : 1.0) * options.regularization * mean_abs;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    a(r, r) += ridge;
    const double p[4] = {c[i].x, c[i].y, c[i].z, 1.0};
    for (int k = 0; k < np; ++k) {
      const double pk = affine ? p[k] : 1.0;
      a(r, n + k) = pk;
      a(n + k, r) = pk;
    }
    rhs(r, 0) = targets[i].x;
    rhs(r, 1) = targets[i].y;
    rhs(r, 2) = targets[i].z;
  }

  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(a);
  const double rcond = lu.rcond();
  if (!(rcond > kMinRcond))
    throw SolverError("RbfInterpolator: the RBF system is singular (reciprocal condition " + format_g(rcond) +
                      "); are the centers coplanar?");
  const Eigen::MatrixXd sol = lu.solve(rhs);
  if (!sol.allFinite()) throw SolverError("RbfInterpolator: the RBF solution is not finite");
  const double residual = (a * sol - rhs).cwiseAbs().maxCoeff();
  const double bound =
      a.cwiseAbs().rowwise().sum().maxCoeff() * sol.cwiseAbs().maxCoeff() + rhs.cwiseAbs().maxCoeff();
  if (!(residual <= kMaxRelativeResidual * bound))
    throw SolverError("RbfInterpolator: the RBF solution fails its residual check (" + format_g(residual) +
                      ")");

  cx_.resize(n), cy_.resize(n), cz_.resize(n), wx_.resize(n), wy_.resize(n), wz_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    cx_[i] = c[i].x, cy_[i] = c[i].y, cz_[i] = c[i].z;
    wx_[i] = sol(r, 0), wy_[i] = sol(r, 1), wz_[i] = sol(r, 2);
  }
  if (affine)
    for (int k = 0; k < 4; ++k) affine_[k] = {sol(n + k, 0), sol(n + k, 1), sol(n + k, 2)};
  else
    affine_[3] = {sol(n, 0), sol(n, 1), sol(n, 2)};
}

Vec3d RbfInterpolator::evaluate(const Vec3d& x) const {
  using Map = Eigen::Map<const Eigen::ArrayXd>;
  const Vec3d p = (x - origin_) / unit_;
  Vec3d f = affine_[0] * p.x + affine_[1] * p.y + affine_[2] * p.z + affine_[3];
  const Eigen::Index n = static_cast<Eigen::Index>(cx_.size());
  // Eigen's array sqrt/log are vectorized (std::sqrt in a plain loop is not, because of errno).
  alignas(16) double buffer[kBlock];
  for (Eigen::Index b = 0; b < n; b += kBlock) {
    const Eigen::Index len = std::min(kBlock, n - b);
    Eigen::Map<Eigen::ArrayXd> phi(buffer, len);
    const Map cx(cx_.data() + b, len), cy(cy_.data() + b, len), cz(cz_.data() + b, len);
    phi = (cx - p.x).square() + (cy - p.y).square() + (cz - p.z).square();
    if (kernel_ == RbfKernel::Multiquadric)
      phi = (phi + Map(stiffness_sq_.data() + b, len)).sqrt();
    else
      phi = (phi > 0).select(0.5 * phi * phi.log(), 0.0);
    f.x += (phi * Map(wx_.data() + b, len)).sum();
    f.y += (phi * Map(wy_.data() + b, len)).sum();
    f.z += (phi * Map(wz_.data() + b, len)).sum();
  }
  return f;
}

void RbfInterpolator::evaluate(std::span<const Vec3f> points, std::span<Vec3f> out) const {
  if (out.size() != points.size())
    throw InvalidInput("RbfInterpolator::evaluate: " + std::to_string(points.size()) +
                       " points but room for " + std::to_string(out.size()));
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i)
                        out[i] = Vec3f(evaluate(Vec3d(points[i])));
                    });
}

}  // namespace skinbank
