#include "compute/vertex_clustering.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <utility>

#include "core/errors.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

const Mesh& igea() {
  static const Mesh mesh = stream::read_mesh(testing::data_path("igea.ply"));
  return mesh;
}

Box3f bounds_of(const Mesh& m) {
  Box3f b;
  for (const Vec3f& p : m.vertices) b.add(p);
  return b;
}

//! Clusters m feeding vertex and triangle chunks of the given sizes.
Mesh cluster_in_chunks(const Mesh& m, std::uint64_t target, std::size_t vertex_chunk,
                       std::size_t triangle_chunk, float* cell_size = nullptr) {
  VertexClustering c(bounds_of(m), m.vertices.size(), m.faces.size(),
                     ClusteringOptions{.target_triangles = target});
  std::span<const Vec3f> v(m.vertices);
  for (std::size_t i = 0; i < v.size(); i += vertex_chunk)
    c.add_vertices(v.subspan(i, std::min(vertex_chunk, v.size() - i)));
  std::span<const Tri> f(m.faces);
  for (std::size_t i = 0; i < f.size(); i += triangle_chunk)
    c.add_triangles(f.subspan(i, std::min(triangle_chunk, f.size() - i)));
  if (cell_size) *cell_size = c.cell_size();
  return c.extract();
}

//! Distance from p to the nearest of points (brute force; the callers sample p).
float nearest_distance(const Vec3f& p, const std::vector<Vec3f>& points) {
  float best = INFINITY;
  for (const Vec3f& q : points) best = std::min(best, squared_norm(q - p));
  return std::sqrt(best);
}

