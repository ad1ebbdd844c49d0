#pragma once
// A small RAII interface over an Embree 3 triangle scene, so that only embree_scene.cpp includes the
// (slow to compile) Embree headers. Used for ray casts (refinement, paper 001 section 3.3), closest
// points (fit report, ICP, coverage) and box queries (candidate triangles, paper 002 section 2.2.2).
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "core/types.h"

namespace skinbank {

struct RayHit {
  bool hit = false;
  float t = 0;  //!< distance along the unit direction (signed for cast_both_ways)
  std::uint32_t triangle = 0;
  float u = 0, v = 0;        //!< Embree barycentrics: P = (1-u-v) A + u B + v C
  Vec3f geometric_normal{};  //!< unnormalized, from the triangle's winding
};

struct ClosestPoint {
  bool found = false;
  Vec3f point{};
  float distance = 0;
  std::uint32_t triangle = 0;
  //! Where on the triangle: 0 = interior, 1..3 = edge (A-B, B-C, C-A), 4..6 = vertex (A, B, C).
  int feature = 0;
};

//! The barycentric weights (of a, b, c; they sum to 1) of p's projection onto the plane of triangle
//! abc, e.g. of a ClosestPoint on its triangle; (1/3, 1/3, 1/3) for a degenerate triangle.
inline Vec3d barycentric(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d e1 = b - a, e2 = c - a, d = p - a;
  const double d11 = dot(e1, e1), d12 = dot(e1, e2), d22 = dot(e2, e2), den = d11 * d22 - d12 * d12;
  if (!(den > 0)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  const double u = (d22 * dot(d, e1) - d12 * dot(d, e2)) / den,
               v = (d11 * dot(d, e2) - d12 * dot(d, e1)) / den;
  return {1 - u - v, u, v};
}

//! An immutable BVH over one triangle mesh (positions and faces copied once, or borrowed from the
//! caller; Embree reads them in place). Thread-safe for queries after construction. Not copyable.
class TriangleScene {
 public:
  //! How much work the BVH build spends for faster queries: High (Embree's spatial splits) pays off
  //! for millions of queries, Medium builds several times faster for a few hundred thousand. Both
  //! builds are compact (leaves hold triangle indices, not copies of the corners).
  enum class Build { High, Medium };
  //! \throw InvalidInput on an index out of range; SolverError if Embree fails.
  TriangleScene(std::span<const Vec3f> vertices, std::span<const Tri> faces, Build build = Build::High);
  //! Over the caller's arrays, without copies: they must outlive the scene and stay unchanged, and
  //! vertices must have capacity for one more element (Embree reads the last vertex with a 16-byte
  //! load; reserve(size() + 1) gives that).
  //! \throw InvalidInput on an index out of range or a vertex array without that capacity.
  struct Borrow {};
  TriangleScene(Borrow, const std::vector<Vec3f>& vertices, const std::vector<Tri>& faces,
                Build build = Build::High);
  ~TriangleScene();
  TriangleScene(const TriangleScene&) = delete;
  TriangleScene& operator=(const TriangleScene&) = delete;

  std::size_t triangle_count() const;
  //! First hit of the ray origin + t*direction, t in [t_near, t_far]. direction need not be unit; t is
  //! in units of |direction|.
  RayHit cast(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) const;
  //! Nearest hit in either direction along the line within max_distance (paper 000: "both
  //! directions, nearest hit"); t < 0 means behind the origin. direction must be unit length.
  RayHit cast_both_ways(const Vec3f& origin, const Vec3f& unit_direction, float max_distance) const;
  //! cast_both_ways() of parallel lines, one per origin: out[i] is what cast_both_ways(origins[i],
  //! unit_direction, max_distance) returns, the same hits, cast as Embree ray packets (cheaper when
  //! the origins are close together). \pre out.size() >= origins.size().
  void cast_both_ways(std::span<const Vec3f> origins, const Vec3f& unit_direction, float max_distance,
                      std::span<RayHit> out) const;
  //! The closest surface point within max_distance (found == false if none).
  ClosestPoint closest_point(const Vec3f& p, float max_distance) const;
  //! Appends to out the triangles whose bounding box grown by `tolerance` contains p.
  void triangles_near(const Vec3f& p, float tolerance, std::vector<std::uint32_t>& out) const;

  //! Called for each triangle whose BVH bounds come within `radius` of the query point; it may shrink
  //! radius (then returns true) to stop the search from visiting farther triangles.
  using Visitor = bool (*)(void* user, std::uint32_t triangle, float& radius);
  //! Visits (a superset of) the triangles within Euclidean distance `radius` of p.
  void visit_near(const Vec3f& p, float radius, Visitor visitor, void* user) const;

  struct Impl;  //!< opaque; public only so that Embree callbacks in the .cpp can name it

 private:
  void build_scene(Build build);  // the device, the scene and its build over impl_'s arrays

  std::unique_ptr<Impl> impl_;
};

//! The version of the Embree library the scenes are built with, e.g. "3.13.5".
const char* embree_version();

//! Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5), with the feature
//! code of ClosestPoint.
Vec3f closest_point_on_triangle(const Vec3f& p, const Vec3f& a, const Vec3f& b, const Vec3f& c, int* feature);

}  // namespace skinbank
