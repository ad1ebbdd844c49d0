#pragma once
// Low-quality benchmark scans made from a clean one: fewer triangles, holes, scan-line ripples and
// outliers, the defects of cheap or body scanners that the fitting must tolerate.
//
// Steps, in this order:
// 1. decimation with meshoptimizer's quadric simplifier (meshopt_simplify; Garland & Heckbert,
//    "Surface simplification using quadric error metrics", SIGGRAPH 1997) to about target_triangles;
// 2. holes: for each hole a random surface point (area-weighted, at least its radius plus a margin
//    away from every boundary, so each hole is a new boundary loop and holes do not merge), and every
//    face with a vertex whose edge-graph (Dijkstra, "geodesic-ish") distance from that point is below
//    the radius is removed;
// 3. unreferenced vertices are removed (indices compacted, order kept);
// 4. horizontal scan-line ripples: z += amplitude * sin(2 pi y / period) (y up, z towards the scanner,
//    as for the facefuns faces), like the line pattern of structured-light body scanners;
// 5. outliers: randomly chosen vertices moved far along their normal (+ or -), staying connected
//    (spikes), as produced by specular highlights or hair.
// All lengths in the options are fractions of the input's bounding-box diagonal ("face size"), so
// the defaults suit any unit; the report gives absolute values as well. Deterministic for a seed: the
// random numbers come from std::mt19937_64 turned into doubles by hand (53 bits), not from the
// implementation-defined standard distributions.
#include <array>
#include <cstdint>
#include <vector>

#include "core/errors.h"
#include "core/types.h"

namespace skinbank::bench {

struct DegradeOptions {
  std::size_t target_triangles = 20000;                  //!< decimation target (0 or >= input: no decimation)
  int holes = 4;                                         //!< holes to cut
  std::vector<double> hole_radii = {0.02, 0.035, 0.05};  //!< radii, cycled over the holes
  //! Where hole centres may lie: lo x, y, z, hi x, y, z as fractions of the input's bounding box
  //! (default: anywhere). E.g. {0.2, 0.3, 0, 0.8, 0.8, 1} keeps holes on the face of a facefuns head.
  std::array<double, 6> hole_region = {0, 0, 0, 1, 1, 1};
  double ripple_amplitude = 0.0008;  //!< ripple amplitude (0 = none); ~0.2 mm on a facefuns face
  double ripple_period = 0.01;       //!< ripple period along y; ~2.5 mm on a facefuns face
  int outliers = 12;                 //!< vertices moved far along their normal
  double outlier_distance = 0.03;    //!< how far (about 7 mm on a facefuns face)
  std::uint64_t seed = 7;            //!< random seed
};

struct HoleReport {
  Vec3f centre;       //!< the sampled surface point
  double radius = 0;  //!< absolute (input units)
  double area = 0;    //!< total area of the removed faces (input units squared)
  std::size_t faces_removed = 0;
};

struct DegradeReport {
  double face_size = 0;  //!< bounding-box diagonal of the input, the unit of the options
  std::size_t input_triangles = 0;
  std::size_t decimated_triangles = 0;
  float simplify_error = 0;          //!< meshopt's result error, relative to the mesh extent
  std::vector<HoleReport> holes;     //!< holes actually cut (fewer than asked if no room was found)
  std::size_t vertices_removed = 0;  //!< unreferenced vertices dropped
  std::vector<std::uint32_t> outlier_vertices;                           //!< indices in the output mesh
  double ripple_amplitude = 0, ripple_period = 0, outlier_distance = 0;  //!< absolute
};

struct DegradedScan {
  Mesh mesh;
  DegradeReport report;
};

//! \throw InvalidInput if the input has no faces, an index is out of range, a coordinate is not
//!        finite, a face repeats a vertex, holes or outliers is negative, hole_radii is empty while
//!        holes > 0, or a radius, amplitude, period or distance is negative or not finite (the period
//!        must be > 0 when the amplitude is).
DegradedScan degrade_scan(const Mesh& clean, const DegradeOptions& options);

//! Number of boundary loops, counted as connected components of the boundary edges (edges used by
//! one face). Used by the tool's summary and by the tests. \throw InvalidInput if an index is out of range.
std::size_t count_boundary_loops(const Mesh& mesh);

}  // namespace skinbank::bench
