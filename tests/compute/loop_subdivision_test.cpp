#include "compute/loop_subdivision.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>

#include "core/errors.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

// The default template, read with the project's own OBJ reader.
Mesh read_template() { return stream::read_mesh(testing::data_path("canonical_face_model.obj")); }

Mesh icosahedron() {
  const float p = (1.f + std::sqrt(5.f)) / 2.f;
  Mesh m;
  m.vertices = {{-1, p, 0},  {1, p, 0},  {-1, -p, 0}, {1, -p, 0}, {0, -1, p},  {0, 1, p},
                {0, -1, -p}, {0, 1, -p}, {p, 0, -1},  {p, 0, 1},  {-p, 0, -1}, {-p, 0, 1}};
  m.faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  return m;
}

// n x n squares in the plane z = 0, each split along the same diagonal: every interior vertex has
// valence 6 (an affine image of the regular triangular lattice).
Mesh grid(int n, float h = 1.f) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.vertices.push_back({i * h, j * h, 0.f});
  auto id = [n](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

using EdgeKey = std::pair<std::uint32_t, std::uint32_t>;

std::map<EdgeKey, int> edge_face_counts(const std::vector<Tri>& faces) {
  std::map<EdgeKey, int> count;
  for (const Tri& t : faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  return count;
}

long euler_characteristic(const Mesh& m) {
  return static_cast<long>(m.vertices.size()) - static_cast<long>(edge_face_counts(m.faces).size()) +
         static_cast<long>(m.faces.size());
}

// Boundary loops as vertex cycles; each boundary vertex must have exactly two boundary neighbours.
std::vector<std::vector<std::uint32_t>> boundary_loops(const Mesh& m) {
  std::map<std::uint32_t, std::vector<std::uint32_t>> nbr;
  for (const auto& [e, c] : edge_face_counts(m.faces))
    if (c == 1) {
      nbr[e.first].push_back(e.second);
      nbr[e.second].push_back(e.first);
    }
  std::vector<std::vector<std::uint32_t>> loops;
  std::set<std::uint32_t> seen;
  for (const auto& [start, ns] : nbr) {
    EXPECT_EQ(ns.size(), 2u) << "boundary vertex " << start;
    if (seen.count(start)) continue;
    std::vector<std::uint32_t> loop;
    std::uint32_t prev = start, cur = start;
    do {
      loop.push_back(cur);
      seen.insert(cur);
      const auto& cn = nbr[cur];
      const std::uint32_t next = cn[0] != prev || loop.size() == 1 ? cn[0] : cn[1];
      prev = cur;
      cur = next;
    } while (cur != start && loop.size() <= nbr.size());
    loops.push_back(loop);
  }
  return loops;
}

TEST(LoopSubdivision, ClosedMeshCountsAndEulerCharacteristic) {
  Mesh m = icosahedron();
  for (int level = 0; level < 4; ++level) {
    const std::size_t V = m.vertices.size(), F = m.faces.size(), E = edge_face_counts(m.faces).size();
    const LoopStep step = make_loop_step(m.faces, static_cast<std::uint32_t>(V));
    Mesh next{step.apply(m.vertices), step.faces};
    EXPECT_EQ(next.vertices.size(), V + E);
    EXPECT_EQ(next.faces.size(), 4 * F);
    EXPECT_EQ(euler_characteristic(next), 2);
    for (const auto& [e, c] : edge_face_counts(next.faces)) ASSERT_EQ(c, 2);
    m = std::move(next);
  }
  EXPECT_EQ(m.vertices.size(), 2562u);  // 10 * 4^4 + 2
}

TEST(LoopSubdivision, TemplateCountsEulerAndSingleBoundaryLoop) {
  const Mesh t = read_template();
  ASSERT_EQ(t.vertices.size(), 468u);
  ASSERT_EQ(t.faces.size(), 898u);
  const long chi = euler_characteristic(t);
  auto loops = boundary_loops(t);
  ASSERT_EQ(loops.size(), 1u);
  const std::size_t boundary_edges = loops[0].size();

  Mesh m = t;
  for (int level = 1; level <= 2; ++level) {
    const std::size_t E = edge_face_counts(m.faces).size();
    const LoopStep step = make_loop_step(m.faces, static_cast<std::uint32_t>(m.vertices.size()));
    EXPECT_EQ(step.new_vertex_count(), m.vertices.size() + E);
    Mesh next{step.apply(m.vertices), step.faces};
    EXPECT_EQ(next.faces.size(), 4 * m.faces.size());
    EXPECT_EQ(euler_characteristic(next), chi);
    loops = boundary_loops(next);
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_EQ(loops[0].size(), boundary_edges << level);
    m = std::move(next);
  }
  EXPECT_EQ(m.faces.size(), 898u * 16);  // the domain of the pipeline: base (3,592) twice more is 57,472
  const Mesh direct = loop_subdivide(t, 2);
  EXPECT_EQ(direct.faces, m.faces);
  EXPECT_EQ(direct.vertices, m.vertices);
}

TEST(LoopSubdivision, StencilWeightsSumToOneAndArePositive) {
  const Mesh t = read_template();
  const LoopStep step = make_loop_step(t.faces, 468);
  ASSERT_EQ(step.offsets.size(), step.new_vertex_count() + 1u);
  ASSERT_EQ(step.indices.size(), step.weights.size());
  for (std::uint32_t i = 0; i < step.new_vertex_count(); ++i) {
    double sum = 0;
    for (std::uint32_t k = step.offsets[i]; k < step.offsets[i + 1]; ++k) {
      EXPECT_GT(step.weights[k], 0.f);
      EXPECT_LT(step.indices[k], 468u);
      sum += step.weights[k];
    }
    EXPECT_NEAR(sum, 1.0, 1e-6) << "stencil " << i;
  }
}

TEST(LoopSubdivision, StencilsFollowLoopRules) {
  // Valence-3 interior vertex: beta = 3/16 (Loop's formula at n = 3), self weight 1 - 9/16.
  const Mesh tet{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}};
  const LoopStep s = make_loop_step(tet.faces, 4);
  ASSERT_EQ(s.offsets[1] - s.offsets[0], 4u);
  EXPECT_FLOAT_EQ(s.weights[s.offsets[0]], 7.f / 16.f);
  for (std::uint32_t k = s.offsets[0] + 1; k < s.offsets[1]; ++k) EXPECT_FLOAT_EQ(s.weights[k], 3.f / 16.f);
  // Edges in first-appearance order: face 0 = (0, 2, 1) gives edges (0,2), (2,1), (1,0) first.
  const std::uint32_t e0 = s.offsets[4];
  EXPECT_EQ(s.indices[e0], 0u);
  EXPECT_EQ(s.indices[e0 + 1], 2u);
  EXPECT_FLOAT_EQ(s.weights[e0], 0.375f);
  EXPECT_FLOAT_EQ(s.weights[e0 + 2], 0.125f);
  EXPECT_EQ(s.indices[s.offsets[5]], 2u);
  EXPECT_EQ(s.indices[s.offsets[5] + 1], 1u);

  // Single triangle: all boundary. Vertex 3/4 + 1/8 + 1/8, edge points midpoints.
  const Tri one[] = {{0, 1, 2}};
  const LoopStep b = make_loop_step(one, 3);
  EXPECT_EQ(b.new_vertex_count(), 6u);
  const std::vector<Vec3f> p = b.apply(std::vector<Vec3f>{{0, 0, 0}, {8, 0, 0}, {0, 8, 0}});
  EXPECT_EQ(p[0], (Vec3f{1, 1, 0}));
  EXPECT_EQ(p[1], (Vec3f{6, 1, 0}));
  EXPECT_EQ(p[3], (Vec3f{4, 0, 0}));  // edge (0,1)
  EXPECT_EQ(p[4], (Vec3f{4, 4, 0}));  // edge (1,2)
  EXPECT_EQ(p[5], (Vec3f{0, 4, 0}));  // edge (2,0)
  EXPECT_EQ(b.faces[0], (Tri{0, 3, 5}));
  EXPECT_EQ(b.faces[1], (Tri{3, 1, 4}));
  EXPECT_EQ(b.faces[2], (Tri{5, 4, 2}));
  EXPECT_EQ(b.faces[3], (Tri{3, 4, 5}));
}

TEST(LoopSubdivision, ChildrenKeepOrientation) {
  // Each directed parent edge a->b becomes a->m and m->b in the children, and the subdivided template
  // stays consistently oriented (each interior edge is used once in each direction).
  const Mesh t = read_template();
  const LoopStep s = make_loop_step(t.faces, 468);
  std::set<EdgeKey> directed;
  for (const Tri& c : s.faces)
    for (int k = 0; k < 3; ++k)
      EXPECT_TRUE(directed.insert({c[k], c[(k + 1) % 3]}).second) << "duplicate half-edge";
  for (std::size_t f = 0; f < t.faces.size(); ++f) {
    const Tri& p = t.faces[f];
    const Tri& middle = s.faces[4 * f + 3];
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t m = middle[k];  // the point of parent edge k
      EXPECT_TRUE(directed.count({p[k], m})) << "face " << f << " edge " << k;
      EXPECT_TRUE(directed.count({m, p[(k + 1) % 3]})) << "face " << f << " edge " << k;
    }
  }
}

