#pragma once
// The printable mesh decimated to the printing resolution. Meshing a distance grid (printable_mesh.h)
// gives about two triangles per voxel of surface everywhere, flat or not: a 60 mm head at 0.1 mm
// voxels is millions of triangles that a slicer struggles with and no printer can resolve. Edge
// collapse with quadric error metrics (meshoptimizer's meshopt_simplify; Garland and Heckbert, "Surface
// simplification using quadric error metrics", SIGGRAPH 1997) removes vertices while the surface moves
// less than a tolerance tied to the voxel size, and keeps the vertices it does not remove where they
// are. Then the deviation is measured, not taken from the simplifier's own bound.
#include <cstdint>

#include "core/errors.h"
#include "core/types.h"

namespace skinbank::print {

struct Decimation {
  std::uint64_t triangles_before = 0, triangles_after = 0;
  double tolerance_mm = 0;  //!< what meshopt_simplify was given
  double bound_mm = 0;      //!< the error meshopt_simplify reports for its result (its own estimate)
  //! Measured: the distance of every vertex of the mesh before decimation from the decimated surface
  //! (closest point on its triangles), largest and mean, mm.
  double max_deviation_mm = 0, mean_deviation_mm = 0;
};

//! Decimates `mesh` (closed, in mm) in place by edge collapse until no further collapse keeps the
//! surface within `tolerance_mm`; unreferenced vertices are dropped, the kept ones keep their
//! positions and their order, and the lowest and highest vertex along +y are kept, so the part's
//! height does not change. The mesh is simplified in blocks with locked borders (in parallel, in two
//! passes over grids offset by half a block); a block whose result folds the surface into itself or
//! makes an edge non-manifold (print_check.h's faulty_triangles) is split and simplified again, and
//! put back as it was when small, so a mesh that passed the check still passes it. Then measures
//! the deviation (see Decimation) in parallel: a BVH over the decimated triangles, one closest-point
//! query per vertex of the original.
//! \pre every face index is < mesh.vertices.size().
//! \throw InvalidInput for a tolerance that is not positive and finite or an empty mesh.
Decimation decimate_print(Mesh& mesh, double tolerance_mm);

}  // namespace skinbank::print
