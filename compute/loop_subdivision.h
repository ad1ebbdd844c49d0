#pragma once
// Loop subdivision (C. Loop, "Smooth subdivision surfaces based on triangles", 1987), with the
// standard boundary rules (boundary vertices and edge points use only boundary neighbours: 1/8-6/8-1/8
// and 1/2-1/2), as used for the base model (paper 001 section 3) and the domain (paper 000 section 5).
//
// Numbering (deterministic, depends only on the face list):
// - Vertices: the old vertices first (same indices), then one vertex per edge, old_vertex_count + e.
//   Edges are numbered in order of first appearance when the faces are scanned in order f = 0, 1, ...
//   and, within a face (a, b, c), its edges in the order (a,b), (b,c), (c,a).
// - Faces: face f = (a, b, c) with edge points m0 on (a,b), m1 on (b,c), m2 on (c,a) has the children
//     4f+0 = (a, m0, m2), 4f+1 = (m0, b, m1), 4f+2 = (m2, m1, c), 4f+3 = (m0, m1, m2),
//   i.e. corner child 4f+k holds parent corner k at its own position k, and in the middle child 4f+3
//   position k holds the point of parent edge k. All children keep the parent's orientation.
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.h"

namespace skinbank {

//! Connectivity of one Loop step, computed once per template and reused for every subject (the
//! refinement is linear: new vertices are fixed weighted sums of old ones).
struct LoopStep {
  std::uint32_t old_vertex_count = 0;
  //! New vertex i = sum of weights[k] * old[indices[k]] for k in [offsets[i], offsets[i+1]).
  //! The first old_vertex_count new vertices are the repositioned old ones, then one per edge.
  //! Each stencil's weights sum to 1 (up to float rounding); a vertex of no face keeps its position.
  std::vector<std::uint32_t> offsets, indices;
  std::vector<float> weights;
  std::vector<Tri> faces;  //!< 4 per old face; face f's children are 4f..4f+3, child 4f+3 the middle one
  //! Number of vertices after the step (old vertices + edges).
  std::uint32_t new_vertex_count() const {
    return offsets.empty() ? 0 : static_cast<std::uint32_t>(offsets.size() - 1);
  }
  //! Applies the step to positions (or any per-vertex linear quantity).
  //! \throw InvalidInput if old_positions.size() != old_vertex_count.
  std::vector<Vec3f> apply(std::span<const Vec3f> old_positions) const;
};

//! Builds one Loop step for a manifold triangle mesh (with or without boundary).
//! \throw InvalidInput if an index is out of range, a face repeats a vertex, an edge has more than
//!        two faces, or a vertex lies on more than two boundary edges (non-manifold vertex).
LoopStep make_loop_step(std::span<const Tri> faces, std::uint32_t vertex_count);

//! The steps of `levels` successive subdivisions of a connectivity (steps[0] acts on the input).
//! \throw InvalidInput as make_loop_step, or if levels < 0.
std::vector<LoopStep> make_loop_steps(std::span<const Tri> faces, std::uint32_t vertex_count, int levels);

//! `levels` Loop steps of a whole mesh.
//! \throw InvalidInput as make_loop_step, or if levels < 0.
Mesh loop_subdivide(const Mesh& mesh, int levels);

//! The face of the level-0 mesh that contains face `face` of the mesh after `levels` steps. Because
//! face f's children are 4f..4f+3, the ancestor is face >> (2 * levels).
//! \pre 0 <= levels <= 16
constexpr std::uint32_t ancestor_face(std::uint32_t face, int levels) {
  return levels >= 16 ? 0u : face >> (2 * levels);
}

//! The face of the mesh that steps[0] acts on (the base level) containing face `domain_face` of the
//! mesh produced by steps.back() (the domain).
//! \throw InvalidInput if steps is empty or domain_face >= steps.back().faces.size().
std::uint32_t ancestor_face(std::span<const LoopStep> steps, std::uint32_t domain_face);

}  // namespace skinbank
