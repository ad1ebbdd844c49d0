#include "compute/base_fitting.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <cmath>
#include <optional>

#include "compute/loop_subdivision.h"
#include "compute/self_intersection.h"
#include "compute/vertex_normals.h"
#include "core/errors.h"

namespace skinbank {

Vec3d template_axis_point(const Mesh& template_mesh) {
  // Kasa circle fit: x^2 + z^2 + D x + E z + F = 0, linear least squares.
  const std::size_t n = template_mesh.vertices.size();
  Eigen::MatrixXd a(n, 3);
  Eigen::VectorXd b(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3f& p = template_mesh.vertices[i];
    a(i, 0) = p.x;
    a(i, 1) = p.z;
    a(i, 2) = 1;
    b(i) = -(double(p.x) * p.x + double(p.z) * p.z);
  }
  const Eigen::Vector3d s = a.colPivHouseholderQr().solve(b);
  return {-s(0) / 2, 0, -s(1) / 2};
}

namespace {

// Moves apart every pair of RBF targets closer than `ratio` of their aligned template distance along
// the template's direction between them (see FitOptions::min_feature_spacing). Each such pair keeps its
// midpoint and the part of its separation across that direction. A few sweeps, since one point can be
// in several pairs. Returns the number of points moved.
std::size_t keep_feature_spacing(const std::vector<Vec3d>& centers, std::vector<Vec3d>& targets,
                                 double ratio) {
  if (ratio <= 0) return 0;
  const std::size_t m = centers.size();
  std::vector<char> moved(m, 0);
  for (int sweep = 0; sweep < 4; ++sweep) {
    bool any = false;
    for (std::size_t i = 0; i < m; ++i)
      for (std::size_t j = i + 1; j < m; ++j) {
        const Vec3d along_template = centers[i] - centers[j];
        const double length = norm(along_template);
        if (!(length > 0)) continue;
        const Vec3d d = along_template / length;
        Vec3d separation = targets[i] - targets[j];
        const double along = dot(separation, d);
        const double wanted = ratio * length;
        // A relative slack keeps a pair that meets the bound from being moved again by rounding.
        if (along >= wanted * (1 - 1e-9)) continue;
        separation += (wanted - along) * d;
        const Vec3d mid = 0.5 * (targets[i] + targets[j]);
        targets[i] = mid + 0.5 * separation;
        targets[j] = mid - 0.5 * separation;
        moved[i] = moved[j] = 1;
        any = true;
      }
    if (!any) break;
  }
  return std::size_t(std::count(moved.begin(), moved.end(), 1));
}

// The footprint of one base vertex: its centre and kFootprintRings rings of 6k rays (k = 1..rings) at
// radii k / (rings + 1) of the bandwidth, so every ray has a positive tricube weight: 61 rays, spaced
// about a fifth of the bandwidth apart, fine enough to resolve scan-line ripples shorter than a base
// edge (point samples at the base vertices alias them into the base).
constexpr int kFootprintRings = 4;
constexpr std::size_t kFootprintRays = 3 * kFootprintRings * (kFootprintRings + 1);  // 6 + 12 + ... + 6k
// Least share of the footprint's weight that must hit the scan for the footprint to be fitted.
constexpr double kMinFootprintWeight = 0.25;
// Cleveland's robustness iterations (he recommends two; a third changes nothing measurable).
constexpr int kRobustnessIterations = 2;

//! LOESS's distance weight, rho = distance / bandwidth in [0, 1].
double tricube(double rho) { return std::pow(1 - rho * rho * rho, 3); }

struct HeightSample {
  double x = 0, y = 0;  //!< footprint coordinates / bandwidth, in the tangent plane of the ray direction
  double h = 0;         //!< signed hit distance along the ray direction (the height field)
  double w = 0;         //!< tricube weight of the distance to the centre
};

//! Robust local regression (LOESS, Cleveland 1979) of the height field at the footprint's centre: a
//! weighted least-squares quadratic h(x, y) (a plane where the samples cannot determine a quadratic, as
//! on a thin strip along a hole's rim), re-weighted by the bisquare of the residuals over six times
//! their median, which gives zero weight to spikes and stray hits. A quadratic reproduces the surface's
//! curvature, so a clean surface is fitted without the bias a footprint mean has (sagging into
//! concavities, cutting convexities); the ripples, narrower than the footprint, average out. nullopt
//! when even a plane is not determined.
std::optional<double> loess_height(std::span<const HeightSample> samples) {
  // A footprint's samples (its rays and the centre) fit in fixed storage: no allocation per vertex.
  constexpr int kMaxSamples = int(kFootprintRays) + 1;
  using Design = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxSamples, 6>;
  using Column = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxSamples, 1>;
  const Eigen::Index n = Eigen::Index(samples.size());
  if (n < 3) return std::nullopt;
  assert(n <= kMaxSamples);  // the centre and the rings' rays
  std::array<double, kMaxSamples> robust;
  robust.fill(1.0);
  double height = 0;
  for (int iteration = 0; iteration <= kRobustnessIterations; ++iteration) {
    std::optional<Column> coefficients;
    for (const int terms : {6, 3}) {
      Design a(n, terms);
      Column b(n);
      for (Eigen::Index j = 0; j < n; ++j) {
        const HeightSample& s = samples[std::size_t(j)];
        const double w = std::sqrt(s.w * robust[std::size_t(j)]);
        a(j, 0) = w;
        a(j, 1) = w * s.x;
        a(j, 2) = w * s.y;
        if (terms == 6) {
          a(j, 3) = w * s.x * s.x;
          a(j, 4) = w * s.x * s.y;
          a(j, 5) = w * s.y * s.y;
        }
        b(j) = w * s.h;
      }
      Eigen::ColPivHouseholderQR<Design> qr(a);
      // Coordinates are in bandwidth units, so a pivot 1e-3 of the largest means an extrapolation far
      // outside the samples' spread: treat it as undetermined.
      qr.setThreshold(1e-3);
      if (qr.rank() == terms) {
        coefficients = qr.solve(b);
        break;
      }
    }
    if (!coefficients) return std::nullopt;
    const Column& c = *coefficients;
    height = c(0);
    if (iteration == kRobustnessIterations) break;
    std::array<double, kMaxSamples> residual, sorted;
    for (std::size_t j = 0; j < samples.size(); ++j) {
      const HeightSample& s = samples[j];
      double f = c(0) + c(1) * s.x + c(2) * s.y;
      if (c.size() == 6) f += c(3) * s.x * s.x + c(4) * s.x * s.y + c(5) * s.y * s.y;
      residual[j] = std::abs(s.h - f);
    }
    std::copy_n(residual.begin(), samples.size(), sorted.begin());
    const auto middle = sorted.begin() + std::ptrdiff_t(samples.size() / 2);
    std::nth_element(sorted.begin(), middle, sorted.begin() + std::ptrdiff_t(samples.size()));
    const double scale = 6 * *middle;
    if (!(scale > 0)) break;  // an exact fit: nothing to re-weight
    for (std::size_t j = 0; j < samples.size(); ++j) {
      const double u = residual[j] / scale;
      robust[j] = u < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
    }
  }
  return height;
}

//! Mean length of the edges at each vertex (every face contributes each of its edges to both ends).
std::vector<float> mean_edge_lengths(std::span<const Vec3f> vertices, std::span<const Tri> faces) {
  std::vector<double> sum(vertices.size(), 0.0);
  std::vector<int> count(vertices.size(), 0);
  for (const Tri& t : faces)
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = t[e], b = t[(e + 1) % 3];
      const double len = norm(Vec3d(vertices[a]) - Vec3d(vertices[b]));
      sum[a] += len;
      sum[b] += len;
      ++count[a];
      ++count[b];
    }
  std::vector<float> out(vertices.size(), 0.f);
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (count[i] > 0) out[i] = float(sum[i] / count[i]);
  return out;
}

//! Whether face t of the refined base is folded over against its shape on the RBF-deformed template:
//! its normal turned by 90 degrees or more (or the face collapsed). A degenerate RBF face is never
//! flagged.
bool folded(const Tri& t, std::span<const Vec3f> rbf, std::span<const Vec3f> refined) {
  const Vec3d a0(rbf[t[0]]), a1(refined[t[0]]);
  const Vec3d n0 = cross(Vec3d(rbf[t[1]]) - a0, Vec3d(rbf[t[2]]) - a0);
  const Vec3d n1 = cross(Vec3d(refined[t[1]]) - a1, Vec3d(refined[t[2]]) - a1);
  return squared_norm(n0) > 0 && dot(n0, n1) <= 0;
}

// The fold guard's steps for one vertex: first its move is replaced by its refined neighbours' mean
// move, then halved this many times, then undone.
constexpr int kMaxHalvings = 4;

//! Each vertex's neighbours, once per face they share (an interior edge's other end twice).
std::vector<std::vector<std::uint32_t>> face_rings(std::size_t vertex_count, std::span<const Tri> faces) {
  std::vector<std::vector<std::uint32_t>> ring(vertex_count);
  for (const Tri& t : faces)
    for (int k = 0; k < 3; ++k) {
      ring[t[k]].push_back(t[(k + 1) % 3]);
      ring[t[k]].push_back(t[(k + 2) % 3]);
    }
  return ring;
}

//! The fold guard (FitOptions::fold_guard). While some base face is folded against its RBF shape, the
//! face's vertex whose move departs most from the mean of the other two moves takes one step back:
//! the first time, its move becomes the mean move of its refined neighbours (what the surrounding
//! surface suggests: a vertex whose ray met another sheet, or whose neighbours' rays found nothing,
//! is brought in line with them); after that, its move is halved; after kMaxHalvings halvings it
//! keeps its RBF position. A face whose three vertices are at their RBF positions has its RBF shape,
//! and every pass takes one step of at least one vertex, so the loop ends. A vertex whose move was
//! changed is no longer on the scan (on_scan = 0). Returns the number of such vertices.
std::size_t unfold(std::span<const Vec3f> rbf, std::vector<Vec3f>& refined, std::vector<char>& on_scan,
                   std::span<const Tri> faces) {
  const std::size_t n = rbf.size();
  const std::vector<std::vector<std::uint32_t>> ring = face_rings(n, faces);
  const auto move = [&](std::uint32_t v) { return Vec3d(refined[v]) - Vec3d(rbf[v]); };
  std::vector<int> steps(n, 0);  // 0: as projected; 1: neighbours' mean; 1 + h: halved h times
  std::vector<Vec3f> start(n);   // the move that halvings shorten
  std::vector<char> marked(n, 0);
  for (;;) {
    bool any = false;
    std::fill(marked.begin(), marked.end(), 0);
    for (const Tri& t : faces) {
      if (!folded(t, rbf, refined)) continue;
      int pick = -1;
      double worst = -1;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = t[k];
        if (!on_scan[v] || steps[v] > 1 + kMaxHalvings) continue;
        const double departure = norm(move(v) - (move(t[(k + 1) % 3]) + move(t[(k + 2) % 3])) * 0.5);
        if (departure > worst) {
          worst = departure;
          pick = k;
        }
      }
      if (pick >= 0) marked[t[pick]] = any = true;
    }
    if (!any) break;
    std::vector<Vec3f> next = refined;  // every step of a pass sees the same positions
    for (std::uint32_t v = 0; v < n; ++v) {
      if (!marked[v]) continue;
      if (steps[v]++ == 0) {
        Vec3d sum{};
        int count = 0;
        for (const std::uint32_t u : ring[v])
          if (on_scan[u]) {
            sum = sum + move(u);
            ++count;
          }
        start[v] = count ? Vec3f(sum * (1.0 / count)) : Vec3f{};
        next[v] = rbf[v] + start[v];
      } else {
        next[v] = steps[v] > 1 + kMaxHalvings ? rbf[v] : rbf[v] + start[v] * std::ldexp(1.f, 1 - steps[v]);
      }
    }
    refined = std::move(next);
  }
  std::size_t changed = 0;
  for (std::size_t v = 0; v < n; ++v)
    if (steps[v] > 0) {
      on_scan[v] = 0;
      ++changed;
    }
  return changed;
}

