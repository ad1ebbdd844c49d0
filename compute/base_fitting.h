#pragma once
// Fitting the template to a scan: the base model (method.md pipeline steps 1-4).
//   1. similarity of the template's feature points onto the scan's (Umeyama), paper 000 section 3.2;
//   2. feature-based RBF deformation (Hardy multiquadric + affine), paper 001 section 3.1;
//   3. Loop subdivision, paper 001 section 3.2;
//   4. refinement: each base vertex projected onto the scan along its normal (both directions, nearest
//      hit; paper 000 section 3.3) or cylindrically (ray from the head's vertical axis through the vertex;
//      papers 001 section 3.3 / 002 section 2.1). A vertex whose own ray finds no surface within the
//      distance threshold (a hole, the scan's edge) keeps its RBF position, which is what fills holes.
//
// Refinement by footprint (FitOptions::footprint, on by default). The papers move a vertex to the hit
// of its single ray. On a low-quality scan that copies the scan's defects into the base at the base's
// vertices: scan-line ripples shorter than a base edge are point-sampled and alias into the base
// (degrade_scan's 3 mm ripples of 0.24 mm on facefuns faces reached it at p95 0.68 of their amplitude),
// and a ray that meets an outlier spike is rejected, leaving that vertex millimetres off the surface.
// Instead, each vertex's move is a robust local regression (LOESS: W. S. Cleveland, "Robust locally
// weighted regression and smoothing scatterplots", JASA 74(368), 1979) of the scan under a disc of 61
// parallel rays around its own ray: the signed hit distances are a height field over the plane
// perpendicular to the ray; a quadratic in the two plane coordinates is fitted by least squares with
// tricube distance weights, re-weighted twice by the bisquare of the residuals over six times their
// median, and its value at the centre is the move. Each ray passes the same distance and normal tests
// as a single projection, and looks for the surface within one bandwidth of the centre's hit.
// - Why quadratic: a local mean (degree 0, or a plane, equal at the centre) sags into concavities and
//   cuts convexities, a bias of about half the curvature times the squared radius; a quadratic
//   reproduces curvature, so on a clean surface only third-order shape within the disc is smoothed.
// - Bandwidth: `footprint` times the vertex's mean base edge length e, so the filter follows the
//   base's own resolution (dense at the eyes and mouth). The quadratic's response to a sinusoid of
//   wavelength L is, with the default 2 (worst direction): 0.93 at L = 4e, 0.81 at 3e, 0.41 at 2e,
//   0.05 at 1.5e, 0.04 at e. It passes the wavelengths the base's vertex spacing can represent (Nyquist:
//   2e) and stops the ones it would alias. Much shorter ones leak a little through the rays' own
//   spacing (0.4e): 0.24 at L = 0.5e.
// - Robustness: the bisquare gives zero weight to a ray whose residual is over six median residuals
//   (spike flanks, stray sheets); a footprint with under a quarter of its weight on the scan, or whose
//   quadratic is undetermined by the rays (then a plane is tried), falls back to the single hit.
// So the base is a low-pass of the scan at the base's scale: on a clean scan it lies off the scan by
// what is finer than that (facefuns: p95 about 0.1 mm), which the 3D skin captures like any detail.
//
// Tangential relaxation (FitOptions::relaxation_steps, on by default). Each vertex moves along its own
// normal, and where the normals of the RBF-deformed base converge (into a crease, round a nostril's rim,
// at the mouth's corners) neighbouring vertices bunch up on the scan: the base's faces there are
// squashed across against the template's, and a face squashed to a fraction s of the center face's
// size collapses and flips under an exaggeration by s / (1 - s). So after the projection a few steps
// slide every refined vertex within the tangent plane of the refined base towards the spacing the
// RBF-deformed template gives it (its neighbours' mean plus its own offset from their mean on the RBF
// shape, its Laplacian coordinate), by relaxation_rate of the way, and project it onto the scan again
// exactly as the refinement does (footprint included). The base keeps the scan's shape across the
// surface and the template's distribution of vertices along it; a vertex that finds no surface at its
// new place stays where it was. Unlike pulling vertices back towards their RBF positions, this leaves
// no vertex off the scan, so it puts no kink into the base's normals.
//
// Fold guard (FitOptions::fold_guard, on by default). Where neighbouring rays meet different sheets or
// some find nothing, the moves disagree across one edge and fold the base (a template whose surface
// curls under, as a closed mouth's inner lips do, folds this way on every scan: compute/template_fairing.h
// removes such curls from the template before fitting). Such a face carries the skin mapped onto it
// into a sliver or a flipped triangle, and a skin moved onto another subject's base is stretched there
// by the ratio of the two faces. So after the refinement, while some base face is folded against its
// RBF shape (normal turned by 90 degrees or more), the face's vertex whose move departs most from the
// other two takes a step back: first it takes the mean move of its refined neighbours (a ray that met
// the other lip is brought in line with the surface around it), then its move is halved, and after
// four halvings it keeps its RBF position, as a hole does (the RBF template has no fold, so this ends).
// Two sheets of the base can also pass through each other without a face turning over (the template's
// closed lips where the scan's lips roll into the mouth, each lip's vertices projected onto the other's
// skin): while some faces cross, every corner of a crossing face halves its move, and after four
// halvings keeps its RBF position (the crossing guard; compute/self_intersection.h finds the pairs).
// Only folds are refused: bounding the faces' stretch against the RBF shape by pulling vertices back
// was tried and made transfers worse, since a vertex pulled back off the scan leaves a kink in the
// base's normals that the skin's offsets amplify (docs/complete-reconstruction.md). A vertex held back
// lies off the scan.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "compute/domain.h"
#include "compute/embree_scene.h"
#include "compute/rbf_deformation.h"
#include "compute/similarity.h"
#include "core/types.h"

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
  //! Footprint bandwidth of the refinement, in units of the vertex's mean base edge length: each base
  //! vertex's move is the robust local quadratic fit (LOESS) of the scan heights under a disc of parallel
  //! rays of this radius, not the hit of its own ray (see the file comment). 0 = the single ray of the
  //! papers (the base vertices then lie on the scan exactly).
  double footprint = 2.0;
  //! Fold guard: no refinement move may fold a base face over, i.e. turn its normal by 90 degrees or
  //! more against the face's shape on the RBF-deformed template; the most departing vertex of a folded
  //! face takes its neighbours' mean move, then halves it, then keeps its RBF position, until no face
  //! is folded (see the file comment); then, while two faces of the base cross each other, their
  //! corners step back towards their RBF positions (the crossing guard). false = the moves as projected.
  bool fold_guard = true;
  //! Tangential relaxation after the projection, before the fold guard: steps in which every refined
  //! vertex slides along the base towards the template's (RBF-deformed) spacing of vertices and is
  //! projected onto the scan again, so that converging normals do not squash the base's faces (see the
  //! file comment). 0 = the projection as it is.
  int relaxation_steps = 5;
  //! Share of the way to its relaxed position that a vertex moves in one step, in (0, 1].
  double relaxation_rate = 0.5;
  //! Least spacing of the RBF's targets: two feature points may come no closer on the scan, along the
  //! direction between them on the aligned template, than this share of their distance there; a pair
  //! that does is moved apart about its midpoint (the landmarks themselves are not changed). A scan's
  //! closed mouth or closed eyes put the inner lips (or the lids) on one line, where the template has
  //! them apart: without this the RBF collapses the template's faces between them to slivers, the
  //! base inherits them, and any exaggeration turns them over. 0 = the targets as matched.
  double min_feature_spacing = 0.5;
  //! The RBF of step 2: Hardy's multiquadric with each centre's stiffness half its distance to the
  //! nearest other centre (the papers take the whole distance). A stiffer kernel carries each feature
  //! point's move farther into the surface between the points; on faces that move (the ICT-FaceKit
  //! identities with expressions, docs/correspondence.md) the softer one keeps the base vertices
  //! nearer their own skin points: dense correspondence against the neutral fit 1.52 -> 1.41 mm mean
  //! for a smile, 1.52 -> 1.44 for surprise, and better for every expression measured.
  RbfOptions rbf{.kernel = RbfKernel::Multiquadric, .stiffness_scale = 0.5};
};

