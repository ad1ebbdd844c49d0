#include "compute/print/printable_mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "compute/print/print_check.h"
#include "compute/print/print_units.h"
#include "compute/print/relief_heightmap.h"
#include "tests/print/test_meshes.h"

namespace skinbank::print {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(PrintableMesh, SphereShellIsAClosedWallOfTheRightSize) {
  const Mesh sphere = testing::icosphere(10.f, {10, 10, 10}, 3);
  PrintOptions o;
  o.shell_mm = 1.0;
  o.voxel_mm = 0.2;
  const PrintResult r = make_printable(sphere, o);
  const PrintCheck c = check_printable(r.mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 2u);  // the outer wall and the inner (inward-facing) one
  // The wall is centred on the surface: outer height = 20 + 1 mm within a voxel.
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 21.0, o.voxel_mm);
  // Volume of the wall: 4/3 pi (10.5^3 - 9.5^3), less the icosphere's own deficit (~1%).
  const double wall = 4.0 / 3.0 * kPi * (std::pow(10.5, 3) - std::pow(9.5, 3));
  EXPECT_NEAR(c.volume, wall, 0.04 * wall);
}

TEST(PrintableMesh, SphereSolidIsAReliefWithAFlatBack) {
  const Mesh sphere = testing::icosphere(10.f, {10, 10, 10}, 3);
  PrintOptions o;
  o.mode = PrintMode::Solid;
  o.base_plate_mm = 2.0;
  o.voxel_mm = 0.2;
  const PrintResult r = make_printable(sphere, o);
  const PrintCheck c = check_printable(r.mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 1u);
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 20.0, o.voxel_mm);
  EXPECT_NEAR(c.bounds.lo.z, 0.0 - 2.0, o.voxel_mm);  // plate 2 mm behind the deepest point
  EXPECT_NEAR(c.bounds.hi.z, 20.0, o.voxel_mm);
  // Front hemisphere plus the cylinder behind it down to the plate.
  const double expected = 2.0 / 3.0 * kPi * 1000.0 + kPi * 100.0 * 12.0;
  EXPECT_NEAR(c.volume, expected, 0.03 * expected);
}

TEST(PrintableMesh, OpenSurfaceWithAHoleBecomesAClosedShell) {
  const Mesh patch = testing::bumpy_patch(20.f, 40, 3.f);
  ASSERT_GT(check_printable(patch).boundary_edges, 0u);
  PrintOptions o;
  o.shell_mm = 1.0;
  o.voxel_mm = 0.2;
  const PrintCheck c = check_printable(make_printable(patch, o).mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 1u);
  // A 20 x 20 mm sheet 1 mm thick (a little more for the bump and rims, less for the hole).
  EXPECT_NEAR(c.volume, 400.0, 0.15 * 400.0);
}

TEST(PrintableMesh, SolidReliefClosesTheHoleUnlessAskedNotTo) {
  const Mesh patch = testing::bumpy_patch(20.f, 40, 3.f);
  PrintOptions o;
  o.mode = PrintMode::Solid;
  o.base_plate_mm = 1.0;
  o.voxel_mm = 0.2;
  const PrintResult filled = make_printable(patch, o);
  EXPECT_GT(filled.holes_filled, 0u);
  const PrintCheck cf = check_printable(filled.mesh);
  EXPECT_TRUE(cf.printable());
  EXPECT_EQ(cf.shells, 1u);

  o.fill_holes = false;
  const PrintResult open = make_printable(patch, o);
  EXPECT_EQ(open.holes_filled, 0u);
  const PrintCheck co = check_printable(open.mesh);
  EXPECT_TRUE(co.printable());
  // A 6 x 6 mm through-hole at the top of the bump removes at least 36 mm^2 times the plate.
  EXPECT_LT(co.volume, cf.volume - 36.0 * 1.0);
}

TEST(PrintableMesh, ChunkedVoxelisationMatchesTheWholeMesh) {
  const Mesh sphere = testing::icosphere(5.f, {0, 0, 0}, 3);
  PrintOptions o;
  o.shell_mm = 1.0;
  o.voxel_mm = 0.2;
  const PrintResult whole = make_printable(sphere, o);
  o.chunk_triangles = 97;  // many chunks of odd size
  const PrintResult chunked = make_printable(sphere, o);
  // The band's outer edge may differ by a few voxels (dilation per chunk), not the iso-surface.
  EXPECT_NEAR(double(chunked.active_voxels), double(whole.active_voxels), 0.01 * double(whole.active_voxels));
  EXPECT_EQ(chunked.mesh.vertices.size(), whole.mesh.vertices.size());
  EXPECT_EQ(chunked.mesh.faces.size(), whole.mesh.faces.size());
}

