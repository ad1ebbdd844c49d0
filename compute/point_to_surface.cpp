// Point-to-surface mapping. Papers: Lee & Soon, "Facial shape and 3D skin" (2006) section 4 (the
// parallel-plane construction); Lee & Soon, "Mesh resolution augmentation using 3D skin bank" section
// 2.2.2 (candidate bins and the incumbent heuristics); method.md (Newton refinement to exactness).
#include "compute/point_to_surface.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include "core/errors.h"

namespace skinbank {
namespace {

struct Corner {
  Vec3d a, b, c, na, nb, nc;
};

Corner corners(const NormalMesh& m, std::uint32_t t) {
  const Tri& f = m.faces[t];
  return {Vec3d(m.vertices[f[0]]), Vec3d(m.vertices[f[1]]), Vec3d(m.vertices[f[2]]),
          Vec3d(m.normals[f[0]]),  Vec3d(m.normals[f[1]]),  Vec3d(m.normals[f[2]])};
}

// Solves the 3x3 system [c0 c1 c2] x = r by Cramer's rule; false when singular.
bool solve3(const Vec3d& c0, const Vec3d& c1, const Vec3d& c2, const Vec3d& r, Vec3d& x) {
  const double det = dot(c0, cross(c1, c2));
  const double scale = norm(c0) * norm(c1) * norm(c2);
  if (!(std::abs(det) > 1e-14 * scale)) return false;
  x = {dot(r, cross(c1, c2)) / det, dot(c0, cross(r, c2)) / det, dot(c0, cross(c1, r)) / det};
  return true;
}

// The start-margin test of visit_candidate: a tuple is refined only when its parallel-plane start
// lies in the triangle T' = {u, v >= alpha - kStartMargin, u + v <= beta + kStartMargin}.
constexpr double kStartMargin = 0.25;  // Newton moves (u, v) by far less than this from the papers' start

//! What the parallel-plane construction needs of a triangle besides its corners: the face normal and
//! the vertex normals' components along it.
struct PlaneFrame {
  Vec3d nf;
  double da = 0, db = 0, dc = 0;
};

PlaneFrame plane_frame(const Corner& k) {
  const Vec3d nf = normalized(cross(k.b - k.a, k.c - k.a));
  return {nf, dot(k.na, nf), dot(k.nb, nf), dot(k.nc, nf)};
}

//! The pre-test's bound for barycentric limits [alpha, beta].
detail::StartBound start_bound_of(const Corner& k, double alpha, double beta) {
  const PlaneFrame f = plane_frame(k);
  const Vec3d& nf = f.nf;
  detail::StartBound out;
  // Pre-test bound. The parallel-plane triangle at height h is the face triangle lifted by h nf with
  // each corner shifted in the plane by h t_x, t_x = n_x / (n_x . nf) - nf. Barycentrics are affine,
  // so for a start lambda' the flat barycentrics differ by G (sum_x lambda'_x h t_x), |.| <= |g| S |h|
  // tau, with tau = max |t_x| and S = max |lambda'|_1 over T' (its corners), for every start in T'.
  const Vec3d e0 = k.b - k.a, e1 = k.c - k.a;
  const double d00 = dot(e0, e0), d01 = dot(e0, e1), d11 = dot(e1, e1), det = d00 * d11 - d01 * d01;
  out.nf = Vec3f(nf);
  double tau = 0;
  for (const auto& [n, c] : {std::pair{k.na, f.da}, std::pair{k.nb, f.db}, std::pair{k.nc, f.dc}})
    tau = std::max(tau, std::abs(c) > 1e-6 ? norm(n / c - nf) : INFINITY);
  if (!(det > 0) || !std::isfinite(tau)) {  // no pre-test: every candidate goes to parallel_plane
    out.su = out.sv = out.sw = INFINITY;
    return out;
  }
  const Vec3d gu = (e0 * d11 - e1 * d01) / det, gv = (e1 * d00 - e0 * d01) / det;
  const double a = alpha - kStartMargin, b = beta + kStartMargin;
  const double s =
      std::max(2 * std::abs(a) + std::abs(1 - 2 * a), std::abs(b - a) + std::abs(a) + std::abs(1 - b));
  out.gu = Vec3f(gu), out.gv = Vec3f(gv);
  // 1% and float headroom: the pre-test only skips work, it must never reject a start in T'.
  out.su = float(1.01 * s * tau * norm(gu));
  out.sv = float(1.01 * s * tau * norm(gv));
  out.sw = float(1.01 * s * tau * norm(gu + gv));
  return out;
}

bool parallel_plane(const Corner& k, const PlaneFrame& f, const Vec3d& p, double& u, double& v, double& d) {
  const Vec3d& nf = f.nf;
  const double da = f.da, db = f.db, dc = f.dc;
  constexpr double kMinCos = 1e-6;
  if (std::abs(da) < kMinCos || std::abs(db) < kMinCos || std::abs(dc) < kMinCos) return false;
  const Vec3d ap = k.a + k.na * (dot(p - k.a, nf) / da);
  const Vec3d bp = k.b + k.nb * (dot(p - k.b, nf) / db);
  const Vec3d cp = k.c + k.nc * (dot(p - k.c, nf) / dc);
  const Vec3d e0 = bp - ap, e1 = cp - ap, e2 = p - ap;
  const double d00 = dot(e0, e0), d01 = dot(e0, e1), d11 = dot(e1, e1);
  const double d20 = dot(e2, e0), d21 = dot(e2, e1);
  const double denom = d00 * d11 - d01 * d01;
  if (!(denom > 1e-30 * d00 * d11)) return false;
  u = (d11 * d20 - d01 * d21) / denom;
  v = (d00 * d21 - d01 * d20) / denom;
  const Vec3d n = k.na * (1 - u - v) + k.nb * u + k.nc * v;
  const double len = norm(n);
  if (!(len > 0)) return false;
  const Vec3d pos = k.a * (1 - u - v) + k.b * u + k.c * v;
  d = dot(p - pos, n) / len;
  return std::isfinite(u) && std::isfinite(v) && std::isfinite(d);
}

bool parallel_plane(const Corner& k, const Vec3d& p, double& u, double& v, double& d) {
  return parallel_plane(k, plane_frame(k), p, u, v, d);
}

}  // namespace

namespace detail {

StartBound start_bound(const NormalMesh& mesh, std::uint32_t triangle, double alpha, double beta) {
  return start_bound_of(corners(mesh, triangle), alpha, beta);
}

bool start_may_be_kept(const NormalMesh& mesh, std::uint32_t triangle, const StartBound& f, const Vec3f& p,
                       double alpha, double beta) {
  // Flat barycentrics of p's projection, widened by the most the parallel-plane start can differ from
  // them, plus float headroom (the coordinates' rounding is ~1e-7 of the scene, far below 1e-3 of a
  // triangle).
  const Vec3f r = p - mesh.vertices[mesh.faces[triangle][0]];
  const float h = std::abs(dot(r, f.nf)), uf = dot(r, f.gu), vf = dot(r, f.gv);
  constexpr float kHeadroom = 1e-3f;
  const float a = float(alpha - kStartMargin) - kHeadroom, b = float(beta + kStartMargin) + kHeadroom;
  return !(uf < a - h * f.su || vf < a - h * f.sv || uf + vf > b + h * f.sw);
}

bool start_is_kept(double u, double v, double alpha, double beta) {
  return !(u < alpha - kStartMargin || v < alpha - kStartMargin || u + v > beta + kStartMargin);
}

namespace {

// Marks every cell within `k` cells (in each axis) of a cell marked `from` with `to`: a box dilation,
// one axis at a time, by a running count over each line of cells.
void dilate(std::vector<std::uint8_t>& marks, std::uint32_t nx, std::uint32_t ny, std::uint32_t nz,
            std::uint8_t from, std::uint8_t to, int k) {
  std::vector<std::uint8_t> have(marks.size());
  for (std::size_t i = 0; i < marks.size(); ++i) have[i] = (marks[i] & from) != 0;
  const std::array<std::uint32_t, 3> n{nx, ny, nz};
  const std::array<std::size_t, 3> stride{1, nx, std::size_t(nx) * ny};
  std::vector<std::uint8_t> line;
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    const int len = int(n[std::size_t(axis)]);
    line.resize(std::size_t(len));
    for (std::uint32_t j = 0; j < n[std::size_t(b)]; ++j)
      for (std::uint32_t i = 0; i < n[std::size_t(a)]; ++i) {
        const std::size_t base = i * stride[std::size_t(a)] + j * stride[std::size_t(b)];
        const std::size_t step = stride[std::size_t(axis)];
        int count = 0;  // marked cells in the window [x - k, x + k]
        for (int x = 0; x < std::min(k, len); ++x) count += have[base + std::size_t(x) * step];
        for (int x = 0; x < len; ++x) {
          if (x + k < len) count += have[base + std::size_t(x + k) * step];
          if (x - k - 1 >= 0) count -= have[base + std::size_t(x - k - 1) * step];
          line[std::size_t(x)] = count > 0;
        }
        for (int x = 0; x < len; ++x) have[base + std::size_t(x) * step] = line[std::size_t(x)];
      }
  }
  for (std::size_t i = 0; i < marks.size(); ++i)
    if (have[i]) marks[i] |= to;
}

}  // namespace

ReachGrid::ReachGrid(const NormalMesh& mesh, float near, float within) {
  Box3f box;
  for (const Vec3f& p : mesh.vertices) box.add(p);
  if (mesh.faces.empty() || !(within >= near) || !(near >= 0)) return;
  // Cells of half the near reach (so that a point's cell says much about it), at most 160 a side.
  const Vec3f extent = box.hi - box.lo;
  const float largest = std::max({extent.x, extent.y, extent.z}) + 2 * within;
  const float cell = std::max(0.5f * near, largest / 160.f);
  if (!(cell > 0) || !std::isfinite(cell)) return;
  // A margin of one cell beyond the farthest reach: a point outside the grid is beyond it.
  const float pad = within + cell;
  origin_ = box.lo - Vec3f{pad, pad, pad};
  inv_cell_ = 1.f / cell;
  auto cells = [&](float e) { return std::uint32_t(std::ceil((e + 2 * pad) * inv_cell_)) + 1; };
  nx_ = cells(extent.x), ny_ = cells(extent.y), nz_ = cells(extent.z);
  marks_.assign(std::size_t(nx_) * ny_ * nz_, 0);
  // The cells each triangle's box occupies, rounded outwards by a cell (float rounding of a point's
  // cell index), then dilated by the reaches.
  constexpr std::uint8_t kOccupied = 4;
  auto index = [&](float v, float o, std::uint32_t n) {
    return std::uint32_t(std::clamp(std::floor((v - o) * inv_cell_), 0.f, float(n - 1)));
  };
  for (const Tri& t : mesh.faces) {
    Box3f b;
    for (std::uint32_t v : t) b.add(mesh.vertices[v]);
    const std::uint32_t x0 = index(b.lo.x, origin_.x, nx_), x1 = index(b.hi.x, origin_.x, nx_);
    const std::uint32_t y0 = index(b.lo.y, origin_.y, ny_), y1 = index(b.hi.y, origin_.y, ny_);
    const std::uint32_t z0 = index(b.lo.z, origin_.z, nz_), z1 = index(b.hi.z, origin_.z, nz_);
    for (std::uint32_t z = z0; z <= z1; ++z)
      for (std::uint32_t y = y0; y <= y1; ++y)
        for (std::uint32_t x = x0; x <= x1; ++x) marks_[(std::size_t(z) * ny_ + y) * nx_ + x] |= kOccupied;
  }
  // A point within r of a box lies within ceil(r / cell) cells of a cell it occupies; one more cell for
  // the rounding of either cell index.
  dilate(marks_, nx_, ny_, nz_, kOccupied, kNear, int(std::ceil(near * inv_cell_)) + 1);
  dilate(marks_, nx_, ny_, nz_, kOccupied, kWithin, int(std::ceil(within * inv_cell_)) + 1);
  for (std::uint8_t& m : marks_) m &= kNear | kWithin;
}

std::uint8_t ReachGrid::reach(const Vec3f& p) const {
  if (marks_.empty()) return kNear | kWithin;  // no grid: every query is made
  const float fx = (p.x - origin_.x) * inv_cell_, fy = (p.y - origin_.y) * inv_cell_,
              fz = (p.z - origin_.z) * inv_cell_;
  // Outside the grid (or not finite): beyond every reach.
  if (!(fx >= 0 && fy >= 0 && fz >= 0 && fx < float(nx_) && fy < float(ny_) && fz < float(nz_))) return 0;
  const std::size_t x = std::min(std::uint32_t(fx), nx_ - 1), y = std::min(std::uint32_t(fy), ny_ - 1),
                    z = std::min(std::uint32_t(fz), nz_ - 1);
  return marks_[(z * ny_ + y) * nx_ + x];
}

}  // namespace detail