TEST(LoopSubdivision, PlanarMeshStaysPlanar) {
  // A grid with jittered vertices in a tilted plane.
  Mesh m = grid(10);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> jitter(-0.3f, 0.3f);
  const Vec3f n = normalized(Vec3f{1, 2, 3});
  const Vec3f u = normalized(cross(n, Vec3f{0, 0, 1})), v = cross(n, u);
  for (Vec3f& p : m.vertices) {
    const float a = p.x + jitter(rng), b = p.y + jitter(rng);
    p = u * a + v * b + n * 5.f;
  }
  const Mesh d = loop_subdivide(m, 3);
  float worst = 0;
  for (const Vec3f& p : d.vertices) worst = std::max(worst, std::abs(dot(p, n) - 5.f));
  EXPECT_LT(worst, 1e-5f);
}

TEST(LoopSubdivision, AffineInvariance) {
  const Mesh t = read_template();
  const float a[3][3] = {{0.8f, -0.3f, 0.1f}, {0.2f, 1.5f, -0.4f}, {0.05f, 0.3f, 0.9f}};
  const Vec3f shift{10.f, -4.f, 2.5f};
  auto map = [&](const Vec3f& p) {
    return Vec3f{a[0][0] * p.x + a[0][1] * p.y + a[0][2] * p.z, a[1][0] * p.x + a[1][1] * p.y + a[1][2] * p.z,
                 a[2][0] * p.x + a[2][1] * p.y + a[2][2] * p.z} +
           shift;
  };
  Mesh mapped = t;
  for (Vec3f& p : mapped.vertices) p = map(p);
  const Mesh d1 = loop_subdivide(mapped, 2), d2 = loop_subdivide(t, 2);
  ASSERT_EQ(d1.vertices.size(), d2.vertices.size());
  float worst = 0;
  for (std::size_t i = 0; i < d1.vertices.size(); ++i)
    worst = std::max(worst, norm(d1.vertices[i] - map(d2.vertices[i])));
  EXPECT_LT(worst, 1e-5f * 20.f);  // float precision at coordinates of ~20
}