//! The crossing guard (with FitOptions::fold_guard). The fold guard looks at one face at a time; two
//! sheets of the base can still pass through each other without either face turning over: the
//! template's closed lips where the scan's lips roll into the mouth, each lip's vertices projected onto
//! the other's skin. While some pairs of refined faces cross, every corner of such a face takes a step
//! back towards its RBF position (its move halved; after kMaxHalvings halvings it keeps its RBF
//! position), and is no longer on the scan. A base that still crosses itself then has its RBF shape
//! there, which the fit's check judges. Returns the number of vertices moved.
std::size_t uncross(std::span<const Vec3f> rbf, std::vector<Vec3f>& refined, std::vector<char>& on_scan,
                    std::span<const Tri> faces) {
  std::vector<int> halvings(rbf.size(), 0);
  std::size_t changed = 0;
  for (int round = 0; round <= kMaxHalvings; ++round) {
    const SelfIntersections crossing = find_self_intersections(refined, faces, faces.size());
    if (crossing.pairs == 0) break;
    std::vector<char> marked(rbf.size(), 0);
    for (const auto& [a, b] : crossing.examples)
      for (const std::uint32_t f : {a, b})
        for (const std::uint32_t v : faces[f]) marked[v] = 1;
    for (std::size_t v = 0; v < rbf.size(); ++v) {
      if (!marked[v] || refined[v] == rbf[v]) continue;
      changed += halvings[v] == 0;
      refined[v] = ++halvings[v] > kMaxHalvings ? rbf[v] : rbf[v] + (refined[v] - rbf[v]) * 0.5f;
      on_scan[v] = 0;
    }
  }
  return changed;
}

