#include "compute/simplified_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "compute/core/errors.h"
#include "compute/loop_subdivision.h"

namespace skinbank {
namespace {

// A wavy n x n grid of quads split into triangles.
Mesh grid(int n) {
  Mesh m;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j)
      m.vertices.push_back({float(i) / n, float(j) / n, 0.05f * std::sin(6.f * i / n) * std::cos(5.f * j / n)});
  const auto at = [n](int i, int j) { return std::uint32_t(i * (n + 1) + j); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      m.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return m;
}

TEST(SimplifiedModel, ReachesTheTargetSizeAndCanBeSubdivided) {
  const Mesh dense = grid(100);  // 20,000 triangles
  const Mesh s = simplified_model(dense, {2000});
  EXPECT_LE(s.faces.size(), 2000u);
  EXPECT_GT(s.faces.size(), 1000u);
  EXPECT_NO_THROW(make_loop_steps(s.faces, std::uint32_t(s.vertices.size()), 2));
  // Shape-preserving: every simplified vertex is a vertex of the input.
  for (const Vec3f& p : s.vertices) EXPECT_LT(std::fabs(p.z - 0.05f * std::sin(6.f * p.x) * std::cos(5.f * p.y)), 1e-5f);
  const SimplifiedDomain domain(s.faces, std::uint32_t(s.vertices.size()), 1);
  const NormalMesh d = domain.domain(s.vertices);
  EXPECT_EQ(d.faces.size(), 4 * s.faces.size());
  EXPECT_EQ(domain.triangle_count(), d.faces.size());
  EXPECT_THROW(domain.domain(std::vector<Vec3f>(3)), InvalidInput);
}

TEST(SimplifiedModel, MakeManifoldRepairsBowtiesAndCrowdedEdges) {
  // Two triangles touching at one vertex (a bowtie), a third and fourth face on one edge, a
  // degenerate and a duplicate face.
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}, {1, 1, 1}, {1, 1, -1}};
  m.faces = {{0, 1, 2}, {0, 3, 4}, {0, 1, 5}, {0, 1, 6}, {1, 1, 2}, {0, 1, 2}};
  EXPECT_THROW(make_loop_step(m.faces, std::uint32_t(m.vertices.size())), InvalidInput);
  const Mesh fixed = make_manifold(m);
  EXPECT_EQ(fixed.faces.size(), 3u);  // {0,1,2}, {0,3,4}, {0,1,5}
  EXPECT_NO_THROW(make_loop_step(fixed.faces, std::uint32_t(fixed.vertices.size())));
  EXPECT_EQ(fixed.vertices.size(), 7u);  // vertex 0 split in two, vertex 6 gone
}

}  // namespace
}  // namespace skinbank
