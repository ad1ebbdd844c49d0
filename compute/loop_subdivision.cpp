// Loop subdivision as fixed linear stencils. C. Loop, "Smooth subdivision surfaces based on
// triangles", M.S. thesis, University of Utah, 1987: interior vertex weights (1 - n*beta, beta) with
// beta = (1/n) (5/8 - (3/8 + 1/4 cos(2 pi / n))^2), interior edge points 3/8-3/8-1/8-1/8. Boundary
// curves are subdivided as cubic B-splines (Hoppe et al., "Piecewise smooth surface reconstruction",
// SIGGRAPH 1994): boundary vertices 1/8-6/8-1/8 with their two boundary neighbours, boundary edge
// points at the midpoint, so that the boundary limit curve depends on boundary vertices only.
#include "compute/loop_subdivision.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <utility>

#include "core/errors.h"

namespace skinbank {

namespace {

constexpr std::uint32_t kNone = UINT32_MAX;

// One undirected edge: endpoints in the orientation of its first face, the vertex opposite it in
// each of its (at most two) faces.
struct Edge {
  std::uint32_t a, b;
  std::uint32_t opposite[2];
  std::uint32_t face_count;
};

double loop_beta(std::uint32_t n) {
  const double c = 3.0 / 8.0 + 0.25 * std::cos(2.0 * std::numbers::pi / n);
  return (5.0 / 8.0 - c * c) / n;
}

}  // namespace

LoopStep make_loop_step(std::span<const Tri> faces, std::uint32_t vertex_count) {
  // 4 * F children must be addressable, and V + E vertices (E <= 3F).
  if (faces.size() > (std::size_t{1} << 30))
    throw InvalidInput("make_loop_step: " + std::to_string(faces.size()) + " faces, at most 2^30 supported");
  if (std::uint64_t{vertex_count} + 3 * std::uint64_t{faces.size()} >= kNone)
    throw InvalidInput("make_loop_step: too many vertices and edges for 32-bit indices");
  const std::uint32_t V = vertex_count;
  const std::uint32_t F = static_cast<std::uint32_t>(faces.size());

  for (std::uint32_t f = 0; f < F; ++f) {
    const Tri& t = faces[f];
    for (int k = 0; k < 3; ++k)
      if (t[k] >= V)
        throw InvalidInput("make_loop_step: face " + std::to_string(f) + " refers to vertex " +
                           std::to_string(t[k]) + " of " + std::to_string(V));
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0])
      throw InvalidInput("make_loop_step: face " + std::to_string(f) + " repeats a vertex");
  }

  // Edge discovery without hashing: every half-edge is bucketed under its smaller endpoint; scanning
  // the half-edges in face order and searching the (valence-sized) bucket gives each edge the index of
  // its first appearance, which is the documented, deterministic edge order.
  std::vector<std::uint32_t> bucket_start(V + 1, 0);
  for (const Tri& t : faces)
    for (int k = 0; k < 3; ++k) ++bucket_start[std::min(t[k], t[(k + 1) % 3]) + 1];
  for (std::uint32_t v = 0; v < V; ++v) bucket_start[v + 1] += bucket_start[v];
  std::vector<std::uint32_t> bucket_fill(bucket_start.begin(), bucket_start.end() - 1);
  // Scratch arrays that are fully written before being read: no zero fill.
  auto bucket_hi = std::make_unique_for_overwrite<std::uint32_t[]>(3 * std::size_t{F});
  auto bucket_edge = std::make_unique_for_overwrite<std::uint32_t[]>(3 * std::size_t{F});

  std::vector<Edge> edges;
  edges.reserve(3 * std::size_t{F});  // the bound for E; untouched capacity costs no page faults
  auto face_edge = std::make_unique_for_overwrite<std::uint32_t[]>(3 * std::size_t{F});
  for (std::uint32_t f = 0; f < F; ++f) {
    const Tri& t = faces[f];
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3], c = t[(k + 2) % 3];
      const std::uint32_t lo = std::min(a, b), hi = std::max(a, b);
      std::uint32_t e = kNone;
      for (std::uint32_t i = bucket_start[lo]; i < bucket_fill[lo]; ++i)
        if (bucket_hi[i] == hi) {
          e = bucket_edge[i];
          break;
        }
      if (e == kNone) {
        e = static_cast<std::uint32_t>(edges.size());
        edges.push_back({a, b, {c, kNone}, 1});
        bucket_hi[bucket_fill[lo]] = hi;
        bucket_edge[bucket_fill[lo]++] = e;
      } else {
        Edge& edge = edges[e];
        if (edge.face_count == 2)
          throw InvalidInput("make_loop_step: edge (" + std::to_string(lo) + ", " + std::to_string(hi) +
                             ") has more than two faces (non-manifold)");
        edge.opposite[1] = c;
        edge.face_count = 2;
      }
      face_edge[3 * std::size_t{f} + k] = e;
    }
  }
  const std::uint32_t E = static_cast<std::uint32_t>(edges.size());

  // Vertex -> neighbours (in edge order), and boundary neighbours.
  std::vector<std::uint32_t> adj_start(V + 1, 0), boundary_count(V, 0);
  std::vector<std::uint32_t> boundary_nbr(2 * std::size_t{V}, kNone);
  for (const Edge& e : edges) {
    ++adj_start[e.a + 1];
    ++adj_start[e.b + 1];
    if (e.face_count == 1) {
      for (auto [v, w] : {std::pair{e.a, e.b}, std::pair{e.b, e.a}}) {
        if (boundary_count[v] == 2)
          throw InvalidInput("make_loop_step: vertex " + std::to_string(v) +
                             " lies on more than two boundary edges (non-manifold)");
        boundary_nbr[2 * std::size_t{v} + boundary_count[v]++] = w;
      }
    }
  }
  for (std::uint32_t v = 0; v < V; ++v) adj_start[v + 1] += adj_start[v];
  std::vector<std::uint32_t> adj(adj_start[V]);
  {
    std::vector<std::uint32_t> fill(adj_start.begin(), adj_start.end() - 1);
    for (const Edge& e : edges) {
      adj[fill[e.a]++] = e.b;
      adj[fill[e.b]++] = e.a;
    }
  }

  LoopStep step;
  step.old_vertex_count = V;
  // Stencil sizes first (interior vertex 1 + n, boundary vertex 3, isolated vertex 1; interior edge 4,
  // boundary edge 2), so that the stencils are written straight into exactly sized arrays.
  step.offsets.resize(std::size_t{V} + E + 1);
  step.offsets[0] = 0;
  for (std::uint32_t v = 0; v < V; ++v) {
    const std::uint32_t n = adj_start[v + 1] - adj_start[v];
    if (boundary_count[v] != 0 && boundary_count[v] != 2)
      // Cannot happen once every edge has at most two faces (each face adds two edge ends at v, so
      // v ends an even number of boundary edges); kept as a guard.
      throw InvalidInput("make_loop_step: vertex " + std::to_string(v) + " ends " +
                         std::to_string(boundary_count[v]) + " boundary edges (non-manifold)");
    step.offsets[v + 1] = step.offsets[v] + (n == 0 ? 1 : boundary_count[v] == 2 ? 3 : 1 + n);
  }
  for (std::uint32_t e = 0; e < E; ++e)
    step.offsets[V + e + 1] = step.offsets[V + e] + (edges[e].face_count == 1 ? 2 : 4);
  step.indices.resize(step.offsets.back());
  step.weights.resize(step.offsets.back());

  std::uint32_t* index = step.indices.data();
  float* weight = step.weights.data();
  auto put = [&index, &weight](std::uint32_t i, double w) {
    *index++ = i;
    *weight++ = static_cast<float>(w);
  };
  for (std::uint32_t v = 0; v < V; ++v) {
    const std::uint32_t n = adj_start[v + 1] - adj_start[v];
    if (n == 0) {
      put(v, 1.0);
    } else if (boundary_count[v] == 2) {
      put(v, 0.75);
      put(boundary_nbr[2 * std::size_t{v}], 0.125);
      put(boundary_nbr[2 * std::size_t{v} + 1], 0.125);
    } else {
      const double beta = loop_beta(n);
      put(v, 1.0 - n * beta);
      for (std::uint32_t i = adj_start[v]; i < adj_start[v + 1]; ++i) put(adj[i], beta);
    }
  }
  for (const Edge& e : edges) {
    if (e.face_count == 1) {
      put(e.a, 0.5);
      put(e.b, 0.5);
    } else {
      put(e.a, 0.375);
      put(e.b, 0.375);
      put(e.opposite[0], 0.125);
      put(e.opposite[1], 0.125);
    }
  }
  assert(index == step.indices.data() + step.indices.size());

  step.faces.resize(4 * std::size_t{F});
  for (std::uint32_t f = 0; f < F; ++f) {
    const Tri& t = faces[f];
    const std::uint32_t m0 = V + face_edge[3 * std::size_t{f}];
    const std::uint32_t m1 = V + face_edge[3 * std::size_t{f} + 1];
    const std::uint32_t m2 = V + face_edge[3 * std::size_t{f} + 2];
    Tri* c = &step.faces[4 * std::size_t{f}];
    c[0] = {t[0], m0, m2};
    c[1] = {m0, t[1], m1};
    c[2] = {m2, m1, t[2]};
    c[3] = {m0, m1, m2};
  }
  return step;
}