//! Tangential relaxation (FitOptions::relaxation_steps): the projection moves each vertex along its
//! own normal, so where the normals converge (into a crease, round a nostril's rim, the mouth's corners)
//! neighbouring vertices bunch up on the scan, and the base's faces there are squashed against the
//! template's. Each step moves every refined vertex, within the tangent plane of the refined base, by
//! `relaxation_rate` of the way to where its neighbours' mean plus its own offset from their mean on the
//! RBF-deformed template would put it (the RBF shape's Laplacian coordinates, the template's spacing of
//! vertices along the surface), and projects it onto the scan again along the base's normal as the
//! refinement does (footprint included). A vertex whose new position finds no surface stays where it
//! was. The base keeps the scan's shape across the surface and the template's spacing along it.
template <class Project>
void relax(std::span<const Vec3f> rbf, std::vector<Vec3f>& refined, const std::vector<char>& on_scan,
           std::span<const Tri> faces, const FitOptions& options, std::span<const float> edge,
           const Project& project) {
  const std::size_t n = rbf.size();
  const std::vector<std::vector<std::uint32_t>> ring = face_rings(n, faces);
  for (int step = 0; step < options.relaxation_steps; ++step) {
    const std::vector<Vec3f> normals = area_weighted_normals(refined, faces);
    std::vector<Vec3f> next = refined;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const auto& r) {
      std::vector<HeightSample> samples;
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        if (!on_scan[i] || ring[i].empty() || squared_norm(normals[i]) == 0.f) continue;
        Vec3d mean_refined{}, mean_rbf{};
        for (const std::uint32_t u : ring[i]) {
          mean_refined = mean_refined + Vec3d(refined[u]);
          mean_rbf = mean_rbf + Vec3d(rbf[u]);
        }
        const double w = 1.0 / double(ring[i].size());
        const Vec3d normal(normals[i]);
        Vec3d d = mean_refined * w + (Vec3d(rbf[i]) - mean_rbf * w) - Vec3d(refined[i]);
        d = d - normal * dot(d, normal);
        const Vec3f q(Vec3d(refined[i]) + d * options.relaxation_rate);
        if (const std::optional<float> t =
                project(q, normals[i], normals[i], float(options.footprint) * edge[i], samples))
          next[i] = q + normals[i] * *t;
      }
    });
    refined = std::move(next);
  }
}

}  // namespace