Vec3d evaluate_tuple(const NormalMesh& mesh, std::uint32_t triangle, double u, double v, double d) {
  const Corner k = corners(mesh, triangle);
  const double w = 1 - u - v;
  const Vec3d p = k.a * w + k.b * u + k.c * v;
  const Vec3d n = k.na * w + k.nb * u + k.nc * v;
  return p + normalized(n) * d;
}

bool parallel_plane_tuple(const NormalMesh& mesh, std::uint32_t triangle, const Vec3d& point,
                          SkinTupleD& out) {
  const Corner k = corners(mesh, triangle);
  double u, v, d;
  if (!parallel_plane(k, point, u, v, d)) return false;
  out = {triangle, u, v, d, norm(evaluate_tuple(mesh, triangle, u, v, d) - point)};
  return true;
}

namespace {

//! Newton refinement (method.md) of the tuple (u, v, d) on triangle k, from the parallel-plane start.
bool refine_tuple(const Corner& k, std::uint32_t triangle, const Vec3d& point, const TupleOptions& options,
                  double u, double v, double d, SkinTupleD& out) {
  const double edge = std::max({norm(k.b - k.a), norm(k.c - k.b), norm(k.a - k.c)});
  const double tol = options.tolerance * edge;
  const Vec3d eu = k.b - k.a, ev = k.c - k.a, dnu = k.nb - k.na, dnv = k.nc - k.na;
  double err = 0;
  for (int step = 0;; ++step) {
    const double w = 1 - u - v;
    const Vec3d n = k.na * w + k.nb * u + k.nc * v;
    const double len = norm(n);
    if (!(len > 0)) return false;
    const Vec3d nh = n / len;
    const Vec3d f = k.a * w + k.b * u + k.c * v + nh * d - point;
    err = norm(f);
    if (err <= tol || step == options.max_newton_steps) break;
    // d(N/|N|)/du = (dN/du - nh (nh . dN/du)) / |N|
    const Vec3d dnh_u = (dnu - nh * dot(nh, dnu)) / len;
    const Vec3d dnh_v = (dnv - nh * dot(nh, dnv)) / len;
    Vec3d delta;
    if (!solve3(eu + dnh_u * d, ev + dnh_v * d, nh, -f, delta)) break;
    u += delta.x;
    v += delta.y;
    d += delta.z;
    if (!(std::isfinite(u) && std::isfinite(v) && std::isfinite(d))) return false;
  }
  out = {triangle, u, v, d, err};
  return true;
}

}  // namespace

