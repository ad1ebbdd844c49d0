// Decimation of the printable mesh on real scans: still a closed, printable part, far fewer triangles,
// and a deviation that is measured (checked here against a brute-force distance on a sample).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "compute/embree_scene.h"
#include "compute/print/print_check.h"
#include "compute/print/print_decimation.h"
#include "compute/print/print_units.h"
#include "compute/print/printable_mesh.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank::print {
namespace {

Mesh printable(const std::string& name, PrintMode mode, double voxel_mm) {
  const Mesh mesh = stream::read_mesh(testing::data_path(name));
  PrintOptions o;
  o.mode = mode;
  o.voxel_mm = voxel_mm;
  return make_printable(scaled_to_print(mesh, scale_for_height(mesh, 60.0)), o).mesh;
}

// The exact distance of p from the mesh's surface, over every triangle.
double brute_distance(const Vec3f& p, const Mesh& m) {
  double best = std::numeric_limits<double>::infinity();
  for (const Tri& t : m.faces) {
    int feature = 0;
    const Vec3f c =
        closest_point_on_triangle(p, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]], &feature);
    best = std::min(best, double(norm(c - p)));
  }
  return best;
}

// `kept`: the largest fraction of the triangles left. On a relief's flat plate and walls the
// simplifier's collapses often fold the surface into itself; those blocks are put back as they were.
void expect_decimated_and_closed(const std::string& name, PrintMode mode, double kept) {
  const double voxel = 0.4, tolerance = voxel / 4;
  const Mesh before = printable(name, mode, voxel);
  Mesh after = before;
  const Decimation d = decimate_print(after, tolerance);
  EXPECT_EQ(d.triangles_before, before.faces.size());
  EXPECT_EQ(d.triangles_after, after.faces.size());
  EXPECT_LT(double(after.faces.size()), kept * double(before.faces.size())) << name;
  // Every edge shared by exactly two triangles, oriented, no self-intersection: the print's verdict.
  const PrintCheck c = check_printable(after);
  EXPECT_TRUE(c.printable()) << name << ": " << c.boundary_edges << " boundary, " << c.nonmanifold_edges
                             << " non-manifold, " << c.self_intersections << " intersecting";
  const PrintCheck c0 = check_printable(before, {.self_intersections = false});
  EXPECT_EQ(c.shells, c0.shells);
  // The lowest and highest vertices are kept: the height is the same to the bit.
  const Box3f b0 = referenced_bounds(before), b1 = referenced_bounds(after);
  EXPECT_EQ(b1.lo.y, b0.lo.y);
  EXPECT_EQ(b1.hi.y, b0.hi.y);
  // The measured deviation: within a small multiple of what the simplifier was given, and what a
  // brute-force distance of a sample of the original vertices finds (the largest of the sample cannot
  // exceed the reported largest; the sample's mean is near the reported mean).
  EXPECT_GT(d.max_deviation_mm, 0.0);
  EXPECT_LT(d.max_deviation_mm, 3 * tolerance) << name;
  EXPECT_LE(d.mean_deviation_mm, d.max_deviation_mm);
  double sample_max = 0, sample_sum = 0;
  std::size_t samples = 0;
  for (std::size_t v = 0; v < before.vertices.size(); v += 997) {
    const double e = brute_distance(before.vertices[v], after);
    sample_max = std::max(sample_max, e);
    sample_sum += e;
    ++samples;
  }
  EXPECT_LE(sample_max, d.max_deviation_mm + 1e-6) << name;
  EXPECT_NEAR(sample_sum / double(samples), d.mean_deviation_mm, 0.5 * d.mean_deviation_mm + 1e-4) << name;
  // The volume barely changes: the surface moved by a fraction of a voxel.
  EXPECT_NEAR(c.volume, c0.volume, 0.01 * c.volume);
}

TEST(PrintDecimation, AFaceShellStaysClosedWithFewerTriangles) {
  expect_decimated_and_closed("facefuns/f26.ply", PrintMode::Shell, 0.25);
}

TEST(PrintDecimation, AFaceReliefStaysClosedWithFewerTriangles) {
  expect_decimated_and_closed("facefuns/m56.ply", PrintMode::Solid, 0.75);
}

TEST(PrintDecimation, RefusesAToleranceThatIsNotPositive) {
  Mesh m = printable("facefuns/f26.ply", PrintMode::Shell, 0.7);
  EXPECT_THROW(decimate_print(m, 0.0), InvalidInput);
  EXPECT_THROW(decimate_print(m, std::nan("")), InvalidInput);
}

TEST(PrintUnits, FitToHeightMakesTheMeasuredHeightExact) {
  Mesh m = printable("facefuns/f26.ply", PrintMode::Shell, 0.4);
  const Box3f before = referenced_bounds(m);
  const double factor = fit_to_height(m, 60.0);
  const Box3f after = referenced_bounds(m);
  EXPECT_NEAR(double(after.hi.y) - double(after.lo.y), 60.0, 1e-4);
  EXPECT_NEAR(factor, 60.0 / (double(before.hi.y) - double(before.lo.y)), 1e-12);
  EXPECT_NEAR(after.lo.y, before.lo.y, 1e-5);  // about the low corner
}

}  // namespace
}  // namespace skinbank::print