BaseFit fit_base_model(const Mesh& template_mesh, const FeatureMatch& matches,
                       const SubdivisionHierarchy& hierarchy, const TriangleScene& scan,
                       const FitOptions& options) {
  const std::size_t m = matches.template_vertices.size();
  if (m != matches.scan_points.size()) throw InvalidInput("fit: feature point lists differ in length");
  if (m < 6)
    throw InvalidInput("fit: " + std::to_string(m) + " feature points matched, at least 6 are needed");
  std::vector<Vec3d> from(m), to(m);
  for (std::size_t i = 0; i < m; ++i) {
    if (matches.template_vertices[i] >= template_mesh.vertices.size())
      throw InvalidInput("fit: feature vertex " + std::to_string(matches.template_vertices[i]) +
                         " out of range");
    if (!is_finite(matches.scan_points[i])) throw InvalidInput("fit: a scan feature point is not finite");
    from[i] = Vec3d(template_mesh.vertices[matches.template_vertices[i]]);
    to[i] = Vec3d(matches.scan_points[i]);
  }
  BaseFit fit;
  // Step 1: normalize (similarity template -> scan).
  fit.to_scan = fit_similarity(from, to);

  // Step 2: RBF from the aligned feature points to the scan's, evaluated at every template vertex.
  std::vector<Vec3d> centers(m);
  for (std::size_t i = 0; i < m; ++i) centers[i] = fit.to_scan.apply(from[i]);
  fit.spread_features = keep_feature_spacing(centers, to, options.min_feature_spacing);
  const RbfInterpolator rbf(centers, to, options.rbf);
  fit.deformed_template.resize(template_mesh.vertices.size());
  for (std::size_t i = 0; i < template_mesh.vertices.size(); ++i)
    fit.deformed_template[i] = Vec3f(rbf.evaluate(fit.to_scan.apply(Vec3d(template_mesh.vertices[i]))));

  // Step 3: Loop subdivision to base level.
  fit.base = hierarchy.to_base(fit.deformed_template);

  // Step 4: refinement onto the scan.
  Box3f box;
  for (const Vec3f& p : fit.deformed_template) box.add(p);
  const float max_dist = float(options.max_projection * box.diagonal());
  const std::vector<Vec3f> normals = area_weighted_normals(fit.base, hierarchy.base_faces());
  const Vec3d axis_point = fit.to_scan.apply(template_axis_point(template_mesh));
  const Vec3d axis_dir = normalized(fit.to_scan.apply_linear({0, 1, 0}));
  const std::vector<float> edge = mean_edge_lengths(fit.base, hierarchy.base_faces());
  double footprint_weight = 1;  // the centre
  for (int k = 1; k <= kFootprintRings; ++k)
    footprint_weight += 6 * k * tricube(double(k) / (kFootprintRings + 1));
  // The move of a point p along dir onto the scan: its footprint's robust local fit, or its own ray's
  // hit, or nothing (no surface within the threshold). `normal` is the normal the hits are tested against.
  const auto project = [&](const Vec3f& p, const Vec3f& dir, const Vec3f& normal, float bandwidth,
                           std::vector<HeightSample>& samples) -> std::optional<float> {
    const auto agrees = [&](const RayHit& h) {
      return h.hit && std::abs(dot(normalized(h.geometric_normal), normal)) >= options.min_normal_agreement;
    };
    // No surface under the vertex: a hole (or beyond the scan's edge). The vertex keeps its RBF
    // position whatever its footprint's rim reaches.
    const RayHit centre = scan.cast_both_ways(p, dir, max_dist);
    if (!centre.hit) return std::nullopt;
    std::optional<float> t;
    if (agrees(centre)) t = centre.t;
    if (bandwidth > 0) {
      // The footprint: parallel rays from the plane perpendicular to dir through the centre's hit (p
      // itself when that hit was rejected), each looking for the surface at most a bandwidth away (the
      // nearest hit within max_dist could jump to another sheet in a crease, chin over neck) and kept
      // on the same normal test as a single projection.
      const Vec3f helper = std::abs(dir.x) < 0.9f ? Vec3f{1, 0, 0} : Vec3f{0, 1, 0};
      const Vec3f t1 = normalized(cross(dir, helper)), t2 = cross(dir, t1);
      const float level = t ? *t : 0.f;
      const float window = std::min(bandwidth, max_dist);
      samples.clear();
      if (t) samples.push_back({0, 0, *t, 1});
      // The footprint's rays are parallel neighbours: cast together, as ray packets.
      std::array<Vec3f, kFootprintRays> origins;
      std::array<HeightSample, kFootprintRays> at;
      std::size_t count = 0;
      for (int k = 1; k <= kFootprintRings; ++k) {
        const double rho = double(k) / (kFootprintRings + 1);
        const double w = tricube(rho);
        for (int j = 0; j < 6 * k; ++j, ++count) {
          // Rings turned by half a step against each other, so rays do not line up radially.
          const double angle = 2 * M_PI * (j + 0.5 * (k % 2)) / (6 * k);
          const double x = rho * std::cos(angle), y = rho * std::sin(angle);
          origins[count] = p + dir * level + t1 * float(x * bandwidth) + t2 * float(y * bandwidth);
          at[count] = {x, y, 0, w};
        }
      }
      std::array<RayHit, kFootprintRays> hits;
      scan.cast_both_ways(origins, dir, window, hits);
      for (std::size_t i = 0; i < count; ++i)
        if (agrees(hits[i])) samples.push_back({at[i].x, at[i].y, level + hits[i].t, at[i].w});
      // A footprint mostly off the scan (a strip of surface between holes, a jagged scan edge) is not
      // fitted: extrapolating a few rays would be less reliable than the centre's own hit.
      double accepted = 0;
      for (const HeightSample& s : samples) accepted += s.w;
      if (accepted >= kMinFootprintWeight * footprint_weight)
        if (const std::optional<double> height = loess_height(samples);
            height && std::abs(*height) <= max_dist)
          t = float(*height);
    }
    return t;
  };
  // Base vertices on the held faces alone are not projected (FeatureMatch::held_faces).
  std::vector<char> held(fit.base.size(), 0);
  if (!matches.held_faces.empty()) {
    const std::span<const Tri> bf = hierarchy.base_faces();
    std::vector<char> held_face(template_mesh.faces.size(), 0);
    for (const std::uint32_t f : matches.held_faces)
      if (std::size_t(f) < held_face.size()) held_face[f] = 1;
    std::vector<char> on_held(fit.base.size(), 0), on_other(fit.base.size(), 0);
    for (std::uint32_t b = 0; b < bf.size(); ++b)
      for (const std::uint32_t v : bf[b])
        (held_face[ancestor_face(b, hierarchy.base_levels())] ? on_held : on_other)[v] = 1;
    for (std::size_t v = 0; v < fit.base.size(); ++v) held[v] = on_held[v] && !on_other[v];
    fit.held = std::size_t(std::count(held.begin(), held.end(), 1));
  }
  std::vector<Vec3f> refined = fit.base;
  fit.on_scan.assign(fit.base.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, fit.base.size()), [&](const auto& r) {
    std::vector<HeightSample> samples;
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      if (held[i]) continue;
      const Vec3f p = fit.base[i];
      Vec3f dir = normals[i];
      if (options.projection == Projection::Cylindrical) {
        const Vec3d rel = Vec3d(p) - axis_point;
        dir = Vec3f(normalized(rel - axis_dir * dot(rel, axis_dir)));
      }
      if (squared_norm(dir) == 0.f) continue;
      const std::optional<float> t = project(p, dir, normals[i], float(options.footprint) * edge[i], samples);
      if (!t) continue;
      refined[i] = p + dir * *t;
      fit.on_scan[i] = 1;
    }
  });
  if (options.relaxation_steps > 0)
    relax(fit.base, refined, fit.on_scan, hierarchy.base_faces(), options, edge, project);
  if (options.fold_guard) {
    fit.unfolded = unfold(fit.base, refined, fit.on_scan, hierarchy.base_faces());
    fit.uncrossed = uncross(fit.base, refined, fit.on_scan, hierarchy.base_faces());
  }
  fit.base = std::move(refined);
  fit.projected = std::size_t(std::count(fit.on_scan.begin(), fit.on_scan.end(), 1));
  fit.kept = fit.base.size() - fit.projected;
  return fit;
}

FitDistances distances_to_scan(std::span<const Vec3f> points, const TriangleScene& scan) {
  struct Acc {
    double sum = 0, max = 0;
  };
  const Acc acc = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, points.size()), Acc{},
      [&](const auto& r, Acc a) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const ClosestPoint c = scan.closest_point(points[i], INFINITY);
          const double d = c.found ? c.distance : 0.0;
          a.sum += d * d;
          a.max = std::max(a.max, d);
        }
        return a;
      },
      [](Acc a, const Acc& b) {
        return Acc{a.sum + b.sum, std::max(a.max, b.max)};
      });
  FitDistances out;
  if (!points.empty()) out.rms = std::sqrt(acc.sum / double(points.size()));
  out.max = acc.max;
  return out;
}

}  // namespace skinbank