bool compute_tuple(const NormalMesh& mesh, std::uint32_t triangle, const Vec3d& point,
                   const TupleOptions& options, SkinTupleD& out) {
  const Corner k = corners(mesh, triangle);
  double u, v, d;
  if (!parallel_plane(k, point, u, v, d)) return false;
  return refine_tuple(k, triangle, point, options, u, v, d, out);
}

PointMapper::PointMapper(NormalMesh domain, const MappingOptions& options)
    : domain_(std::move(domain)), options_(options) {
  if (domain_.normals.size() != domain_.vertices.size())
    throw InvalidInput("PointMapper: " + std::to_string(domain_.normals.size()) + " normals for " +
                       std::to_string(domain_.vertices.size()) + " vertices");
  if (domain_.faces.empty()) throw InvalidInput("PointMapper: the domain has no triangles");
  Box3f box;
  for (const Vec3f& p : domain_.vertices) box.add(p);
  diagonal_ = box.diagonal();
  tol_abs_ = options_.candidate_tolerance * diagonal_;
  max_offset_abs_ = options_.max_offset * diagonal_;
  max_error_abs_ = options_.max_error * diagonal_;
  slack_abs_ = options_.error_slack * diagonal_;
  // The scene borrows the domain's arrays (not copied).
  domain_.vertices.reserve(domain_.vertices.size() + 1);
  scene_ = std::make_unique<TriangleScene>(TriangleScene::Borrow{}, domain_.vertices, domain_.faces);
  bounds_.resize(domain_.faces.size());
  for (std::size_t f = 0; f < domain_.faces.size(); ++f)
    bounds_[f] = detail::start_bound(domain_, std::uint32_t(f), options_.alpha, options_.beta);
  float longest = 0;
  for (std::size_t f = 0; f < domain_.faces.size(); ++f) {
    const Tri& t = domain_.faces[f];
    for (int k = 0; k < 3; ++k) {
      longest = std::max(longest, norm(domain_.vertices[t[k]] - domain_.vertices[t[(k + 1) % 3]]));
    }
  }
  margin_ = float(std::max(-options_.alpha, options_.beta - 1.0) * 2.0 * longest) + 1e-6f * diagonal_;
  // A candidate's box grown by the tolerance must contain the point (visit_candidate); coverage looks
  // no farther than its radius. Both grown by a thousandth for the float comparisons.
  reach_ = detail::ReachGrid(domain_, float(tol_abs_ * 1.001),
                             float(std::max(tol_abs_, options_.coverage_radius * diagonal_) * 1.001));

  // Boundary edges: used by exactly one triangle. The half-edges (3 f + k: edge k of face f) are
  // bucketed by their lower vertex (counting sort, 4 bytes per half-edge and per vertex); within a
  // bucket, an edge is on the boundary when no other half-edge there ends at its higher vertex.
  const std::size_t nv = domain_.vertices.size(), nh = domain_.faces.size() * 3;
  const auto ends = [&](std::uint32_t h) {
    const Tri& t = domain_.faces[h / 3];
    return std::minmax(t[h % 3], t[(h % 3 + 1) % 3]);
  };
  std::vector<std::uint32_t> first(nv + 1, 0);
  for (std::uint32_t h = 0; h < nh; ++h) ++first[ends(h).first + 1];
  for (std::size_t v = 0; v < nv; ++v) first[v + 1] += first[v];
  std::vector<std::uint32_t> bucket(nh);
  {
    std::vector<std::uint32_t> next(first.begin(), first.end() - 1);
    for (std::uint32_t h = 0; h < nh; ++h) bucket[next[ends(h).first]++] = h;
  }
  boundary_edge_.assign(domain_.faces.size(), 0);
  boundary_vertex_.assign(nv, 0);
  for (std::size_t v = 0; v < nv; ++v)
    for (std::uint32_t i = first[v]; i < first[v + 1]; ++i) {
      const std::uint32_t h = bucket[i], other = ends(h).second;
      bool shared = false;
      for (std::uint32_t j = first[v]; j < first[v + 1] && !shared; ++j)
        shared = j != i && ends(bucket[j]).second == other;
      if (shared) continue;
      boundary_edge_[h / 3] |= std::uint8_t(1u << (h % 3));
      boundary_vertex_[v] = boundary_vertex_[other] = 1;
    }
}