std::vector<Vec3f> LoopStep::apply(std::span<const Vec3f> old_positions) const {
  if (old_positions.size() != old_vertex_count)
    throw InvalidInput("LoopStep::apply: " + std::to_string(old_positions.size()) +
                       " positions for a step of " + std::to_string(old_vertex_count) + " vertices");
  const std::uint32_t n = new_vertex_count();
  std::vector<Vec3f> out(n);
  // Accumulate in double: the stencils are short and this keeps the result independent of the
  // float rounding order; the loop is serial because it runs at memory speed.
  for (std::uint32_t i = 0; i < n; ++i) {
    double x = 0, y = 0, z = 0;
    for (std::uint32_t k = offsets[i]; k < offsets[i + 1]; ++k) {
      const Vec3f& p = old_positions[indices[k]];
      const double w = weights[k];
      x += w * p.x;
      y += w * p.y;
      z += w * p.z;
    }
    out[i] = {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)};
  }
  return out;
}

std::vector<LoopStep> make_loop_steps(std::span<const Tri> faces, std::uint32_t vertex_count, int levels) {
  if (levels < 0) throw InvalidInput("make_loop_steps: negative level count " + std::to_string(levels));
  std::vector<LoopStep> steps;
  steps.reserve(levels);  // no reallocation: `current` may point into steps.back()
  for (int l = 0; l < levels; ++l) {
    const std::span<const Tri> current = l == 0 ? faces : std::span<const Tri>(steps.back().faces);
    const std::uint32_t count = l == 0 ? vertex_count : steps.back().new_vertex_count();
    steps.push_back(make_loop_step(current, count));
  }
  return steps;
}

Mesh loop_subdivide(const Mesh& mesh, int levels) {
  if (levels < 0) throw InvalidInput("loop_subdivide: negative level count " + std::to_string(levels));
  if (mesh.vertices.size() >= kNone) throw InvalidInput("loop_subdivide: too many vertices");
  Mesh out = mesh;
  for (int l = 0; l < levels; ++l) {
    LoopStep step = make_loop_step(out.faces, static_cast<std::uint32_t>(out.vertices.size()));
    out.vertices = step.apply(out.vertices);
    out.faces = std::move(step.faces);
  }
  return out;
}

std::uint32_t ancestor_face(std::span<const LoopStep> steps, std::uint32_t domain_face) {
  if (steps.empty()) throw InvalidInput("ancestor_face: no subdivision steps");
  if (domain_face >= steps.back().faces.size())
    throw InvalidInput("ancestor_face: face " + std::to_string(domain_face) + " of " +
                       std::to_string(steps.back().faces.size()));
  return ancestor_face(domain_face, static_cast<int>(steps.size()));
}

}  // namespace skinbank
