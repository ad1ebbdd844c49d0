#include "compute/nonrigid_refinement.h"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "compute/vertex_normals.h"
#include "core/errors.h"

namespace skinbank {
namespace {

// Cotangent weights below this are raised to it: an obtuse pair of angles gives a negative weight,
// which can make the ARAP system indefinite (Sorkine & Alexa use the weights as they are on meshes
// without such pairs).
constexpr double kMinWeight = 1e-2;

struct Neighbour {
  std::uint32_t vertex;
  double weight;
};

//! Each vertex's one-ring with the edge's cotangent weight 0.5 (cot alpha + cot beta) on `rest`.
std::vector<std::vector<Neighbour>> cotangent_rings(std::span<const Vec3f> rest, std::span<const Tri> faces) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, double> weight;
  for (const Tri& t : faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3], c = t[(k + 2) % 3];
      const Vec3d u = Vec3d(rest[a]) - Vec3d(rest[c]), v = Vec3d(rest[b]) - Vec3d(rest[c]);
      const double s = norm(cross(u, v));
      const double cot = s > 0 ? dot(u, v) / s : 0.0;
      weight[{std::min(a, b), std::max(a, b)}] += 0.5 * cot;
    }
  std::vector<std::vector<Neighbour>> ring(rest.size());
  for (const auto& [edge, w] : weight) {
    const double clamped = std::max(w, kMinWeight);
    ring[edge.first].push_back({edge.second, clamped});
    ring[edge.second].push_back({edge.first, clamped});
  }
  return ring;
}

Eigen::Vector3d eigen(const Vec3d& v) { return {v.x, v.y, v.z}; }

}  // namespace

