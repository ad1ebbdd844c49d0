#pragma once
// Non-rigid refinement of the RBF-deformed template on the scan, before Loop subdivision and the
// projection (method.md step 2): as-rigid-as-possible deformation (O. Sorkine and M. Alexa,
// "As-rigid-as-possible surface modeling", Symposium on Geometry Processing 2007) of the template's
// vertices with a rest shape, the feature points as soft constraints and a data term pulling vertices
// onto the scan.
//
// A 3D RBF interpolates in space, not over the surface: between the feature points the template's
// vertices land where the space warp puts them, off the skin, and the projection along each vertex's
// own normal then moves them independently of their neighbours, which slides them over the skin where
// the normals converge or the warp left them far off. Here the template is pulled onto the skin as one
// surface instead: the energy
//
//   E(x) = sum_i sum_{j in N(i)} w_ij |(x_i - x_j) - R_i (p_i - p_j)|^2          (ARAP, cotangent w_ij)
//        + feature_weight W sum_f |x_f - s_f|^2                                  (feature points)
//        + data_weight W sum_i c_i (n_i . (x_i - q_i))^2                         (point-to-plane)
//
// is minimized by alternating the local step (each R_i the rotation that best maps the rest one-ring
// onto the current one, by SVD; Sorkine & Alexa section 3) and the global step (one sparse symmetric
// solve of the 3n unknowns, Eigen's SimplicialLDLT), a few times. p is the rest shape (in fitting, the
// RBF-deformed template itself: its one-rings may turn but keep their form, so a vertex goes where its
// neighbours take it), W the mean of the vertices' summed cotangent weights (so the weights do not
// depend on the mesh's scale or resolution), q_i and n_i the hit of vertex i's normal ray on the scan
// and the scan's normal there, found anew each iteration. The data term is only point-to-plane: it
// holds a vertex on the skin without telling it where to go along it, which the ARAP term and the
// feature points decide. A hit counts only within reach and with a normal that agrees with the
// vertex's; its weight c_i is Geman-McClure's in the distance, so a ray that meets another sheet (the
// other lip, the tongue) pulls little. The data weight is below the ARAP term's on purpose: the
// refinement only brings the template near the skin, and the projection after the subdivision puts the
// base on it.
#include <cstdint>
#include <span>
#include <vector>

#include "compute/embree_scene.h"
#include "core/types.h"

namespace skinbank {

struct NonrigidOptions {
  //! Whether the refinement runs. false = the RBF-deformed template goes to the subdivision as it is.
  bool enabled = true;
  //! Alternations of local rotations and global solve. Must be >= 1.
  int iterations = 6;
  //! Weight of the point-to-plane data term per vertex, relative to the mean summed cotangent weight
  //! of a vertex. Must be >= 0.
  double data_weight = 0.3;
  //! Weight of each feature point's constraint, in the same unit. Must be > 0.
  double feature_weight = 100.0;
  //! Farthest scan hit a vertex is pulled to, relative to the bounding-box diagonal of the start shape.
  double max_distance = 0.04;
  //! A hit pulls only if |cos| between the vertex normal and the hit triangle's normal is at least this.
  double min_normal_agreement = 0.5;
  //! Scale of the robust weight c = 1 / (1 + (d / scale)^2)^2 of a hit at distance d, in units of the
  //! rest shape's mean edge length.
  double robust_scale = 1.0;
};

struct NonrigidResult {
  std::vector<Vec3f> vertices;  //!< refined positions, same order as the start shape
  std::size_t pulled = 0;       //!< vertices with a data term in the last iteration
  double feature_rms = 0;  //!< RMS distance of the feature vertices to their targets after the last solve
};

//! Refines `start` (the RBF-deformed template) on the scan. `rest` is the shape whose local form the
//! deformation keeps (same vertex order, same frame as the scan); `faces` the template's triangles;
//! feature vertex `feature_vertices[k]` is held near `feature_targets[k]`.
//! \pre rest.size() == start.size(); feature_vertices.size() == feature_targets.size(), each < start.size().
//! \throw InvalidInput on size mismatches, indices out of range or bad options; SolverError if the
//!        sparse system cannot be factorized.
NonrigidResult refine_nonrigid(std::span<const Vec3f> rest, std::span<const Vec3f> start,
                               std::span<const Tri> faces, std::span<const std::uint32_t> feature_vertices,
                               std::span<const Vec3f> feature_targets, const TriangleScene& scan,
                               const NonrigidOptions& options = {});

}  // namespace skinbank
