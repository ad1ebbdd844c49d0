#pragma once
// The simplified model of paper 000 (section 4, two-stage parameterization, sections 5.4-5.5): a
// shape-preserving simplification of the scan of about 2,000 triangles, the bridge between the scan
// and the base model. Made from the bounded-memory clustering proxy of refinement (vertex_clustering.h)
// simplified further with meshoptimizer's quadric edge collapse (A. Kapoulkine, meshoptimizer; after
// Garland & Heckbert 1997), then made manifold so that it can be Loop-subdivided.
//
// Folds are dropped. The clustering proxy, and the sloppy (vertex grid) simplifier used when edge
// collapse stalls, leave places where the model folds back onto itself: two faces on one edge whose
// normals are nearly opposite (on the 4M-triangle input's model 68 edges with cos below -0.5, at the
// temple and the chin among others). Scan vertices mapped next to such an edge carry their offsets
// along normals that swing across it, and any change of the model (a transfer onto another base)
// swings them further: igea's skin on f26 with two stages stretched 152 edges of the 4M input past 5
// times, worst 22. The faces on both sides of every such edge are removed (then the model is made
// manifold again, until no fold is left); the scan vertices over them are unmapped and placed by
// detail correction, like the vertices of any hole (igea: 240, the 4M input: 123,277 instead of
// 51,783), and the transfer stretches no edge past 2.6 times.
#include <cstdint>
#include <span>
#include <vector>

#include "compute/loop_subdivision.h"
#include "compute/point_to_surface.h"
#include "core/types.h"

namespace skinbank {

struct SimplifyOptions {
  std::size_t target_triangles = 2000;  //!< the papers' ~2K triangles
  //! Folds: the two faces on an edge whose normals make a cos below this (-0.5: a fold sharper than
  //! 120 degrees between the faces' normals) are dropped; -1 keeps every face.
  double min_dihedral_cos = -0.5;
};

//! A manifold simplification of `mesh` with about target_triangles triangles: degenerate and
//! duplicate faces and faces beyond the second on an edge are dropped, vertices where several fans
//! meet are split, unused vertices removed, folds dropped (SimplifyOptions::min_dihedral_cos).
//! \throw InvalidInput when the mesh has no faces or an index is out of range; SolverError when
//!        nothing of the mesh survives.
Mesh simplified_model(const Mesh& mesh, const SimplifyOptions& options = {});

//! A manifold triangle mesh made from any triangle soup by the clean-up of simplified_model.
Mesh make_manifold(const Mesh& mesh);

//! `mesh` (manifold) without the faces on either side of an edge whose two face normals make a cos
//! below min_cos, made manifold again, repeated until no such edge is left.
Mesh drop_folds(Mesh mesh, double min_cos);

//! The simplified model's Loop hierarchy (paper 000 section 5.4: the scan is parameterized on the
//! subdivided simplified model); one per subject, since its connectivity is the subject's.
class SimplifiedDomain {
 public:
  //! \throw InvalidInput as make_loop_steps (faces must be manifold) or levels outside [0, 3].
  SimplifiedDomain(std::span<const Tri> faces, std::uint32_t vertex_count, int levels);
  //! Positions of the simplified model -> its domain with area-weighted unit normals.
  //! \throw InvalidInput on a vertex count mismatch.
  NormalMesh domain(std::span<const Vec3f> vertices) const;
  std::size_t triangle_count() const;
  int levels() const { return int(steps_.size()); }

 private:
  std::vector<Tri> faces_;
  std::uint32_t vertex_count_;
  std::vector<LoopStep> steps_;
};

}  // namespace skinbank