TEST(PrintableMesh, AdaptivityReducesTrianglesAndStaysClosed) {
  const Mesh sphere = testing::icosphere(10.f, {0, 0, 0}, 3);
  PrintOptions o;
  o.mode = PrintMode::Solid;
  o.voxel_mm = 0.25;
  const PrintResult uniform = make_printable(sphere, o);
  o.adaptivity = 0.5;
  const PrintResult adaptive = make_printable(sphere, o);
  EXPECT_LT(adaptive.mesh.faces.size(), uniform.mesh.faces.size() / 2);
  const PrintCheck c = check_printable(adaptive.mesh);
  EXPECT_TRUE(c.closed_manifold());
  EXPECT_GT(c.volume, 0);
}

TEST(PrintableMesh, RefusesAnEstimateAboveTheMemoryLimitAndSuggestsAVoxel) {
  const Mesh sphere = testing::icosphere(10.f, {0, 0, 0}, 2);
  PrintOptions o;
  o.voxel_mm = 0.01;
  o.max_memory_bytes = 256ull << 20;
  const double suggested = suggest_voxel_mm(sphere, o);
  EXPECT_GT(suggested, o.voxel_mm);
  PrintOptions fits = o;
  fits.voxel_mm = suggested;
  EXPECT_LE(estimate_memory(sphere, fits).bytes, double(o.max_memory_bytes));
  try {
    make_printable(sphere, o);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("--voxel"), std::string::npos) << e.what();
  }
}

TEST(PrintableMesh, RefusesAShellThinnerThanTwoVoxels) {
  PrintOptions o;
  o.shell_mm = 0.3;
  o.voxel_mm = 0.2;
  EXPECT_THROW(make_printable(testing::icosphere(5.f, {0, 0, 0}, 1), o), InvalidInput);
  o.adaptivity = 2;
  o.shell_mm = 1;
  EXPECT_THROW(make_printable(testing::icosphere(5.f, {0, 0, 0}, 1), o), InvalidInput);
  EXPECT_THROW(make_printable(Mesh{}, PrintOptions{}), InvalidInput);
}

TEST(PrintableMesh, DefaultVoxelFollowsTheSurfacesResolutionWithinFractionsOfTheHeight) {
  PrintOptions o;
  // 80 triangles with edges of about 20 mm: as coarse as the default goes, height/300.
  const Mesh coarse = testing::icosphere(30.f, {0, 0, 0}, 1);
  EXPECT_NEAR(default_voxel_mm(coarse, o), 60.0 / 300.0, 1e-6);
  // A 60 mm square sheet of n x n cells split in two: the mean edge, down to height/600.
  const auto sheet = [](int n) {
    Mesh m;
    const float step = 60.f / float(n);
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) m.vertices.push_back({float(i) * step, float(j) * step, 0.f});
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const std::uint32_t a = std::uint32_t(j * (n + 1) + i), b = a + 1, c = a + std::uint32_t(n + 1),
                            d = c + 1;
        m.faces.push_back({a, b, d});
        m.faces.push_back({a, d, c});
      }
    return m;
  };
  const double step = 60.0 / 400, edge = std::sqrt(4.0 * (0.5 * step * step) / std::sqrt(3.0));
  ASSERT_GT(edge, 0.1);
  ASSERT_LT(edge, 0.2);
  EXPECT_NEAR(default_voxel_mm(sheet(400), o), edge, 1e-6);
  EXPECT_NEAR(default_voxel_mm(sheet(700), o), 0.1, 1e-6);
  o.shell_mm = 0.2;  // a thin shell needs finer voxels
  EXPECT_NEAR(default_voxel_mm(coarse, o), 0.05, 1e-9);
}

TEST(ReliefHeightmap, KeepsTheUpperEnvelopeAndFillsEnclosedHoles) {
  // A square 5 mm up with a 2 x 2 mm hole in its middle, above a bumped square at z <= 0.8 mm.
  Mesh upper = testing::bumpy_patch(4.f, 4, 1.1f);
  for (Vec3f& p : upper.vertices) p.z = 5.f;
  Mesh both = testing::bumpy_patch(4.f, 4, 0.f);
  testing::append(both, upper);
  const HeightMap map = rasterize_heightmap(both, 0.5);
  const std::int64_t ci = 4 - map.i0, cj = 4 - map.j0;  // the column at (2, 2) mm
  EXPECT_NEAR(map.at(ci, cj), 0.8f, 0.01f);             // seen through the hole
  EXPECT_FLOAT_EQ(map.at(ci - 3, cj), 5.f);
  EXPECT_FALSE(map.covered(0, 0));  // the margin

  HeightMap holed = rasterize_heightmap(upper, 0.5);
  EXPECT_FALSE(holed.covered(ci, cj));
  EXPECT_GT(fill_enclosed_holes(holed), 0u);
  ASSERT_TRUE(holed.covered(ci, cj));
  EXPECT_NEAR(holed.at(ci, cj), 5.f, 1e-3f);  // a membrane over a flat rim is flat
  EXPECT_FALSE(holed.covered(0, 0));          // the outside stays empty
}

