#pragma once
// Automatic feature points when a user gives none: orient and scale the template onto the scan from
// its up/front axes, refine with rigid-plus-scale ICP (Besl & McKay 1992, with Umeyama's similarity
// in each step and trimmed correspondences), then take the scan points closest to the aligned
// template's feature points. Written out (--landmarks-out) so a user can check and correct them.
#include <cstdint>
#include <span>
#include <vector>

#include "compute/embree_scene.h"
#include "compute/similarity.h"
#include "core/types.h"

namespace skinbank {

struct AutoLandmarkOptions {
  Vec3f up{0, 1, 0};     //!< the scan's up axis (the template's +y)
  Vec3f front{0, 0, 1};  //!< the direction the scan's face looks to (the template's +z)
  int icp_iterations = 60;
  //! Correspondences farther than this multiple of the median distance are ignored in an ICP step.
  double trim = 2.5;
};

struct AutoLandmarks {
  SimilarityTransform initial;  //!< from the axes and bounds
  SimilarityTransform aligned;  //!< after ICP (template -> scan)
  std::vector<Vec3f> points;    //!< one per feature vertex, on the scan
  double icp_rms = 0;           //!< final RMS of the kept correspondences (scan units)
  int iterations = 0;
};

//! Trimmed similarity ICP of the template's vertices onto the scan from `initial`, then the scan points
//! closest to the aligned feature vertices. `initial` is kept in AutoLandmarks::initial.
//! \throw InvalidInput for a feature vertex out of range; SolverError when ICP degenerates.
AutoLandmarks icp_landmarks(const Mesh& template_mesh, std::span<const std::uint32_t> feature_vertices,
                            const TriangleScene& scan, const SimilarityTransform& initial,
                            const AutoLandmarkOptions& options = {});

//! The initial guess from the axes and bounds, then icp_landmarks().
//! \param scan_vertices the scan's vertices (or a uniform subsample) for the bounds and the front point.
//! \throw InvalidInput when up and front are parallel or zero, or the scan is empty; SolverError when ICP
//!        degenerates.
AutoLandmarks estimate_landmarks(const Mesh& template_mesh, std::span<const std::uint32_t> feature_vertices,
                                 std::span<const Vec3f> scan_vertices, const TriangleScene& scan,
                                 const AutoLandmarkOptions& options = {});

}  // namespace skinbank