//! Matched feature points: template vertex index -> position on the scan (scan frame).
struct FeatureMatch {
  std::vector<std::uint32_t> template_vertices;
  std::vector<Vec3f> scan_points;
  //! Template faces whose base vertices are not projected onto the scan: a base vertex that lies on
  //! these faces alone (one that subdivision makes inside them) keeps its RBF position. The fit holds
  //! a closed template's mouth band here when the scan's mouth is open (pipeline/fit.cpp): the band
  //! then spans the opening, and projected it would land on the teeth or the tongue.
  std::vector<std::uint32_t> held_faces;
};

struct BaseFit {
  SimilarityTransform to_scan;           //!< template (normalized) frame -> scan frame
  std::vector<Vec3f> deformed_template;  //!< after the RBF, scan frame
  std::vector<Vec3f> base;               //!< base model (refined), scan frame
  std::vector<char> on_scan;             //!< per base vertex: 1 if moved onto the scan, 0 if kept
  std::size_t projected = 0;             //!< base vertices moved onto the scan
  std::size_t kept = 0;                  //!< base vertices that kept their RBF position
  std::size_t held = 0;                  //!< of those, the ones on FeatureMatch::held_faces alone
  std::size_t unfolded = 0;              //!< refined vertices whose move the fold guard shortened or undid
  std::size_t uncrossed = 0;             //!< refined vertices of crossing faces the crossing guard took back
  std::size_t spread_features = 0;       //!< feature points moved apart (FitOptions::min_feature_spacing)
};

//! \pre matches has >= 6 points; template_mesh is the hierarchy's template.
//! \throw InvalidInput on fewer than 6 matches or non-finite points; SolverError on degenerate points.
BaseFit fit_base_model(const Mesh& template_mesh, const FeatureMatch& matches,
                       const SubdivisionHierarchy& hierarchy, const TriangleScene& scan,
                       const FitOptions& options = {});

struct FitDistances {
  double rms = 0, max = 0;  //!< absolute, scan units
};
//! Distances from each point to the scan surface.
FitDistances distances_to_scan(std::span<const Vec3f> points, const TriangleScene& scan);

//! The head's vertical axis in the template frame (for cylindrical projection): a least-squares circle
//! through the template's vertices projected on the x-z plane gives its centre.
Vec3d template_axis_point(const Mesh& template_mesh);

}  // namespace skinbank
