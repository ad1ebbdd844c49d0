#pragma once
// Fitting the template to a scan: the base model (method.md pipeline steps 1-4).
//   1. similarity of the template's feature points onto the scan's (Umeyama), paper 000 section 3.2;
//   2. feature-based RBF deformation (Hardy multiquadric + affine), paper 001 section 3.1;
//   3. Loop subdivision, paper 001 section 3.2;
//   4. refinement: each base vertex projected onto the scan along its normal (both directions, nearest
//      hit; paper 000 section 3.3) or cylindrically (ray from the head's vertical axis through the vertex;
//      papers 001 section 3.3 / 002 section 2.1). A vertex with no acceptable hit keeps its RBF position,
//      which is what fills holes and keeps scan noise out of the base.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "compute/core/types.h"
#include "compute/domain.h"
#include "compute/embree_scene.h"
#include "compute/rbf_deformation.h"
#include "compute/similarity.h"

namespace skinbank {

enum class Projection { Normal, Cylindrical };

struct FitOptions {
  Projection projection = Projection::Normal;
  //! Largest projection distance, relative to the bounding-box diagonal of the deformed template;
  //! a vertex whose hit is farther keeps its RBF position.
  double max_projection = 0.04;
  //! A hit is accepted only if |cos| between the vertex normal and the hit triangle's normal is at least
  //! this (rejects grazing hits on the far side of a thin part, and outliers).
  double min_normal_agreement = 0.5;
  RbfOptions rbf;
};

//! Matched feature points: template vertex index -> position on the scan (scan frame).
struct FeatureMatch {
  std::vector<std::uint32_t> template_vertices;
  std::vector<Vec3f> scan_points;
};

struct BaseFit {
  SimilarityTransform to_scan;            //!< template (normalized) frame -> scan frame
  std::vector<Vec3f> deformed_template;   //!< after the RBF, scan frame
  std::vector<Vec3f> base;                //!< base model (refined), scan frame
  std::size_t projected = 0;              //!< base vertices moved onto the scan
  std::size_t kept = 0;                   //!< base vertices that kept their RBF position
};

//! \pre matches has >= 6 points; template_mesh is the hierarchy's template.
//! \throw InvalidInput on fewer than 6 matches or non-finite points; SolverError on degenerate points.
BaseFit fit_base_model(const Mesh& template_mesh, const FeatureMatch& matches, const SubdivisionHierarchy& hierarchy,
                       const TriangleScene& scan, const FitOptions& options = {});

struct FitDistances {
  double rms = 0, max = 0;  //!< absolute, scan units
};
//! Distances from each point to the scan surface.
FitDistances distances_to_scan(std::span<const Vec3f> points, const TriangleScene& scan);

//! The head's vertical axis in the template frame (for cylindrical projection): a least-squares circle
//! through the template's vertices projected on the x-z plane gives its centre.
Vec3d template_axis_point(const Mesh& template_mesh);

}  // namespace skinbank
