// Area-weighted vertex normals: each face adds its un-normalized normal (b - a) x (c - a), whose length
// is twice its area, to its three vertices (the "domain" normals of paper 000 section 5 and
// method.md). Serial on purpose: on a 57K-triangle domain the whole pass is well under a millisecond,
// less than the cost of a parallel scatter with per-thread accumulators.
#include "compute/vertex_normals.h"

#include <string>

#include "compute/core/errors.h"

namespace skinbank {

std::vector<Vec3f> area_weighted_normals(std::span<const Vec3f> vertices, std::span<const Tri> faces) {
  const std::size_t n = vertices.size();
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (std::uint32_t v : faces[f])
      if (v >= n)
        throw InvalidInput("area_weighted_normals: face " + std::to_string(f) + " refers to vertex " +
                           std::to_string(v) + " of " + std::to_string(n));

  // Double accumulation: the cross product of float edge vectors loses digits on thin triangles far
  // from the origin, and the sums over a fan would add float rounding on top.
  std::vector<Vec3d> sum(n);
  for (const Tri& t : faces) {
    const Vec3d a(vertices[t[0]]), b(vertices[t[1]]), c(vertices[t[2]]);
    const Vec3d fn = cross(b - a, c - a);
    sum[t[0]] += fn;
    sum[t[1]] += fn;
    sum[t[2]] += fn;
  }
  std::vector<Vec3f> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = Vec3f(normalized(sum[i]));
  return out;
}

}  // namespace skinbank