NormalMesh PointMapper::take_domain() && {
  scene_.reset();
  // Move-assigned empties: `= {}` would keep the capacity.
  bounds_ = std::vector<detail::StartBound>();
  boundary_edge_ = std::vector<std::uint8_t>();
  boundary_vertex_ = std::vector<std::uint8_t>();
  reach_ = detail::ReachGrid();
  return std::move(domain_);
}

namespace {

struct MapQuery {
  const NormalMesh* domain;
  const std::vector<detail::StartBound>* bounds;
  const MappingOptions* options;
  Vec3f p;
  Vec3d pd;
  double tol, max_offset, max_error, slack, margin;
  bool have = false, have_inside = false;
  SkinTupleD best;
};

bool visit_candidate(void* user, std::uint32_t t, float& radius) {
  auto& q = *static_cast<MapQuery*>(user);
  const Tri& tri = q.domain->faces[t];
  Box3f b;
  for (std::uint32_t i : tri) b.add(q.domain->vertices[i]);
  const float e = float(q.tol);
  // The papers' bin: the triangle's bounding box grown by e contains the point.
  if (q.p.x < b.lo.x - e || q.p.x > b.hi.x + e || q.p.y < b.lo.y - e || q.p.y > b.hi.y + e ||
      q.p.z < b.lo.z - e || q.p.z > b.hi.z + e)
    return false;
  const double lo = q.options->alpha, hi = q.options->beta;
  if (!detail::start_may_be_kept(*q.domain, t, (*q.bounds)[t], q.p, lo, hi)) return false;
  // The parallel-plane start is cheap; reject clearly-outside candidates before Newton, which starts
  // from it (the same start compute_tuple computes, so the tuple is compute_tuple's bit for bit).
  const Corner k = corners(*q.domain, t);
  double u0, v0, d0;
  if (!parallel_plane(k, q.pd, u0, v0, d0)) return false;
  if (!detail::start_is_kept(u0, v0, lo, hi)) return false;
  SkinTupleD c;
  if (!refine_tuple(k, t, q.pd, q.options->tuple, u0, v0, d0, c)) return false;
  const double w = c.u + c.v;
  // Heuristic 2: barycentrics within [alpha, beta].
  if (c.u < lo || c.u > hi || c.v < lo || c.v > hi || w < lo || w > hi) return false;
  // Heuristic 3: offset; 4: reconstruction error.
  if (std::abs(c.d) > q.max_offset || c.error > q.max_error) return false;
  const bool inside = c.u >= 0 && c.v >= 0 && w <= 1;
  if (q.have) {
    // Heuristic 1: an inside incumbent is only replaced by an inside tuple.
    if (q.have_inside && !inside) return false;
    // Heuristics 5 and 6: not a larger offset, not a larger error (at rounding precision).
    if (std::abs(c.d) > std::abs(q.best.d)) return false;
    if (c.error > q.best.error + q.slack) return false;
  }
  q.best = c;
  q.have = true;
  q.have_inside = inside;
  // A triangle whose tuple could still replace this one has |d| <= |best.d|, so its foot point (inside,
  // or outside by at most the barycentric tolerance) lies within |best.d| + margin of p.
  const float r = float(std::abs(c.d) + q.margin);
  if (r < radius) {
    radius = r;
    return true;
  }
  return false;
}

}  // namespace

