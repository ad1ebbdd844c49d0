#pragma once
// Area-weighted vertex normals (sum of un-normalized face normals, i.e. each face weighted by twice its
// area), normalized; the normals of the domain (method.md, "domain").
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.h"

namespace skinbank {

//! One unit normal per vertex; a vertex of no (or only degenerate) faces gets (0,0,0). The face
//! normal of (a, b, c) is (b - a) x (c - a), so counter-clockwise faces give outward normals and
//! reversing every face negates every normal exactly.
//! \throw InvalidInput if a face refers to a vertex >= vertices.size().
std::vector<Vec3f> area_weighted_normals(std::span<const Vec3f> vertices, std::span<const Tri> faces);

//! The same normals with the faces given in pieces (a mesh streamed in chunks): add() each piece, then
//! normals(). Holds one double-precision sum per vertex (24 bytes) until then. Gives bit-identical
//! results to area_weighted_normals() for the same faces in the same order.
class NormalAccumulator {
 public:
  explicit NormalAccumulator(std::span<const Vec3f> vertices);
  //! 	hrow InvalidInput if a face refers to a vertex >= vertices.size() (faces are numbered over all
  //! calls, so the message names the face's position in the whole mesh).
  void add(std::span<const Tri> faces);
  //! The unit normals; the accumulator is spent afterwards (its sums are released).
  std::vector<Vec3f> normals() &&;

 private:
  std::span<const Vec3f> vertices_;
  std::vector<Vec3d> sum_;
  std::uint64_t faces_seen_ = 0;
};

}  // namespace skinbank
