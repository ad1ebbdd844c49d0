#include "benchmarks/dense_scan.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <map>
#include <utility>

#include "benchmarks/relief_noise.h"

namespace skinbank::bench {
namespace {

struct Output {
  std::vector<Vec3f> vertices;
  std::vector<Tri> faces;
};

Output generate(const DenseScanGenerator& g) {
  Output out;
  g.generate_vertices(
      [&](std::span<const Vec3f> c) { out.vertices.insert(out.vertices.end(), c.begin(), c.end()); });
  g.generate_triangles(
      [&](std::span<const Tri> c) { out.faces.insert(out.faces.end(), c.begin(), c.end()); });
  return out;
}

Output generate(const Mesh& mesh, const DenseOptions& options) {
  return generate(DenseScanGenerator(mesh, options));
}

Mesh unit_square() { return {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 2, 3}}}; }

Mesh octahedron() {
  return {{{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}},
          {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}}};
}

// An open, curved height field: k x k quads, each split in two, z = 0.3 sin(x) cos(y).
Mesh bumpy_grid(int k) {
  Mesh m;
  for (int j = 0; j <= k; ++j)
    for (int i = 0; i <= k; ++i)
      m.vertices.push_back({float(i), float(j), float(0.3 * std::sin(i) * std::cos(j))});
  auto id = [&](int i, int j) { return std::uint32_t(j * (k + 1) + i); };
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < k; ++i) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

// Uses of every undirected edge and of every directed edge.
std::pair<std::map<std::pair<std::uint32_t, std::uint32_t>, int>,
          std::map<std::pair<std::uint32_t, std::uint32_t>, int>>
edge_counts(const std::vector<Tri>& faces) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> undirected, directed;
  for (const Tri& t : faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      ++directed[{a, b}];
      ++undirected[{std::min(a, b), std::max(a, b)}];
    }
  return {undirected, directed};
}

TEST(DenseScan, CountsFollowTheGridFormula) {
  for (int levels = 0; levels <= 4; ++levels) {
    DenseOptions o;
    o.levels = levels;
    o.chunk = 7;  // many partial chunks
    const DenseScanGenerator g(unit_square(), o);
    const std::uint64_t n = 1u << levels;
    EXPECT_EQ(g.input_edge_count(), 5u);
    EXPECT_EQ(g.vertex_count(), 4 + 5 * (n - 1) + 2 * ((n - 1) * (n - 2) / 2)) << levels;
    EXPECT_EQ(g.triangle_count(), 2u << (2 * levels)) << levels;
    const Output out = generate(g);
    EXPECT_EQ(out.vertices.size(), g.vertex_count());
    EXPECT_EQ(out.faces.size(), g.triangle_count());
    // A disc keeps Euler characteristic 1; every vertex is used.
    const auto [undirected, directed] = edge_counts(out.faces);
    EXPECT_EQ(
        std::int64_t(out.vertices.size()) - std::int64_t(undirected.size()) + std::int64_t(out.faces.size()),
        1);
    std::vector<char> used(out.vertices.size(), 0);
    for (const Tri& t : out.faces)
      for (std::uint32_t v : t) used[v] = 1;
    EXPECT_EQ(std::count(used.begin(), used.end(), 1), std::ptrdiff_t(out.vertices.size()));
  }
}

TEST(DenseScan, LevelZeroWithoutReliefReproducesTheInput) {
  const Mesh m = bumpy_grid(3);
  DenseOptions o;
  o.levels = 0;
  o.amplitude = 0;
  const Output out = generate(m, o);
  EXPECT_EQ(out.vertices, m.vertices);
  EXPECT_EQ(out.faces, m.faces);
}

TEST(DenseScan, OutputIsIdenticalForAnyChunkSizeAndThreadCount) {
  DenseOptions o;
  o.levels = 3;
  const Output reference = generate(octahedron(), o);
  o.chunk = 5;
  const Output small_chunks = generate(octahedron(), o);
  Output one_thread;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one_thread = generate(octahedron(), o);
  }
  EXPECT_EQ(small_chunks.vertices, reference.vertices);
  EXPECT_EQ(small_chunks.faces, reference.faces);
  EXPECT_EQ(one_thread.vertices, reference.vertices);
  EXPECT_EQ(one_thread.faces, reference.faces);
  o.seed += 1;
  EXPECT_NE(generate(octahedron(), o).vertices, reference.vertices);
}

