#pragma once
// Is a triangle mesh a printable solid? Edge manifoldness, orientation, shells, self-intersections,
// and the measures a slicer reports (volume, area, bounding box).
#include <cstdint>
#include <vector>

#include "core/types.h"

namespace skinbank::print {

struct PrintCheckOptions {
  //! Test every pair of nearby triangles for intersection (a uniform grid of triangle boxes with
  //! exact-sign segment/triangle tests). The costliest part of the check; off = report 0.
  bool self_intersections = true;
};

struct PrintCheck {
  std::uint64_t vertices = 0;  //!< referenced vertices
  std::uint64_t triangles = 0;
  std::uint64_t degenerate_triangles = 0;  //!< a repeated vertex index (or an index out of range)
  std::uint64_t boundary_edges = 0;        //!< used by one triangle: a hole
  std::uint64_t nonmanifold_edges = 0;     //!< used by three or more triangles
  std::uint64_t misoriented_edges = 0;     //!< two triangles traverse the edge in the same direction
  std::uint64_t shells = 0;                //!< connected components (triangles joined by shared edges)
  std::uint64_t self_intersections = 0;    //!< intersecting pairs of triangles (beyond shared vertices/edges)
  double volume = 0;                       //!< enclosed volume (divergence theorem), unit^3
  double area = 0;                         //!< surface area, unit^2
  Box3f bounds;                            //!< of the referenced vertices

  //! Every edge shared by exactly two triangles, traversed in opposite directions, no degenerate one.
  bool closed_manifold() const {
    return triangles > 0 && degenerate_triangles == 0 && boundary_edges == 0 && nonmanifold_edges == 0 &&
           misoriented_edges == 0;
  }
  //! Closed, consistently oriented outward (positive volume) and free of self-intersections.
  bool printable() const { return closed_manifold() && self_intersections == 0 && volume > 0; }
};

//! Checks the mesh. Indices out of range count as degenerate triangles (and are otherwise skipped).
//! Runs in parallel (TBB); memory about 24 bytes per triangle for the edges and 70 for the
//! self-intersection grid. \throw InvalidInput for 2^30 triangles or more.
PrintCheck check_printable(const Mesh& mesh, const PrintCheckOptions& options = {});

//! The triangles that keep the mesh from passing the check's closed_manifold() and self-intersection
//! tests: degenerate ones, those on an edge not shared by exactly two oppositely oriented triangles,
//! and both of every intersecting pair; indices sorted, each once. With `open_borders`, an edge of
//! one triangle is no fault: the mesh is a part cut out of a closed one. \throw InvalidInput as above.
std::vector<std::uint32_t> faulty_triangles(const Mesh& mesh, bool open_borders = false);

}  // namespace skinbank::print
