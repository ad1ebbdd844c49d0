#pragma once
// Dense correspondence between two fits of scans that share one topology (ICT-FaceKit identities and
// their expressions): every base vertex of the first fit that lies on its scan is located on that
// scan's triangle by its barycentrics, carried by them to the second scan (same triangle, same
// barycentrics: the same point of the skin), and measured against where the second fit put the same
// base vertex. Used by expression_correspondence and its test.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "compute/embree_scene.h"
#include "core/types.h"

namespace skinbank::bench {

//! A point of a mesh's surface: its triangle and barycentrics, P = (1-u-v) A + u B + v C.
struct SurfacePlace {
  std::uint32_t triangle = 0;
  double u = 0, v = 0;
  bool found = false;
};

//! Where p lies on `mesh` (whose BVH is `scene`): its closest point, within `reach`.
inline SurfacePlace locate(const TriangleScene& scene, const Mesh& mesh, const Vec3f& p, float reach) {
  SurfacePlace place;
  const ClosestPoint c = scene.closest_point(p, reach);
  if (!c.found) return place;
  const Tri& t = mesh.faces[c.triangle];
  const Vec3d w = barycentric(Vec3d(c.point), Vec3d(mesh.vertices[t[0]]), Vec3d(mesh.vertices[t[1]]),
                              Vec3d(mesh.vertices[t[2]]));
  place.u = w.y;
  place.v = w.z;
  place.triangle = c.triangle;
  place.found = true;
  return place;
}

inline Vec3d position(const Mesh& mesh, const SurfacePlace& p) {
  const Tri& t = mesh.faces[p.triangle];
  return Vec3d(mesh.vertices[t[0]]) * (1 - p.u - p.v) + Vec3d(mesh.vertices[t[1]]) * p.u +
         Vec3d(mesh.vertices[t[2]]) * p.v;
}

//! One fit of one scan: the scan, its BVH, the base model and which base vertices lie on the scan
//! (within `on_surface`).
struct FittedScan {
  const Mesh* scan = nullptr;
  const TriangleScene* scene = nullptr;
  std::span<const Vec3f> base;
  std::vector<std::uint8_t> on;
};

inline FittedScan fitted_scan(const Mesh& scan, const TriangleScene& scene, std::span<const Vec3f> base,
                              float on_surface) {
  FittedScan f{&scan, &scene, base, std::vector<std::uint8_t>(base.size())};
  for (std::size_t i = 0; i < base.size(); ++i) f.on[i] = scene.closest_point(base[i], on_surface).found;
  return f;
}

//! Per base vertex of `from`, the distance of correspondence_distances below (in scan units), NaN
//! where the vertex does not lie on both scans or its place is not found: a heat map over the base.
//! \pre both scans share one topology and both fits one base connectivity.
inline std::vector<double> correspondence_field(const FittedScan& from, const FittedScan& to,
                                                float on_surface) {
  std::vector<double> d(std::min(from.base.size(), to.base.size()), NAN);
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (!from.on[i] || !to.on[i]) continue;
    const SurfacePlace p = locate(*from.scene, *from.scan, from.base[i], on_surface);
    if (p.found) d[i] = norm(position(*to.scan, p) - Vec3d(to.base[i]));
  }
  return d;
}

//! The field's distances where it has one (the base vertices on both scans), in vertex order.
inline std::vector<double> measured(std::span<const double> field) {
  std::vector<double> d;
  for (const double x : field)
    if (!std::isnan(x)) d.push_back(x);
  return d;
}

//! The distances, in scan units, over the base vertices that lie on both scans (see the file comment).
//! \pre both scans share one topology and both fits one base connectivity.
inline std::vector<double> correspondence_distances(const FittedScan& from, const FittedScan& to,
                                                    float on_surface) {
  return measured(correspondence_field(from, to, on_surface));
}

}  // namespace skinbank::bench
