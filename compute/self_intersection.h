#pragma once
// Does a triangle mesh intersect itself? Broad phase: an Embree BVH over the triangles, queried with
// each triangle's bounding sphere; narrow phase: the exact-sign triangle/triangle test
// (compute/detail/triangle_intersection.h). Used to check exaggerated base models (paper 000 section 6:
// a large factor folds the caricature through itself) and to find the largest safe factor.
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/types.h"

namespace skinbank {

struct SelfIntersections {
  std::uint64_t pairs = 0;  //!< intersecting pairs (beyond shared corners/edges)
  std::vector<std::pair<std::uint32_t, std::uint32_t>> examples;  //!< up to `max_examples` pairs (i < j)
};

//! Counts the pairs of triangles that meet other than in a shared corner or edge, and lists up to
//! max_examples of them (sorted). Parallel (TBB).
//! \throw InvalidInput on an index out of range.
SelfIntersections find_self_intersections(std::span<const Vec3f> vertices, std::span<const Tri> faces,
                                          std::size_t max_examples = 8);

struct SafeFactor {
  bool requested_ok = false;  //!< the shape at the requested factor has no new self-intersection
  std::uint64_t pairs = 0;    //!< intersecting pairs at the requested factor away from the folds of factor 0
  std::uint64_t base_pairs = 0;  //!< intersecting pairs of the shape at factor 0 (a fitted base can
                                 //!< already meet itself where the scan pinches it, e.g. a closed mouth)
  double largest_safe = 0;       //!< the largest factor (same sign as requested) found free of new ones
  int evaluations = 0;           //!< shapes tested
};

//! Bisection on the factor f in [0, requested] for the largest f whose shape(f) has no
//! self-intersection beyond those of shape(0) (pairs of triangles that touch, or share a vertex with,
//! a triangle intersecting at factor 0 are left out), to a relative tolerance (assumes intersections, once
//! they appear, stay as f grows, as for an exaggeration that pushes vertices along fixed directions).
//! \param shape vertex positions at factor f (same vertex count for every f).
SafeFactor largest_safe_factor(const std::function<std::vector<Vec3f>(double)>& shape,
                               std::span<const Tri> faces, double requested, double tolerance = 1e-3);

}  // namespace skinbank
