#include "compute/base_fitting.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>

#include "compute/core/errors.h"
#include "compute/vertex_normals.h"

namespace skinbank {

Vec3d template_axis_point(const Mesh& template_mesh) {
  // Kasa circle fit: x^2 + z^2 + D x + E z + F = 0, linear least squares.
  const std::size_t n = template_mesh.vertices.size();
  Eigen::MatrixXd a(n, 3);
  Eigen::VectorXd b(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3f& p = template_mesh.vertices[i];
    a(i, 0) = p.x;
    a(i, 1) = p.z;
    a(i, 2) = 1;
    b(i) = -(double(p.x) * p.x + double(p.z) * p.z);
  }
  const Eigen::Vector3d s = a.colPivHouseholderQr().solve(b);
  return {-s(0) / 2, 0, -s(1) / 2};
}

BaseFit fit_base_model(const Mesh& template_mesh, const FeatureMatch& matches, const SubdivisionHierarchy& hierarchy,
                       const TriangleScene& scan, const FitOptions& options) {
  const std::size_t m = matches.template_vertices.size();
  if (m != matches.scan_points.size()) throw InvalidInput("fit: feature point lists differ in length");
  if (m < 6) throw InvalidInput("fit: " + std::to_string(m) + " feature points matched, at least 6 are needed");
  std::vector<Vec3d> from(m), to(m);
  for (std::size_t i = 0; i < m; ++i) {
    if (matches.template_vertices[i] >= template_mesh.vertices.size())
      throw InvalidInput("fit: feature vertex " + std::to_string(matches.template_vertices[i]) + " out of range");
    if (!is_finite(matches.scan_points[i])) throw InvalidInput("fit: a scan feature point is not finite");
    from[i] = Vec3d(template_mesh.vertices[matches.template_vertices[i]]);
    to[i] = Vec3d(matches.scan_points[i]);
  }
  BaseFit fit;
  // Step 1: normalize (similarity template -> scan).
  fit.to_scan = fit_similarity(from, to);

  // Step 2: RBF from the aligned feature points to the scan's, evaluated at every template vertex.
  std::vector<Vec3d> centers(m);
  for (std::size_t i = 0; i < m; ++i) centers[i] = fit.to_scan.apply(from[i]);
  const RbfInterpolator rbf(centers, to, options.rbf);
  fit.deformed_template.resize(template_mesh.vertices.size());
  for (std::size_t i = 0; i < template_mesh.vertices.size(); ++i)
    fit.deformed_template[i] = Vec3f(rbf.evaluate(fit.to_scan.apply(Vec3d(template_mesh.vertices[i]))));

  // Step 3: Loop subdivision to base level.
  fit.base = hierarchy.to_base(fit.deformed_template);

  // Step 4: refinement onto the scan.
  Box3f box;
  for (const Vec3f& p : fit.deformed_template) box.add(p);
  const float max_dist = float(options.max_projection * box.diagonal());
  const std::vector<Vec3f> normals = area_weighted_normals(fit.base, hierarchy.base_faces());
  const Vec3d axis_point = fit.to_scan.apply(template_axis_point(template_mesh));
  const Vec3d axis_dir = normalized(fit.to_scan.apply_linear({0, 1, 0}));
  std::atomic<std::size_t> projected{0};
  std::vector<Vec3f> refined = fit.base;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, fit.base.size()), [&](const auto& r) {
    std::size_t local = 0;
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Vec3f p = fit.base[i];
      Vec3f dir = normals[i];
      if (options.projection == Projection::Cylindrical) {
        const Vec3d rel = Vec3d(p) - axis_point;
        dir = Vec3f(normalized(rel - axis_dir * dot(rel, axis_dir)));
      }
      if (squared_norm(dir) == 0.f) continue;
      const RayHit hit = scan.cast_both_ways(p, dir, max_dist);
      if (!hit.hit) continue;
      const Vec3f ng = normalized(hit.geometric_normal);
      if (std::abs(dot(ng, normals[i])) < options.min_normal_agreement) continue;
      refined[i] = p + dir * hit.t;
      ++local;
    }
    projected += local;
  });
  fit.base = std::move(refined);
  fit.projected = projected;
  fit.kept = fit.base.size() - fit.projected;
  return fit;
}

FitDistances distances_to_scan(std::span<const Vec3f> points, const TriangleScene& scan) {
  struct Acc {
    double sum = 0, max = 0;
  };
  const Acc acc = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, points.size()), Acc{},
      [&](const auto& r, Acc a) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const ClosestPoint c = scan.closest_point(points[i], INFINITY);
          const double d = c.found ? c.distance : 0.0;
          a.sum += d * d;
          a.max = std::max(a.max, d);
        }
        return a;
      },
      [](Acc a, const Acc& b) { return Acc{a.sum + b.sum, std::max(a.max, b.max)}; });
  FitDistances out;
  if (!points.empty()) out.rms = std::sqrt(acc.sum / double(points.size()));
  out.max = acc.max;
  return out;
}

}  // namespace skinbank