TEST(ReliefHeightmap, DropsSmallIslandsOnly) {
  Mesh m = testing::bumpy_patch(4.f, 4, 0.f);  // 4 x 4 mm: 81 columns at 0.5 mm
  Mesh speck;                                  // a tiny triangle 2 mm away: one column
  speck.vertices = {{6.9f, 1.9f, 0}, {7.1f, 1.9f, 0}, {7.0f, 2.1f, 0}};
  speck.faces = {{0, 1, 2}};
  testing::append(m, speck);
  HeightMap map = rasterize_heightmap(m, 0.5);
  const std::int64_t si = 14 - map.i0, sj = 4 - map.j0;  // the column at (7, 2) mm
  ASSERT_TRUE(map.covered(si, sj));
  EXPECT_EQ(remove_small_islands(map, 4), 1u);
  EXPECT_FALSE(map.covered(si, sj));
  EXPECT_TRUE(map.covered(4 - map.i0, 4 - map.j0));
  EXPECT_EQ(remove_small_islands(map, 4), 0u);
}

}  // namespace
}  // namespace skinbank::print

namespace skinbank::print {
namespace {

// A streamed surface as a file reader gives it: every pass hands out fresh chunk buffers (freed after
// each visit), so nothing may keep pointers into them; passes are counted.
struct CountingSource {
  const Mesh& mesh;
  std::size_t chunk;
  int passes = 0;
  std::size_t largest = 0;
  SurfaceSource source() {
    return {mesh.vertices, [this](const FaceChunkVisitor& visit) {
              ++passes;
              for (std::size_t first = 0; first < mesh.faces.size(); first += chunk) {
                const auto end =
                    mesh.faces.begin() + std::ptrdiff_t(std::min(first + chunk, mesh.faces.size()));
                std::vector<Tri> part(mesh.faces.begin() + std::ptrdiff_t(first), end);
                largest = std::max(largest, part.size());
                visit(part);
              }
            }};
  }
};

TEST(StreamedSurface, ShellAndSolidFromFreshChunksEqualTheInMemoryResultInTwoPasses) {
  const Mesh sphere = testing::icosphere(5.f, {0, 0, 0}, 3);
  for (PrintMode mode : {PrintMode::Shell, PrintMode::Solid}) {
    PrintOptions o;
    o.mode = mode;
    o.shell_mm = 1.0;
    o.base_plate_mm = 1.0;
    o.voxel_mm = 0.2;
    o.chunk_triangles = 300;
    const PrintResult in_memory = make_printable(sphere, o);
    CountingSource counting{sphere, 300};
    const PrintResult streamed = make_printable(counting.source(), o);
    EXPECT_EQ(counting.passes, 2);  // statistics, then voxelisation or rasterisation
    EXPECT_EQ(counting.largest, 300u);
    EXPECT_EQ(streamed.active_voxels, in_memory.active_voxels);
    EXPECT_EQ(streamed.mesh.faces.size(), in_memory.mesh.faces.size());
    EXPECT_EQ(streamed.mesh.vertices, in_memory.mesh.vertices);
    EXPECT_TRUE(check_printable(streamed.mesh).printable());
  }
}

TEST(StreamedSurface, NamesTheFaceWithAnIndexOutOfRange) {
  Mesh sphere = testing::icosphere(5.f, {0, 0, 0}, 2);
  sphere.faces[123][1] = std::uint32_t(sphere.vertices.size());
  CountingSource counting{sphere, 50};
  PrintOptions o;
  o.voxel_mm = 0.2;
  try {
    make_printable(counting.source(), o);
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("face 123 refers to vertex"), std::string::npos) << e.what();
  }
  EXPECT_THROW(referenced_bounds(counting.source()), InvalidInput);
}

TEST(StreamedSurface, ScaleToPrintInPlaceMatchesTheCopyingVersion) {
  const Mesh sphere = testing::icosphere(5.f, {100, -20, 3}, 2);
  const Mesh copied = scaled_to_print(sphere, 2.5);
  std::vector<Vec3f> in_place = sphere.vertices;
  const Box3f box = referenced_bounds(surface_of(sphere));
  EXPECT_DOUBLE_EQ(scale_for_height(box, 25.0), scale_for_height(sphere, 25.0));
  scale_to_print(in_place, box, 2.5);
  EXPECT_EQ(in_place, copied.vertices);
}

}  // namespace
}  // namespace skinbank::print
