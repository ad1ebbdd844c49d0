// Opt-in (ctest -L large): the print pipeline on the Igea head scan at a printable resolution.
#include <gtest/gtest.h>

#include "compute/print/print_check.h"
#include "compute/print/print_units.h"
#include "compute/print/printable_mesh.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank::print {
namespace {

Mesh igea_mm(double height_mm) {
  const Mesh mesh = stream::read_mesh(testing::data_path("igea.ply"));
  return scaled_to_print(mesh, scale_for_height(mesh, height_mm));
}

TEST(PrintLarge, IgeaShellAt60mmIsPrintable) {
  PrintOptions o;
  o.shell_mm = 1.5;
  o.voxel_mm = 0.1;
  o.chunk_triangles = 1 << 16;  // several chunks
  const PrintCheck c = check_printable(make_printable(igea_mm(60.0), o).mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 61.5, o.voxel_mm);
}

TEST(PrintLarge, IgeaSolidReliefAt60mmIsPrintable) {
  PrintOptions o;
  o.mode = PrintMode::Solid;
  o.base_plate_mm = 3.0;
  o.voxel_mm = 0.1;
  const PrintResult r = make_printable(igea_mm(60.0), o);
  const PrintCheck c = check_printable(r.mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 1u);
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0, 1.5 * o.voxel_mm);
}

}  // namespace
}  // namespace skinbank::print