TEST(LoopSubdivision, RegularGridInteriorReproducesLinearFunctionsExactly) {
  // On the regular lattice the vertex rule leaves a vertex at the mean of its ring (its own position)
  // and the edge rule gives the midpoint, so two steps give exactly the 4x finer lattice away from the
  // corners; a linear height z = f(x, y) is therefore reproduced exactly at those vertices.
  // A quadratic height is not (the vertex rule averages it), which shows the check can fail.
  const int n = 8;
  auto linear = [](float x, float y) { return 0.5f * x - 0.25f * y + 2.f; };
  auto quadratic = [](float x, float y) { return x * x + y; };
  Mesh lin = grid(n), quad = grid(n);
  for (Vec3f& p : lin.vertices) p.z = linear(p.x, p.y);
  for (Vec3f& p : quad.vertices) p.z = quadratic(p.x, p.y);
  const Mesh dl = loop_subdivide(lin, 2), dq = loop_subdivide(quad, 2);
  int interior = 0, quadratic_off = 0;
  for (std::size_t i = 0; i < dl.vertices.size(); ++i) {
    const Vec3f& p = dl.vertices[i];
    if (p.x < 2 || p.x > n - 2 || p.y < 2 || p.y > n - 2) continue;
    ++interior;
    // On the finer lattice: coordinates are multiples of 1/4 (exact in float).
    EXPECT_EQ(p.x * 4, std::round(p.x * 4)) << i;
    EXPECT_EQ(p.y * 4, std::round(p.y * 4)) << i;
    EXPECT_NEAR(p.z, linear(p.x, p.y), 1e-5f) << i;
    const Vec3f& q = dq.vertices[i];
    if (std::abs(q.z - quadratic(q.x, q.y)) > 1e-3f) ++quadratic_off;
  }
  EXPECT_EQ(interior, 17 * 17);  // the 4x finer lattice on [2, 6]^2
  EXPECT_GT(quadratic_off, interior / 2);
}

