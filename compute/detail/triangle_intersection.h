#pragma once
// Exact-sign triangle/triangle intersection of two triangles of one mesh, used by the printability
// check (compute/print/print_check.h) and the self-intersection test of exaggerated base models
// (compute/self_intersection.h). Determinant signs are trusted only beyond Shewchuk's static rounding
// bound ("Adaptive precision floating-point arithmetic and fast robust geometric predicates", 1997,
// section 4.3); closer to touching counts as touching, so the test errs on the side of reporting.
#include <span>

#include "core/types.h"

namespace skinbank {

//! Do triangles ta and tb meet other than in what they share by index (a common corner or edge)?
//! Two triangles sharing an edge meet only when folded flat onto each other; the same triangle twice
//! meets itself. \pre every index < vertices.size()
bool triangles_intersect(std::span<const Vec3f> vertices, const Tri& ta, const Tri& tb);

}  // namespace skinbank
