// The print pipeline on real scans (shared data), at coarse voxels so that the suite stays fast.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "compute/embree_scene.h"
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

// The largest distance of the wall's vertices from half the shell's thickness off the scan.
double wall_error(const Mesh& scan, const Mesh& wall, double shell_mm) {
  const TriangleScene scene(scan.vertices, scan.faces);
  double worst = 0;
  for (const Vec3f& p : wall.vertices) {
    const ClosestPoint c = scene.closest_point(p, std::numeric_limits<float>::infinity());
    worst = std::max(worst, c.found ? std::fabs(double(c.distance) - 0.5 * shell_mm) : INFINITY);
  }
  return worst;
}

// The shell's distances come from the scan simplified within a sixteenth of a voxel: far fewer
// triangles, and the wall where the scan as it came puts it, within the meshing's own error.
TEST(PrintData, ShellDistancesFromTheSimplifiedSurfaceKeepTheWallWhereItWas) {
  const Mesh face = in_mm("igea.ply", 60.0);
  PrintOptions o;
  o.shell_mm = 1.5;
  o.voxel_mm = 0.5;
  o.distance_tolerance_voxels = 0;
  const PrintResult exact = make_printable(face, o);
  o.distance_tolerance_voxels = 1.0 / 16;
  const PrintResult r = make_printable(face, o);
  EXPECT_EQ(exact.distance_triangles, face.faces.size());
  EXPECT_LT(r.distance_triangles, face.faces.size() / 2);
  EXPECT_GT(r.distance_bound_mm, 0.0);
  EXPECT_LE(r.distance_bound_mm, o.voxel_mm / 16 * 1.001);
  EXPECT_TRUE(check_printable(r.mesh).printable());
  const double exact_error = wall_error(face, exact.mesh, o.shell_mm);
  const double error = wall_error(face, r.mesh, o.shell_mm);
  std::printf("wall error: exact %.4f mm, simplified %.4f mm\n", exact_error, error);
  // Where the wall's two sides meet over a gap it moves more than the surface did: twice, at most.
  EXPECT_LT(error, exact_error + 2 * o.voxel_mm / 16);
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
