// Area-weighted vertex normals: each face adds its un-normalized normal (b - a) x (c - a), whose length
// is twice its area, to its three vertices (the "domain" normals of paper 000 section 5 and
// method.md). Serial on purpose: on a 57K-triangle domain the whole pass is well under a millisecond,
// less than the cost of a parallel scatter with per-thread accumulators.
#include "compute/vertex_normals.h"

#include <string>

#include "core/errors.h"

namespace skinbank {

NormalAccumulator::NormalAccumulator(std::span<const Vec3f> vertices)
    : vertices_(vertices), sum_(vertices.size()) {}

void NormalAccumulator::add(std::span<const Tri> faces) {
  const std::size_t n = vertices_.size();
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (std::uint32_t v : faces[f])
      if (v >= n)
        throw InvalidInput("area_weighted_normals: face " + std::to_string(faces_seen_ + f) +
                           " refers to vertex " + std::to_string(v) + " of " + std::to_string(n));
  // Double accumulation: the cross product of float edge vectors loses digits on thin triangles far
  // from the origin, and the sums over a fan would add float rounding on top.
  for (const Tri& t : faces) {
    const Vec3d a(vertices_[t[0]]), b(vertices_[t[1]]), c(vertices_[t[2]]);
    const Vec3d fn = cross(b - a, c - a);
    sum_[t[0]] += fn;
    sum_[t[1]] += fn;
    sum_[t[2]] += fn;
  }
  faces_seen_ += faces.size();
}

std::vector<Vec3f> NormalAccumulator::normals() && {
  std::vector<Vec3f> out(sum_.size());
  for (std::size_t i = 0; i < sum_.size(); ++i) out[i] = Vec3f(normalized(sum_[i]));
  std::vector<Vec3d>().swap(sum_);
  return out;
}

std::vector<Vec3f> area_weighted_normals(std::span<const Vec3f> vertices, std::span<const Tri> faces) {
  NormalAccumulator acc(vertices);
  acc.add(faces);
  return std::move(acc).normals();
}

}  // namespace skinbank
