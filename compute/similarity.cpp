// Least-squares similarity between corresponding point sets. S. Umeyama, "Least-squares estimation of
// transformation parameters between two point patterns", IEEE PAMI 13(4), 1991: with the centered
// cross-covariance Sigma = U D V^T, R = U S V^T where S = diag(1, 1, det(U) det(V)) forces a proper
// rotation, scale c = tr(D S) / sigma_x^2 and t = mu_y - c R mu_x. The optimum is unique iff
// rank(Sigma) >= 2 (in 3D), which is the degeneracy test below.
#include "compute/similarity.h"

#include <Eigen/Dense>
#include <cmath>
#include <string>

#include "core/errors.h"

namespace skinbank {

namespace {

Eigen::Matrix3d to_matrix(const std::array<double, 9>& r) {
  Eigen::Matrix3d m;
  m << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
  return m;
}

std::array<double, 9> to_row_major(const Eigen::Matrix3d& m) {
  return {m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)};
}

Eigen::Vector3d to_vector(const Vec3d& v) { return {v.x, v.y, v.z}; }
Vec3d to_vec3d(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// Second singular value below this fraction of the first: the points are (numerically) collinear
// and the rotation about their line is undetermined.
constexpr double kRankTolerance = 1e-10;

}  // namespace

Vec3d SimilarityTransform::apply(const Vec3d& x) const { return apply_linear(x) + translation; }

Vec3d SimilarityTransform::apply_linear(const Vec3d& x) const {
  const auto& r = rotation;
  return {scale * (r[0] * x.x + r[1] * x.y + r[2] * x.z), scale * (r[3] * x.x + r[4] * x.y + r[5] * x.z),
          scale * (r[6] * x.x + r[7] * x.y + r[8] * x.z)};
}

SimilarityTransform SimilarityTransform::inverse() const {
  // x = (1/s) R^T (y - t)
  SimilarityTransform inv;
  inv.scale = 1.0 / scale;
  const Eigen::Matrix3d rt = to_matrix(rotation).transpose();
  inv.rotation = to_row_major(rt);
  inv.translation = to_vec3d(-inv.scale * (rt * to_vector(translation)));
  return inv;
}

SimilarityTransform SimilarityTransform::compose(const SimilarityTransform& other) const {
  // s1 R1 (s2 R2 x + t2) + t1
  SimilarityTransform c;
  c.scale = scale * other.scale;
  c.rotation = to_row_major(to_matrix(rotation) * to_matrix(other.rotation));
  c.translation = apply(other.translation);
  return c;
}

SimilarityTransform fit_similarity(std::span<const Vec3d> from, std::span<const Vec3d> to) {
  if (from.size() != to.size())
    throw InvalidInput("fit_similarity: " + std::to_string(from.size()) + " source points but " +
                       std::to_string(to.size()) + " target points");
  if (from.size() < 3)
    throw InvalidInput("fit_similarity: " + std::to_string(from.size()) + " point pairs, at least 3 needed");
  for (std::size_t i = 0; i < from.size(); ++i)
    if (!is_finite(from[i]) || !is_finite(to[i]))
      throw InvalidInput("fit_similarity: point pair " + std::to_string(i) + " is not finite");

  const double n = static_cast<double>(from.size());
  Eigen::Vector3d mu_x = Eigen::Vector3d::Zero(), mu_y = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < from.size(); ++i) {
    mu_x += to_vector(from[i]);
    mu_y += to_vector(to[i]);
  }
  mu_x /= n;
  mu_y /= n;
  double var_x = 0;
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < from.size(); ++i) {
    const Eigen::Vector3d dx = to_vector(from[i]) - mu_x, dy = to_vector(to[i]) - mu_y;
    var_x += dx.squaredNorm();
    sigma += dy * dx.transpose();
  }
  var_x /= n;
  sigma /= n;
  if (!(var_x > 0)) throw SolverError("fit_similarity: the source points all coincide");

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();  // descending
  if (!(d(0) > 0) || d(1) <= kRankTolerance * d(0))
    throw SolverError("fit_similarity: the points are collinear or coincident; the rotation is undetermined");
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  Eigen::Vector3d s(1, 1, 1);
  if (u.determinant() * v.determinant() < 0) s(2) = -1;  // reflection: flip the weakest axis
  const Eigen::Matrix3d r = u * s.asDiagonal() * v.transpose();

  SimilarityTransform out;
  out.scale = d.dot(s) / var_x;
  if (!(out.scale > 0) || !std::isfinite(out.scale))
    throw SolverError("fit_similarity: no similarity with positive scale fits these points");
  out.rotation = to_row_major(r);
  out.translation = to_vec3d(mu_y - out.scale * (r * mu_x));
  return out;
}

}  // namespace skinbank
