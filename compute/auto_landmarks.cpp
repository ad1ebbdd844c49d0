#include "compute/auto_landmarks.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace skinbank {

AutoLandmarks estimate_landmarks(const Mesh& template_mesh, std::span<const std::uint32_t> feature_vertices,
                                 std::span<const Vec3f> scan_vertices, const TriangleScene& scan,
                                 const AutoLandmarkOptions& options) {
  if (scan_vertices.empty()) throw InvalidInput("automatic landmarks: the scan has no vertices");
  const Vec3d up = normalized(Vec3d(options.up));
  Vec3d front = Vec3d(options.front);
  front = normalized(front - up * dot(front, up));
  if (squared_norm(up) == 0 || squared_norm(front) == 0)
    throw InvalidInput("automatic landmarks: --up and --front must be non-zero and not parallel");
  const Vec3d right = cross(up, front);  // the template's +x

  AutoLandmarks out;
  // Rotation: template x, y, z -> right, up, front (columns).
  out.initial.rotation = {right.x, up.x, front.x, right.y, up.y, front.y, right.z, up.z, front.z};
  // Scale from the widths across the face (template x extent vs the scan's extent along `right`).
  double tlo = INFINITY, thi = -INFINITY, slo = INFINITY, shi = -INFINITY;
  for (const Vec3f& p : template_mesh.vertices) {
    tlo = std::min(tlo, double(p.x));
    thi = std::max(thi, double(p.x));
  }
  double best_front = -INFINITY;
  Vec3d front_point{};
  for (const Vec3f& p : scan_vertices) {
    const Vec3d q(p);
    const double r = dot(q, right);
    slo = std::min(slo, r);
    shi = std::max(shi, r);
    const double f = dot(q, front);
    if (f > best_front) {
      best_front = f;
      front_point = q;
    }
  }
  if (!(thi > tlo) || !(shi > slo)) throw InvalidInput("automatic landmarks: the scan or template is flat");
  out.initial.scale = (shi - slo) / (thi - tlo);
  // Translation: the template's front-most vertex (the nose tip) onto the scan's front-most point.
  std::size_t tip = 0;
  for (std::size_t i = 1; i < template_mesh.vertices.size(); ++i)
    if (template_mesh.vertices[i].z > template_mesh.vertices[tip].z) tip = i;
  out.initial.translation = {0, 0, 0};
  out.initial.translation = front_point - out.initial.apply(Vec3d(template_mesh.vertices[tip]));
  return icp_landmarks(template_mesh, feature_vertices, scan, out.initial, options);
}

AutoLandmarks icp_landmarks(const Mesh& template_mesh, std::span<const std::uint32_t> feature_vertices,
                            const TriangleScene& scan, const SimilarityTransform& initial,
                            const AutoLandmarkOptions& options) {
  AutoLandmarks out;
  out.initial = initial;
  // ICP over the template vertices.
  const std::size_t n = template_mesh.vertices.size();
  std::vector<Vec3d> src(n);
  for (std::size_t i = 0; i < n; ++i) src[i] = Vec3d(template_mesh.vertices[i]);
  SimilarityTransform t = out.initial;
  std::vector<Vec3d> target(n);
  std::vector<double> dist(n);
  double previous = INFINITY;
  for (int it = 0; it < options.icp_iterations; ++it) {
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
      const ClosestPoint c = scan.closest_point(t.apply(Vec3f(src[i])), INFINITY);
      target[i] = c.found ? Vec3d(c.point) : t.apply(src[i]);
      dist[i] = c.found ? c.distance : INFINITY;
    });
    std::vector<double> sorted = dist;
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    const double limit = std::max(sorted[n / 2] * options.trim, 1e-12);
    std::vector<Vec3d> from, to;
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (dist[i] <= limit) {
        from.push_back(src[i]);
        to.push_back(target[i]);
        sum += dist[i] * dist[i];
      }
    if (from.size() < 6)
      throw SolverError("automatic landmarks: ICP lost the scan (too few correspondences)");
    out.icp_rms = std::sqrt(sum / double(from.size()));
    t = fit_similarity(from, to);
    out.iterations = it + 1;
    if (std::abs(previous - out.icp_rms) <= 1e-6 * out.icp_rms) break;
    previous = out.icp_rms;
  }
  out.aligned = t;
  out.points.resize(feature_vertices.size());
  for (std::size_t k = 0; k < feature_vertices.size(); ++k) {
    if (feature_vertices[k] >= n) throw InvalidInput("automatic landmarks: feature vertex out of range");
    const Vec3f p = t.apply(template_mesh.vertices[feature_vertices[k]]);
    const ClosestPoint c = scan.closest_point(p, INFINITY);
    out.points[k] = c.found ? c.point : p;
  }
  return out;
}

}  // namespace skinbank
