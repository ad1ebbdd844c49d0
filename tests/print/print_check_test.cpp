#include "compute/print/print_check.h"

#include <gtest/gtest.h>

#include <utility>

#include "tests/print/test_meshes.h"

namespace skinbank::print {
namespace {

TEST(PrintCheck, CubeIsAClosedManifoldWithItsVolumeAndArea) {
  const PrintCheck c = check_printable(testing::cube({1, 2, 3}, 2.f));
  EXPECT_TRUE(c.closed_manifold());
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 1u);
  EXPECT_EQ(c.vertices, 8u);
  EXPECT_EQ(c.self_intersections, 0u);
  EXPECT_NEAR(c.volume, 8.0, 1e-9);
  EXPECT_NEAR(c.area, 24.0, 1e-9);
  EXPECT_FLOAT_EQ(c.bounds.hi.z, 5.f);
}

TEST(PrintCheck, CatchesAHole) {
  Mesh m = testing::cube();
  m.faces.pop_back();
  const PrintCheck c = check_printable(m);
  EXPECT_EQ(c.boundary_edges, 3u);
  EXPECT_FALSE(c.closed_manifold());
}

TEST(PrintCheck, CatchesANonManifoldEdge) {
  Mesh m = testing::cube();
  // A fin on the edge (0,1) of the bottom face: that edge now has three triangles.
  m.vertices.push_back({0.5f, -1.f, -1.f});
  m.faces.push_back({0, 1, 8});
  const PrintCheck c = check_printable(m);
  EXPECT_EQ(c.nonmanifold_edges, 1u);
  EXPECT_FALSE(c.closed_manifold());
}

TEST(PrintCheck, CatchesAFlippedTriangle) {
  Mesh m = testing::cube();
  std::swap(m.faces[0][1], m.faces[0][2]);
  const PrintCheck c = check_printable(m);
  EXPECT_EQ(c.misoriented_edges, 3u);
  EXPECT_FALSE(c.closed_manifold());
}

TEST(PrintCheck, InsideOutCubeIsClosedButNotPrintable) {
  Mesh m = testing::cube();
  for (Tri& t : m.faces) std::swap(t[1], t[2]);
  const PrintCheck c = check_printable(m);
  EXPECT_TRUE(c.closed_manifold());
  EXPECT_NEAR(c.volume, -1.0, 1e-9);
  EXPECT_FALSE(c.printable());
}

TEST(PrintCheck, CountsShellsAndSelfIntersections) {
  Mesh apart = testing::cube();
  testing::append(apart, testing::cube({3, 0, 0}));
  const PrintCheck a = check_printable(apart);
  EXPECT_EQ(a.shells, 2u);
  EXPECT_EQ(a.self_intersections, 0u);
  EXPECT_TRUE(a.printable());

  Mesh overlapping = testing::cube();
  testing::append(overlapping, testing::cube({0.5f, 0.5f, 0.5f}));
  const PrintCheck o = check_printable(overlapping);
  EXPECT_EQ(o.shells, 2u);
  EXPECT_GT(o.self_intersections, 0u);
  EXPECT_TRUE(o.closed_manifold());
  EXPECT_FALSE(o.printable());
}

TEST(PrintCheck, AFineSphereHasNoSelfIntersections) {
  const PrintCheck c = check_printable(testing::icosphere(10.f, {1, 2, 3}, 4));
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.triangles, 20u * 256u);
  EXPECT_EQ(c.self_intersections, 0u);
  EXPECT_NEAR(c.volume, 4.0 / 3.0 * 3.14159265 * 1000.0, 0.01 * 4188.8);
}

TEST(PrintCheck, CatchesAFoldedOverTriangle) {
  // Two triangles sharing an edge, the second folded flat onto the first.
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5f, 0.8f, 0}};
  m.faces = {{0, 1, 2}, {1, 0, 3}};
  EXPECT_EQ(check_printable(m).self_intersections, 1u);
  m.vertices[3] = {0.5f, -0.8f, 0};  // unfolded: a flat quad
  EXPECT_EQ(check_printable(m).self_intersections, 0u);
}

}  // namespace
}  // namespace skinbank::print