TEST(LoopSubdivision, AncestorFaceContainsDescendant) {
  const Mesh t = read_template();
  const std::vector<LoopStep> steps = make_loop_steps(t.faces, 468, 2);
  ASSERT_EQ(steps.size(), 2u);
  ASSERT_EQ(steps[1].old_vertex_count, steps[0].new_vertex_count());
  // A vertex of a level-(l+1) face is a corner of its parent or the point of one of the parent's
  // edges (whose stencil starts with the edge's two endpoints).
  auto derived_from = [](const LoopStep& s, std::uint32_t child_vertex, const Tri& parent) {
    auto in = [&](std::uint32_t v) { return v == parent[0] || v == parent[1] || v == parent[2]; };
    if (child_vertex < s.old_vertex_count) return in(child_vertex);
    const std::uint32_t k = s.offsets[child_vertex];
    return in(s.indices[k]) && in(s.indices[k + 1]);
  };
  const std::vector<Tri>& level1 = steps[0].faces;
  const std::vector<Tri>& level2 = steps[1].faces;
  for (std::uint32_t f = 0; f < level2.size(); ++f) {
    const std::uint32_t p = ancestor_face(f, 1), g = ancestor_face(steps, f);
    ASSERT_EQ(g, ancestor_face(p, 1));
    for (std::uint32_t v : level2[f]) ASSERT_TRUE(derived_from(steps[1], v, level1[p])) << f;
    for (std::uint32_t v : level1[p]) ASSERT_TRUE(derived_from(steps[0], v, t.faces[g])) << p;
    if (f % 4 != 3) {
      EXPECT_EQ(level2[f][f % 4], level1[p][f % 4]);  // corner child k keeps parent corner k at position k
    }
  }
  static_assert(ancestor_face(57471, 2) == 3591 && ancestor_face(57471, 4) == 224);
  EXPECT_THROW(ancestor_face(steps, static_cast<std::uint32_t>(level2.size())), InvalidInput);
  EXPECT_THROW(ancestor_face(std::span<const LoopStep>{}, 0), InvalidInput);
}

TEST(LoopSubdivision, Deterministic) {
  const Mesh t = read_template();
  const LoopStep a = make_loop_step(t.faces, 468), b = make_loop_step(t.faces, 468);
  EXPECT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.indices, b.indices);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_EQ(a.faces, b.faces);
}

TEST(LoopSubdivision, RejectsBadInput) {
  const Tri fan[] = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};  // edge (0,1) in three faces
  EXPECT_THROW(make_loop_step(fan, 5), InvalidInput);
  const Tri out_of_range[] = {{0, 1, 3}};
  EXPECT_THROW(make_loop_step(out_of_range, 3), InvalidInput);
  const Tri repeated[] = {{0, 1, 1}};
  EXPECT_THROW(make_loop_step(repeated, 3), InvalidInput);
  const Tri bowtie[] = {{0, 1, 2}, {0, 3, 4}};  // two triangles touching at vertex 0
  EXPECT_THROW(make_loop_step(bowtie, 5), InvalidInput);
  const Tri one[] = {{0, 1, 2}};
  const LoopStep s = make_loop_step(one, 3);
  EXPECT_THROW(s.apply(std::vector<Vec3f>(4)), InvalidInput);
  EXPECT_THROW(loop_subdivide(Mesh{}, -1), InvalidInput);
  try {
    make_loop_step(fan, 5);
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("(0, 1)"), std::string::npos) << e.what();
  }
}

TEST(LoopSubdivision, IsolatedVertexKeepsPosition) {
  const Tri one[] = {{0, 1, 2}};
  const LoopStep s = make_loop_step(one, 4);
  const std::vector<Vec3f> p = s.apply(std::vector<Vec3f>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {7, 8, 9}});
  EXPECT_EQ(p[3], (Vec3f{7, 8, 9}));
  EXPECT_EQ(s.new_vertex_count(), 7u);
}

}  // namespace
}  // namespace skinbank