TEST(DenseScan, WithoutReliefEveryPointLiesInItsParentTriangle) {
  const Mesh m = bumpy_grid(4);
  DenseOptions o;
  o.levels = 3;
  o.amplitude = 0;
  const Output out = generate(m, o);
  ASSERT_EQ(out.faces.size(), m.faces.size() << 6);
  for (std::size_t t = 0; t < out.faces.size(); ++t) {
    const Tri& parent = m.faces[t >> 6];
    const Vec3d a(m.vertices[parent[0]]), b(m.vertices[parent[1]]), c(m.vertices[parent[2]]);
    const Vec3d nrm = cross(b - a, c - a);
    const double area2 = squared_norm(nrm);
    for (std::uint32_t v : out.faces[t]) {
      const Vec3d p(out.vertices[v]);
      ASSERT_NEAR(dot(p - a, nrm) / std::sqrt(area2), 0.0, 1e-6) << "triangle " << t;
      // Barycentric coordinates in [0, 1].
      const double wb = dot(cross(p - a, c - a), nrm) / area2, wc = dot(cross(b - a, p - a), nrm) / area2;
      ASSERT_GE(wb, -1e-6);
      ASSERT_GE(wc, -1e-6);
      ASSERT_LE(wb + wc, 1 + 1e-6);
    }
  }
}

TEST(DenseScan, ClosedInputGivesClosedConsistentlyOrientedOutput) {
  DenseOptions o;
  o.levels = 3;
  const Output out = generate(octahedron(), o);
  const auto [undirected, directed] = edge_counts(out.faces);
  for (const auto& [e, uses] : undirected) ASSERT_EQ(uses, 2) << e.first << "-" << e.second;
  for (const auto& [e, uses] : directed) ASSERT_EQ(uses, 1) << e.first << "->" << e.second;
  EXPECT_EQ(
      std::int64_t(out.vertices.size()) - std::int64_t(undirected.size()) + std::int64_t(out.faces.size()),
      2);
}

TEST(DenseScan, OpenInputKeepsItsBoundarySubdivided) {
  const Mesh m = bumpy_grid(3);
  DenseOptions o;
  o.levels = 2;
  const Output out = generate(m, o);
  const auto [in_edges, in_directed] = edge_counts(m.faces);
  const auto [undirected, directed] = edge_counts(out.faces);
  const auto boundary = [](const auto& counts) {
    return std::count_if(counts.begin(), counts.end(), [](const auto& e) { return e.second == 1; });
  };
  EXPECT_EQ(boundary(undirected), 4 * boundary(in_edges));
  for (const auto& [e, uses] : undirected) ASSERT_LE(uses, 2);
  for (const auto& [e, uses] : directed) ASSERT_EQ(uses, 1);
}

TEST(DenseScan, ReliefMovesPointsAlongTheNormalWithinTheAmplitude) {
  DenseOptions o;
  o.levels = 4;
  o.amplitude = 0.1;
  o.feature = 0.1;
  const DenseScanGenerator g(unit_square(), o);
  const Output relief = generate(g);
  o.amplitude = 0;
  const Output flat = generate(unit_square(), o);
  ASSERT_EQ(relief.vertices.size(), flat.vertices.size());
  const double bound = 0.1 * g.mean_edge_length();
  double largest = 0;
  for (std::size_t v = 0; v < flat.vertices.size(); ++v) {
    EXPECT_EQ(relief.vertices[v].x, flat.vertices[v].x);  // the normal is +z everywhere
    EXPECT_EQ(relief.vertices[v].y, flat.vertices[v].y);
    EXPECT_LE(std::abs(relief.vertices[v].z), bound * (1 + 1e-6));
    largest = std::max(largest, double(std::abs(relief.vertices[v].z)));
  }
  EXPECT_GT(largest, 0.3 * bound);  // the relief is really there
}

TEST(DenseScan, RejectsInvalidInput) {
  DenseOptions o;
  Mesh bad = unit_square();
  bad.faces[1][2] = 4;
  EXPECT_THROW(DenseScanGenerator(bad, o), InvalidInput);
  o.levels = 13;
  EXPECT_THROW(DenseScanGenerator(unit_square(), o), InvalidInput);
  o.levels = 1;
  o.amplitude = -1;
  EXPECT_THROW(DenseScanGenerator(unit_square(), o), InvalidInput);
  o.amplitude = 0.05;
  o.feature = 0;
  EXPECT_THROW(DenseScanGenerator(unit_square(), o), InvalidInput);
}

TEST(ReliefNoise, IsDeterministicBoundedAndSmooth) {
  const ReliefNoise a(3, 1.0), b(3, 1.0), other(4, 1.0);
  double sum = 0, sum2 = 0;
  int differs = 0;
  constexpr int kSamples = 20000;
  for (int i = 0; i < kSamples; ++i) {
    const Vec3d p{0.173 * i, 5 * std::sin(0.01 * i), 0.091 * i};
    const double x = a(p);
    ASSERT_EQ(x, b(p));
    ASSERT_LE(std::abs(x), 1.0);
    ASSERT_NEAR(a(p + Vec3d{1e-4, 0, 0}), x, 1e-2);  // continuous at scales far below the feature size
    differs += other(p) != x;
    sum += x;
    sum2 += x * x;
  }
  EXPECT_GT(differs, kSamples * 9 / 10);
  EXPECT_NEAR(sum / kSamples, 0.0, 0.05);
  EXPECT_GT(std::sqrt(sum2 / kSamples), 0.15);
  EXPECT_LT(std::sqrt(sum2 / kSamples), 0.4);
}

}  // namespace
}  // namespace skinbank::bench
