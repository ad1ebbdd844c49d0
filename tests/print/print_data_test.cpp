// The print pipeline on real scans (shared data), at coarse voxels so that the suite stays fast.
#include <gtest/gtest.h>

#include "compute/print/print_check.h"
#include "compute/print/print_units.h"
#include "compute/print/printable_mesh.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank::print {
namespace {

Mesh in_mm(const std::string& name, double height_mm) {
  const Mesh mesh = stream::read_mesh(testing::data_path(name));
  return scaled_to_print(mesh, scale_for_height(mesh, height_mm));
}

TEST(PrintData, BunnyShellIsClosedAndOfTheRightHeight) {
  const Mesh bunny = in_mm("stanford-bunny.obj", 40.0);
  ASSERT_GT(check_printable(bunny, {.self_intersections = false}).boundary_edges, 0u);  // the scan is open
  PrintOptions o;
  o.shell_mm = 1.5;
  o.voxel_mm = 0.25;
  const PrintCheck c = check_printable(make_printable(bunny, o).mesh);
  EXPECT_TRUE(c.printable()) << c.boundary_edges << " boundary, " << c.self_intersections << " intersections";
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 40.0 + 1.5, o.voxel_mm);
}

TEST(PrintData, FaceWithHolesBecomesAClosedShell) {
  const Mesh face = in_mm("facefuns/f26.ply", 60.0);
  const PrintCheck input = check_printable(face, {.self_intersections = false});
  ASSERT_GT(input.boundary_edges, 0u);
  PrintOptions o;
  o.shell_mm = 1.5;
  o.voxel_mm = 0.3;
  const PrintCheck c = check_printable(make_printable(face, o).mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 1u);
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0 + 1.5, o.voxel_mm);
  // A 1.5 mm wall over the face's own area, give or take the rims and the curvature.
  EXPECT_NEAR(c.volume, 1.5 * input.area, 0.1 * 1.5 * input.area);
}

TEST(PrintData, FaceSolidReliefIsOneClosedPiece) {
  const Mesh face = in_mm("facefuns/f26.ply", 60.0);
  PrintOptions o;
  o.mode = PrintMode::Solid;
  o.base_plate_mm = 3.0;
  o.voxel_mm = 0.3;
  const PrintResult r = make_printable(face, o);
  const PrintCheck c = check_printable(r.mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 1u);
  // The outline is sampled at column centres: a pointed extreme (the top of the forehead) may lose up
  // to a column, and the dual-contouring vertex sits up to half a voxel further in.
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0, 1.5 * o.voxel_mm);
  EXPECT_NEAR(c.bounds.lo.z, -3.0, o.voxel_mm);  // the plate behind the deepest point (z = 0)
}

}  // namespace
}  // namespace skinbank::print
