#pragma once
// Area-weighted vertex normals (sum of un-normalized face normals, i.e. each face weighted by twice its
// area), normalized; the normals of the domain (method.md, "domain").
#include <span>
#include <vector>

#include "compute/core/types.h"

namespace skinbank {

//! One unit normal per vertex; a vertex of no (or only degenerate) faces gets (0,0,0). The face
//! normal of (a, b, c) is (b - a) x (c - a), so counter-clockwise faces give outward normals and
//! reversing every face negates every normal exactly.
//! \throw InvalidInput if a face refers to a vertex >= vertices.size().
std::vector<Vec3f> area_weighted_normals(std::span<const Vec3f> vertices, std::span<const Tri> faces);

}  // namespace skinbank
