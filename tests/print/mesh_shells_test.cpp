#include "compute/print/mesh_shells.h"

#include <gtest/gtest.h>

#include <utility>

#include "compute/print/print_check.h"
#include "compute/print/printable_mesh.h"
#include "tests/print/test_meshes.h"

namespace skinbank::print {
namespace {

TEST(MeshShells, LabelsEachCubeAndItsVolume) {
  Mesh m = testing::cube({0, 0, 0}, 2.f);
  testing::append(m, testing::cube({5, 0, 0}, 1.f));
  const ShellLabels l = label_shells(m);
  ASSERT_EQ(l.shells.size(), 2u);
  EXPECT_EQ(l.shells[0].triangles, 12u);
  EXPECT_NEAR(l.shells[0].volume, 8.0, 1e-9);
  EXPECT_NEAR(l.shells[1].volume, 1.0, 1e-9);
  EXPECT_EQ(l.labels[0], 0u);
  EXPECT_EQ(l.labels[12], 1u);
}

TEST(MeshShells, RemovesTheCrumbAndKeepsTheVerticesInOrder) {
  Mesh m = testing::cube({10, 0, 0}, 0.1f);  // a crumb of 0.001, first in the file
  testing::append(m, testing::cube({0, 0, 0}, 2.f));
  testing::append(m, testing::cube({5, 0, 0}, 1.f));  // 1/8 of the largest: kept at 1%
  const Mesh big = testing::cube({0, 0, 0}, 2.f);
  const ShellRemoval r = remove_small_shells(m, 0.01);
  EXPECT_EQ(r.removed, 1u);
  EXPECT_EQ(r.kept, 2u);
  EXPECT_EQ(r.triangles_removed, 12u);
  EXPECT_NEAR(r.volume_removed, 0.001, 1e-7);  // float corners at x = 10
  ASSERT_EQ(m.vertices.size(), 16u);
  for (std::size_t i = 0; i < 8; ++i) EXPECT_EQ(m.vertices[i], big.vertices[i]);
  const PrintCheck c = check_printable(m);
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 2u);
  EXPECT_NEAR(c.volume, 9.0, 1e-9);
  // A stricter threshold leaves the largest alone.
  EXPECT_EQ(remove_small_shells(m, 0.5).removed, 1u);
  EXPECT_EQ(check_printable(m).shells, 1u);
  EXPECT_THROW(remove_small_shells(m, 1.5), InvalidInput);
}

TEST(MeshShells, ACavityCountsByItsSize) {
  // A 4-cube with a 1-cube void inside (inward faces): |volume| 1 of 64 is kept at 1%, removed at 2%.
  Mesh m = testing::cube({0, 0, 0}, 4.f);
  Mesh hole = testing::cube({1.5f, 1.5f, 1.5f}, 1.f);
  for (Tri& t : hole.faces) std::swap(t[1], t[2]);
  testing::append(m, hole);
  Mesh strict = m;
  EXPECT_EQ(remove_small_shells(m, 0.01).removed, 0u);
  EXPECT_EQ(remove_small_shells(strict, 0.02).removed, 1u);
  EXPECT_NEAR(check_printable(strict).volume, 64.0, 1e-9);
}

TEST(PrintHeight, TheShellWallIsPartOfTheHeight) {
  PrintOptions o;
  o.shell_mm = 1.5;
  EXPECT_DOUBLE_EQ(surface_height_mm(60.0, o), 58.5);
  EXPECT_THROW(surface_height_mm(1.0, o), InvalidInput);
  o.mode = PrintMode::Solid;
  EXPECT_DOUBLE_EQ(surface_height_mm(60.0, o), 60.0);
}

}  // namespace
}  // namespace skinbank::print