bool PointMapper::map(const Vec3f& p, SkinTupleD& out, std::vector<std::uint32_t>& /*scratch*/) const {
  if (!(reach_.reach(p) & detail::ReachGrid::kNear)) return false;  // no candidate's grown box holds p
  MapQuery q{&domain_,       &bounds_,   &options_, p,     Vec3d(p), tol_abs_, max_offset_abs_,
             max_error_abs_, slack_abs_, margin_,   false, false,    {}};
  // Every candidate's grown box contains p, so it lies within sqrt(3) e of p.
  const float radius = float(std::min(tol_abs_ * 1.7320508, max_offset_abs_ + margin_));
  scene_->visit_near(p, radius, visit_candidate, &q);
  if (q.have) out = q.best;
  return q.have;
}

bool PointMapper::covered(const Vec3f& p, std::uint32_t* hint) const {
  if (!(reach_.reach(p) & detail::ReachGrid::kWithin)) return false;  // nothing within the radius
  float radius = float(options_.coverage_radius * diagonal_);
  if (hint && *hint < domain_.faces.size()) {
    // A radius a little above the hint triangle's distance prunes the search but keeps every triangle
    // at the least distance, so the search ends on the one it would end on from the full radius (the
    // first such triangle in the BVH's order); the margin covers the float rounding of the bounds.
    const Tri& t = domain_.faces[*hint];
    int feature = 0;
    const Vec3f q = closest_point_on_triangle(p, domain_.vertices[t[0]], domain_.vertices[t[1]],
                                              domain_.vertices[t[2]], &feature);
    radius = std::min(radius, norm(q - p) * (1 + 1e-4f) + 1e-6f * diagonal_);
  }
  const ClosestPoint c = scene_->closest_point(p, radius);
  if (!c.found) return false;
  if (hint) *hint = c.triangle;
  if (c.feature == 0) return true;
  const Tri& t = domain_.faces[c.triangle];
  if (c.feature <= 3) return !(boundary_edge_[c.triangle] & (1u << (c.feature - 1)));
  return !boundary_vertex_[t[c.feature - 4]];
}

}  // namespace skinbank