TEST(VertexClustering, IgeaReachesTargetWithinFortyPercent) {
  float cell = 0;
  Mesh proxy = cluster_in_chunks(igea(), 50'000, 1 << 16, 1 << 16, &cell);
  ASSERT_EQ(igea().faces.size(), 268'686u);
  EXPECT_GT(proxy.faces.size(), 30'000u);
  EXPECT_LT(proxy.faces.size(), 70'000u);
  EXPECT_GT(cell, 0.f);
}

TEST(VertexClustering, IgeaProxyAndScanAreWithinCellDiagonals) {
  float cell = 0;
  Mesh proxy = cluster_in_chunks(igea(), 50'000, 1 << 16, 1 << 16, &cell);
  const float diagonal = cell * std::sqrt(3.f);
  ASSERT_GT(diagonal, 0.f);
  std::size_t far = 0;
  for (std::size_t i = 0; i < proxy.vertices.size(); i += 37)
    if (nearest_distance(proxy.vertices[i], igea().vertices) > diagonal) ++far;
  EXPECT_EQ(far, 0u);
  far = 0;
  for (std::size_t i = 0; i < igea().vertices.size(); i += 101)
    if (nearest_distance(igea().vertices[i], proxy.vertices) > 2 * diagonal) ++far;
  EXPECT_EQ(far, 0u);
}

TEST(VertexClustering, IgeaProxyHasNoDegenerateOrDuplicateTriangles) {
  Mesh proxy = cluster_in_chunks(igea(), 50'000, 1 << 16, 1 << 16);
  std::set<std::array<std::uint32_t, 3>> seen;
  for (const Tri& t : proxy.faces) {
    ASSERT_LT(std::max({t[0], t[1], t[2]}), proxy.vertices.size());
    EXPECT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    Tri s = t;
    std::sort(s.begin(), s.end());
    EXPECT_TRUE(seen.insert(s).second) << "duplicate " << s[0] << " " << s[1] << " " << s[2];
  }
  // Every proxy vertex is used.
  std::vector<bool> used(proxy.vertices.size(), false);
  for (const Tri& t : proxy.faces)
    for (auto v : t) used[v] = true;
  EXPECT_EQ(std::count(used.begin(), used.end(), false), 0);
}

TEST(VertexClustering, AFineGridWhoseBlocksTouchManyCellsStaysNearTheScan) {
  // About one igea vertex per cell: a block of 16,384 triangles touches more cells than the per-thread
  // block tables start with, so they grow while the block is summed.
  float cell = 0;
  Mesh proxy = cluster_in_chunks(igea(), 250'000, 1 << 16, 5'000, &cell);
  EXPECT_GT(proxy.faces.size(), 150'000u);
  EXPECT_LT(proxy.faces.size(), 350'000u);
  Mesh again = simplify_by_clustering(igea(), {.target_triangles = 250'000});
  EXPECT_TRUE(proxy.vertices == again.vertices);
  EXPECT_TRUE(proxy.faces == again.faces);
  // Cells of about one vertex: each proxy vertex minimizes the planes of the triangles around it,
  // which meet at (or next to) the scan vertex, well inside its cell.
  const float diagonal = cell * std::sqrt(3.f);
  std::size_t far = 0, checked = 0;
  for (std::size_t i = 0; i < proxy.vertices.size(); i += 53, ++checked)
    if (nearest_distance(proxy.vertices[i], igea().vertices) > diagonal) ++far;
  EXPECT_EQ(far, 0u) << "of " << checked;
  std::set<std::array<std::uint32_t, 3>> seen;
  for (const Tri& t : proxy.faces) {
    ASSERT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    Tri s = t;
    std::sort(s.begin(), s.end());
    ASSERT_TRUE(seen.insert(s).second);
  }
}

TEST(VertexClustering, ChunkSizesDoNotChangeTheOutput) {
  Mesh a = cluster_in_chunks(igea(), 20'000, 1 << 20, 1 << 20);
  Mesh b = cluster_in_chunks(igea(), 20'000, 777, 1'001);
  Mesh c = simplify_by_clustering(igea(), {.target_triangles = 20'000});
  ASSERT_GT(a.faces.size(), 0u);
  EXPECT_TRUE(a.vertices == b.vertices);
  EXPECT_TRUE(a.faces == b.faces);
  EXPECT_TRUE(a.vertices == c.vertices);
  EXPECT_TRUE(a.faces == c.faces);
}

TEST(VertexClustering, StreamingFromMeshReaderMatchesInMemory) {
  // The intended use: a counting pass for bounds and triangles, then one streaming pass each.
  auto reader = stream::MeshReader::open(testing::data_path("igea.ply"));
  std::vector<Vec3f> vertices(5000);
  std::vector<Tri> triangles;
  Box3f bounds;
  while (std::size_t n = reader->read_vertices(vertices))
    for (std::size_t i = 0; i < n; ++i) bounds.add(vertices[i]);
  std::uint64_t triangle_count = 0;
  while (reader->read_triangles(triangles, 4096) > 0) triangle_count += std::exchange(triangles, {}).size();
  reader->rewind_vertices();
  reader->rewind_triangles();
  VertexClustering c(bounds, reader->info().vertex_count, triangle_count, {.target_triangles = 20'000});
  while (std::size_t n = reader->read_vertices(vertices)) c.add_vertices(std::span(vertices).first(n));
  while (reader->read_triangles(triangles, 3000) > 0) {
    c.add_triangles(triangles);
    triangles.clear();
  }
  Mesh streamed = c.extract();
  Mesh in_memory = simplify_by_clustering(igea(), {.target_triangles = 20'000});
  ASSERT_GT(streamed.faces.size(), 10'000u);
  EXPECT_TRUE(streamed.vertices == in_memory.vertices);
  EXPECT_TRUE(streamed.faces == in_memory.faces);
}

TEST(VertexClustering, SmallScanIsReturnedExactly) {
  for (std::uint64_t target : {std::uint64_t(268'686), std::uint64_t(1'000'000)}) {
    VertexClustering c(bounds_of(igea()), igea().vertices.size(), igea().faces.size(),
                       {.target_triangles = target});
    EXPECT_TRUE(c.passthrough());
    c.add_vertices(std::span(igea().vertices).first(1000));
    c.add_vertices(std::span(igea().vertices).subspan(1000));
    c.add_triangles(igea().faces);
    Mesh out = c.extract();
    EXPECT_TRUE(out.vertices == igea().vertices);
    EXPECT_TRUE(out.faces == igea().faces);
  }
}

TEST(VertexClustering, TiltedFlatGridGivesFlatProxy) {
  // A 300 x 300 vertex grid on the plane through o spanned by u, w (normal n), jittered in-plane so
  // the vertices do not align with the cells.
  const Vec3d n = normalized(Vec3d{1, 2, 3});
  const Vec3d u = normalized(cross(n, Vec3d{0, 0, 1}));
  const Vec3d w = cross(n, u);
  const Vec3d o{0.3, -0.2, 0.7};
  const int k = 300;
  Mesh grid;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) {
      Vec3d p = o + u * ((i + jitter(rng)) / k) + w * ((j + jitter(rng)) / k);
      grid.vertices.push_back(Vec3f(p));
    }
  for (std::uint32_t i = 0; i + 1 < k; ++i)
    for (std::uint32_t j = 0; j + 1 < k; ++j) {
      std::uint32_t a = i * k + j, b = a + k;
      grid.faces.push_back({a, b, b + 1});
      grid.faces.push_back({a, b + 1, a + 1});
    }
  float cell = 0;
  Mesh proxy = cluster_in_chunks(grid, 5'000, 4096, 4096, &cell);
  ASSERT_GT(proxy.faces.size(), 2'500u);
  ASSERT_GT(cell, 0.f);
  double worst = 0;
  for (const Vec3f& p : proxy.vertices) worst = std::max(worst, std::abs(dot(Vec3d(p) - o, n)));
  EXPECT_LT(worst, 2e-3 * cell);
  // Orientation kept: clustering may fold a few slivers over, but nearly all the area faces +n as the
  // grid's triangles do.
  double along = 0, total = 0;
  for (const Tri& t : proxy.faces) {
    Vec3d a = Vec3d(proxy.vertices[t[0]]), b = Vec3d(proxy.vertices[t[1]]), c = Vec3d(proxy.vertices[t[2]]);
    along += dot(cross(b - a, c - a), n);
    total += norm(cross(b - a, c - a));
  }
  EXPECT_GT(along, 0.95 * total);
}

TEST(VertexClustering, QuadricsKeepCubeEdgesAndCornersSharp) {
  // The cube [-1,1]^3, each face a k x k grid, welded along the edges. Cell means would sit up to a
  // third of a cell inside at the edges; the quadric optimum lies on them (sec. 3.2 of OoCS).
  const int k = 90;
  Mesh cube;
  std::map<std::array<int, 3>, std::uint32_t> ids;
  auto id = [&](std::array<int, 3> g) {
    auto [it, added] = ids.emplace(g, static_cast<std::uint32_t>(cube.vertices.size()));
    if (added) cube.vertices.push_back({2.f * g[0] / k - 1, 2.f * g[1] / k - 1, 2.f * g[2] / k - 1});
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      int u = (axis + 1) % 3, w = (axis + 2) % 3;
      for (int i = 0; i < k; ++i)
        for (int j = 0; j < k; ++j) {
          auto g = [&](int a, int b) {
            std::array<int, 3> p{};
            p[axis] = side * k, p[u] = a, p[w] = b;
            return id(p);
          };
          std::uint32_t a = g(i, j), b = g(i + 1, j), c = g(i + 1, j + 1), d = g(i, j + 1);
          if (side) {
            cube.faces.push_back({a, b, c});
            cube.faces.push_back({a, c, d});
          } else {
            cube.faces.push_back({a, c, b});
            cube.faces.push_back({a, d, c});
          }
        }
    }
  float cell = 0;
  Mesh proxy = cluster_in_chunks(cube, 5'000, 10'000, 10'000, &cell);
  ASSERT_GT(proxy.faces.size(), 3'000u);
  double worst = 0;
  for (const Vec3f& p : proxy.vertices)
    worst = std::max(worst,
                     1.0 - std::max({std::abs(double(p.x)), std::abs(double(p.y)), std::abs(double(p.z))}));
  EXPECT_LT(worst, 0.01 * cell);
  for (float x : {-1.f, 1.f})
    for (float y : {-1.f, 1.f})
      for (float z : {-1.f, 1.f}) EXPECT_LT(nearest_distance({x, y, z}, proxy.vertices), 0.01f * cell);
}

TEST(VertexClustering, ReversedInputGivesReversedOutput) {
  Mesh reversed = igea();
  for (Tri& t : reversed.faces) std::swap(t[1], t[2]);
  Mesh a = simplify_by_clustering(igea(), {.target_triangles = 30'000});
  Mesh b = simplify_by_clustering(reversed, {.target_triangles = 30'000});
  EXPECT_TRUE(a.vertices == b.vertices);
  ASSERT_EQ(a.faces.size(), b.faces.size());
  std::size_t mismatched = 0;
  for (std::size_t i = 0; i < a.faces.size(); ++i) {
    Tri r = {a.faces[i][0], a.faces[i][2], a.faces[i][1]};
    if (r != b.faces[i]) ++mismatched;
  }
  EXPECT_EQ(mismatched, 0u);
}

TEST(VertexClustering, RejectsMisuse) {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  m.faces = {{0, 1, 2}, {1, 3, 2}};
  EXPECT_THROW(VertexClustering(bounds_of(m), 4, 2, {.target_triangles = 0}), InvalidInput);
  EXPECT_THROW(VertexClustering(Box3f{}, 4, 2, {}), InvalidInput);
  {
    VertexClustering c(bounds_of(m), 4, 2, {.target_triangles = 1});
    c.add_vertices(m.vertices);
    Tri bad{0, 1, 4};
    EXPECT_THROW(c.add_triangles(std::span(&bad, 1)), InvalidInput);
    EXPECT_THROW(c.add_vertices(m.vertices), InvalidInput);
  }
  {
    VertexClustering c(bounds_of(m), 4, 2, {.target_triangles = 1});
    c.add_vertices(std::span(m.vertices).first(3));
    EXPECT_THROW(c.add_triangles(m.faces), InvalidInput);  // a vertex missing
  }
  {
    VertexClustering c(bounds_of(m), 4, 2, {.target_triangles = 1});
    Vec3f outside{2, 0, 0};
    EXPECT_THROW(c.add_vertices(std::span(&outside, 1)), InvalidInput);
  }
  {
    VertexClustering c(bounds_of(m), 4, 1, {.target_triangles = 1});
    c.add_vertices(m.vertices);
    EXPECT_THROW(c.add_triangles(m.faces), InvalidInput);  // more than declared
  }
  for (std::uint64_t target : {1u, 100u}) {  // clustering, and a small scan passed through
    VertexClustering c(bounds_of(m), 4, 2, {.target_triangles = target});
    c.add_vertices(m.vertices);
    c.add_triangles(std::span(m.faces).first(1));
    (void)c.extract();
    EXPECT_THROW(c.add_triangles(std::span(m.faces).last(1)), InvalidInput) << target;  // after extract()
    EXPECT_THROW((void)c.extract(), InvalidInput) << target;                            // twice
  }
}

}  // namespace
}  // namespace skinbank