NonrigidResult refine_nonrigid(std::span<const Vec3f> rest, std::span<const Vec3f> start,
                               std::span<const Tri> faces, std::span<const std::uint32_t> feature_vertices,
                               std::span<const Vec3f> feature_targets, const TriangleScene& scan,
                               const NonrigidOptions& options) {
  const std::size_t n = start.size();
  if (rest.size() != n) throw InvalidInput("nonrigid refinement: rest and start shapes differ in size");
  if (feature_vertices.size() != feature_targets.size())
    throw InvalidInput("nonrigid refinement: feature point lists differ in length");
  for (const std::uint32_t v : feature_vertices)
    if (v >= n)
      throw InvalidInput("nonrigid refinement: feature vertex " + std::to_string(v) + " out of range");
  for (const Tri& t : faces)
    for (const std::uint32_t v : t)
      if (v >= n)
        throw InvalidInput("nonrigid refinement: face vertex " + std::to_string(v) + " out of range");
  if (options.iterations < 1 || !(options.data_weight >= 0) || !(options.feature_weight > 0) ||
      !(options.max_distance > 0) || !(options.robust_scale > 0))
    throw InvalidInput("nonrigid refinement: options out of range");

  NonrigidResult result;
  result.vertices.assign(start.begin(), start.end());
  if (n == 0 || faces.empty()) return result;

  const std::vector<std::vector<Neighbour>> ring = cotangent_rings(rest, faces);
  double weight_sum = 0, edge_sum = 0;
  std::size_t edge_count = 0;
  std::vector<double> diagonal(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (const Neighbour& nb : ring[i]) {
      diagonal[i] += nb.weight;
      edge_sum += norm(Vec3d(rest[i]) - Vec3d(rest[nb.vertex]));
      ++edge_count;
    }
  for (const double d : diagonal) weight_sum += d;
  const double unit_weight = weight_sum / double(n);
  const double sigma = options.robust_scale * (edge_count ? edge_sum / double(edge_count) : 1.0);
  Box3f box;
  for (const Vec3f& p : start) box.add(p);
  const float reach = float(options.max_distance * box.diagonal());

  std::vector<char> is_feature(n, 0);
  std::vector<Eigen::Vector3d> target_sum(n, Eigen::Vector3d::Zero());
  std::vector<int> target_count(n, 0);
  for (std::size_t k = 0; k < feature_vertices.size(); ++k) {
    is_feature[feature_vertices[k]] = 1;
    target_sum[feature_vertices[k]] += eigen(Vec3d(feature_targets[k]));
    ++target_count[feature_vertices[k]];
  }
  const double feature_w = options.feature_weight * unit_weight;
  const double data_w = options.data_weight * unit_weight;

  std::vector<Eigen::Matrix3d> rotation(n, Eigen::Matrix3d::Identity());
  std::vector<Eigen::Vector3d> scan_normal(n), scan_point(n);
  std::vector<double> confidence(n, 0.0);
  std::vector<Vec3f>& x = result.vertices;
  for (int iteration = 0; iteration < options.iterations; ++iteration) {
    // Local step: the rotation that best takes each rest one-ring onto the current one (Sorkine &
    // Alexa section 3: R_i = V U^T from the SVD of the weighted covariance, a reflection turned).
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
      Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
      for (const Neighbour& nb : ring[i]) {
        const Eigen::Vector3d e = eigen(Vec3d(rest[i]) - Vec3d(rest[nb.vertex]));
        const Eigen::Vector3d f = eigen(Vec3d(x[i]) - Vec3d(x[nb.vertex]));
        s += nb.weight * e * f.transpose();
      }
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(s, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d u = svd.matrixU();
      Eigen::Matrix3d r = svd.matrixV() * u.transpose();
      if (r.determinant() < 0) {
        u.col(2) *= -1;
        r = svd.matrixV() * u.transpose();
      }
      rotation[i] = r;
    });
    // Data: each vertex's normal ray on the scan, both ways, within reach and with agreeing normals.
    const std::vector<Vec3f> normals = area_weighted_normals(x, faces);
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
      confidence[i] = 0;
      if (is_feature[i] || squared_norm(normals[i]) == 0.f) return;
      const RayHit h = scan.cast_both_ways(x[i], normals[i], reach);
      if (!h.hit) return;
      const Vec3d sn = normalized(Vec3d(h.geometric_normal));
      if (std::abs(dot(sn, Vec3d(normals[i]))) < options.min_normal_agreement) return;
      const double r = h.t / sigma;
      confidence[i] = 1.0 / ((1 + r * r) * (1 + r * r));
      scan_normal[i] = eigen(sn);
      scan_point[i] = eigen(Vec3d(x[i]) + Vec3d(normals[i]) * double(h.t));
    });
    // Global step: (L (x) I3 + features + data) x = ARAP right-hand side + feature and data targets.
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(n * 9 + 6 * edge_count);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(Eigen::Index(3 * n));
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Matrix3d block = diagonal[i] * Eigen::Matrix3d::Identity();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      for (const Neighbour& nb : ring[i]) {
        const Eigen::Vector3d e = eigen(Vec3d(rest[i]) - Vec3d(rest[nb.vertex]));
        b += 0.5 * nb.weight * (rotation[i] + rotation[nb.vertex]) * e;
        for (int c = 0; c < 3; ++c)
          entries.emplace_back(Eigen::Index(3 * i + c), Eigen::Index(3 * nb.vertex + c), -nb.weight);
      }
      if (target_count[i] > 0) {
        block += feature_w * target_count[i] * Eigen::Matrix3d::Identity();
        b += feature_w * target_sum[i];
      }
      if (confidence[i] > 0) {
        const double w = data_w * confidence[i];
        block += w * scan_normal[i] * scan_normal[i].transpose();
        b += w * scan_normal[i] * scan_normal[i].dot(scan_point[i]);
      }
      for (int r = 0; r < 3; ++r) {
        rhs(Eigen::Index(3 * i + r)) = b(r);
        for (int c = 0; c < 3; ++c)
          entries.emplace_back(Eigen::Index(3 * i + r), Eigen::Index(3 * i + c), block(r, c));
      }
    }
    Eigen::SparseMatrix<double> a(Eigen::Index(3 * n), Eigen::Index(3 * n));
    a.setFromTriplets(entries.begin(), entries.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
    if (solver.info() != Eigen::Success)
      throw SolverError("nonrigid refinement: the deformation system cannot be factorized");
    const Eigen::VectorXd solution = solver.solve(rhs);
    if (solver.info() != Eigen::Success || !solution.allFinite())
      throw SolverError("nonrigid refinement: the deformation system has no finite solution");
    for (std::size_t i = 0; i < n; ++i)
      x[i] = Vec3f(Vec3d{solution(Eigen::Index(3 * i)), solution(Eigen::Index(3 * i + 1)),
                         solution(Eigen::Index(3 * i + 2))});
  }
  result.pulled =
      std::size_t(std::count_if(confidence.begin(), confidence.end(), [](double c) { return c > 0; }));
  double sq = 0;
  for (std::size_t k = 0; k < feature_vertices.size(); ++k)
    sq += squared_norm(Vec3d(x[feature_vertices[k]]) - Vec3d(feature_targets[k]));
  if (!feature_vertices.empty()) result.feature_rms = std::sqrt(sq / double(feature_vertices.size()));
  return result;
}

}  // namespace skinbank
