#pragma once
// Point-to-surface mapping: the 3D-skin tuple (I, u, v, d) of a point against a triangle mesh with
// vertex normals (paper 001 section 4; paper 000 section 5.2; paper 002 section 2.2.2).
//
// Tuple of point V on triangle ABC with vertex normals NA, NB, NC: the papers' parallel-plane
// construction (the plane through V parallel to ABC cuts the three normal lines in A', B', C'; (u, v)
// are V's barycentrics in A'B'C') gives the starting point, then Newton steps on
//   F(u, v, d) = P(u, v) + d N(u, v) / |N(u, v)| - V,  P = (1-u-v)A + uB + vC,  N = (1-u-v)NA + uNB + vNC
// make the round trip exact (method.md, "the decision on exactness").
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "compute/embree_scene.h"
#include "core/types.h"

namespace skinbank {

//! A mesh with unit vertex normals: the domain of method.md. Held whole (domain-sized).
struct NormalMesh {
  std::vector<Vec3f> vertices;
  std::vector<Vec3f> normals;
  std::vector<Tri> faces;
};

struct SkinTupleD {
  std::uint32_t triangle = 0;
  double u = 0, v = 0, d = 0;
  double error = 0;  //!< |reconstruction - V| after refinement
};

//! The reconstruction formula of method.md step 6, in double precision.
Vec3d evaluate_tuple(const NormalMesh& mesh, std::uint32_t triangle, double u, double v, double d);

struct TupleOptions {
  int max_newton_steps = 8;  //!< Newton iterations after the parallel-plane start
  //! Newton stops when |F| falls below this, relative to the triangle's longest edge.
  double tolerance = 1e-12;
};

//! The tuple of `point` on triangle `triangle`; false if the construction degenerates (normals parallel
//! to the face plane, singular Jacobian).
bool compute_tuple(const NormalMesh& mesh, std::uint32_t triangle, const Vec3d& point,
                   const TupleOptions& options, SkinTupleD& out);

//! The parallel-plane construction alone (the papers' tuple, before Newton); false if degenerate.
bool parallel_plane_tuple(const NormalMesh& mesh, std::uint32_t triangle, const Vec3d& point,
                          SkinTupleD& out);

//! Thresholds of the incumbent heuristics (method.md "choosing the triangle"). Lengths are relative to
//! the domain's bounding-box diagonal.
struct MappingOptions {
  //! e: a triangle is a candidate when its bounding box grown by e contains the point.
  double candidate_tolerance = 0.02;
  //! alpha, beta: u, v and u+v must lie in [alpha, beta] (heuristic 2).
  double alpha = -0.01, beta = 1.01;
  //! Largest |d| accepted (heuristic 3).
  double max_offset = 0.02;
  //! Largest reconstruction error accepted after Newton (heuristic 4).
  double max_error = 1e-6;
  //! Errors within this of each other count as equal in heuristic 6 (after Newton they are rounding noise).
  double error_slack = 1e-7;
  //! How far from the domain a point may be and still count as covered (relative to the diagonal).
  double coverage_radius = 0.1;
  TupleOptions tuple;
};

namespace detail {
//! A cheap, conservative pre-test of the parallel-plane start (float; kept per domain triangle by
//! PointMapper): the flat barycentrics of a point are its offset from corner a dotted with gu, gv; the
//! parallel-plane ones differ from them by at most |h| * su (sv, sw for v and u + v), h the point's
//! height over the face plane (see visit_candidate).
struct StartBound {
  Vec3f nf{}, gu{}, gv{};
  float su = 0, sv = 0, sw = 0;
};
//! The bound of a triangle of mesh, for barycentric limits [alpha, beta] (MappingOptions).
StartBound start_bound(const NormalMesh& mesh, std::uint32_t triangle, double alpha, double beta);
//! PointMapper refines a candidate only when its parallel-plane start (u, v) is kept: within
//! [alpha, beta] widened by a margin Newton never needs.
bool start_is_kept(double u, double v, double alpha, double beta);
//! The pre-test: false only when the start of p on triangle is certainly not kept (conservative; cheaper
//! than the parallel-plane construction).
bool start_may_be_kept(const NormalMesh& mesh, std::uint32_t triangle, const StartBound& bound,
                       const Vec3f& p, double alpha, double beta);
//! A coarse grid around a domain that proves, for most points far from it, that no query can reach
//! it: a cell is marked "near" when a triangle's bounding box grown by `near` may meet it, "within"
//! when one grown by `within` may (box dilations of the cells the boxes occupy, rounded outwards).
//! A point outside every grown box lies in an unmarked cell or outside the grid, never the other
//! way round: a cell's mark is conservative.
class ReachGrid {
 public:
  static constexpr std::uint8_t kNear = 1, kWithin = 2;
  ReachGrid() = default;
  //! \pre near <= within; both lengths in the domain's units.
  ReachGrid(const NormalMesh& mesh, float near, float within);
  //! kNear and/or kWithin: what p may reach (0: it lies beyond `within` of every triangle's box).
  std::uint8_t reach(const Vec3f& p) const;

 private:
  Vec3f origin_{};
  float inv_cell_ = 0;
  std::uint32_t nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<std::uint8_t> marks_;
};
}  // namespace detail

//! Repeated mapping queries against one domain: builds the BVH once; map() is thread-safe.
class PointMapper {
 public:
  explicit PointMapper(NormalMesh domain, const MappingOptions& options = {});
  const NormalMesh& domain() const { return domain_; }
  //! Gives the domain back and frees everything built over it (BVH, per-triangle tables); only
  //! destruction may follow. A mapper built again from it maps every point exactly as this one did,
  //! so a long job can hold the small domain instead of the whole mapper while it does not map.
  NormalMesh take_domain() &&;
  float diagonal() const { return diagonal_; }
  //! The incumbent tuple of point p, or false when p is unmapped. `scratch` is reused between calls.
  //! Candidates are visited nearest-bounds-first as the BVH allows, and the search radius shrinks to the
  //! incumbent's |d| (plus the barycentric tolerance): by heuristic 5 no triangle farther away could
  //! replace it, so the result is the papers' incumbent for one particular candidate order.
  bool map(const Vec3f& p, SkinTupleD& out, std::vector<std::uint32_t>& scratch) const;
  static constexpr std::uint32_t kNoHint = 0xffffffffu;
  //! True when p's closest domain point (within coverage_radius of the diagonal) lies off the domain's
  //! boundary: p faces the interior of the base, so it is inside the base's coverage (used to report the
  //! mapped fraction of covered vertices; the back of a head is not covered, an eye socket is).
  //! `hint`, when given, is a triangle index (or kNoHint) that bounds the search: the closest point
  //! lies no farther than that triangle's, and for points in file order the triangle of the previous
  //! query is usually near. The answer does not depend on the hint; *hint becomes the triangle of
  //! this query's closest point when one is found.
  bool covered(const Vec3f& p, std::uint32_t* hint = nullptr) const;

 private:
  NormalMesh domain_;
  MappingOptions options_;
  float diagonal_ = 0;
  double tol_abs_ = 0, max_offset_abs_ = 0, max_error_abs_ = 0, slack_abs_ = 0;
  std::unique_ptr<TriangleScene> scene_;
  std::vector<detail::StartBound> bounds_;  //!< per domain triangle, the pre-test of the parallel-plane start
  float margin_ = 0;                        //!< how far outside its triangle a tolerated tuple's foot may lie
  std::vector<std::uint8_t> boundary_edge_;    //!< per triangle, bit k: edge k is on the boundary
  std::vector<std::uint8_t> boundary_vertex_;  //!< per vertex
  //! Most scan vertices lie far outside what the template covers: the grid answers them without a
  //! BVH query (candidate boxes grown by the candidate tolerance, coverage by its radius).
  detail::ReachGrid reach_;
};

}  // namespace skinbank
