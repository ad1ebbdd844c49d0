#include "compute/print/print_units.h"

#include <gtest/gtest.h>

#include "tests/print/test_meshes.h"

namespace skinbank::print {
namespace {

TEST(PrintUnits, ParsesMillimetresCentimetresAndBareNumbers) {
  EXPECT_DOUBLE_EQ(parse_length_mm("60mm"), 60.0);
  EXPECT_DOUBLE_EQ(parse_length_mm("6cm"), 60.0);
  EXPECT_DOUBLE_EQ(parse_length_mm("1.5"), 1.5);
  EXPECT_DOUBLE_EQ(parse_length_mm(" 0.03 MM "), 0.03);
}

TEST(PrintUnits, RejectsUnknownUnitsAndNonNumbers) {
  EXPECT_THROW(parse_length_mm("2in"), InvalidInput);
  EXPECT_THROW(parse_length_mm("mm"), InvalidInput);
  EXPECT_THROW(parse_length_mm("-3mm"), InvalidInput);
  EXPECT_THROW(parse_length_mm(""), InvalidInput);
}

TEST(PrintUnits, ParsesMemorySizes) {
  EXPECT_EQ(parse_byte_size("8GiB"), 8ull << 30);
  EXPECT_EQ(parse_byte_size("512MiB"), 512ull << 20);
  EXPECT_EQ(parse_byte_size("4G"), 4ull << 30);
  EXPECT_EQ(parse_byte_size("1000"), 1000u);
  EXPECT_THROW(parse_byte_size("8 parsecs"), InvalidInput);
}

TEST(PrintUnits, ScalesToTheRequestedHeightAndMovesToTheOrigin) {
  Mesh cube = testing::cube({5, -3, 2}, 0.1f);
  const double factor = scale_for_height(cube, 60.0);
  EXPECT_NEAR(factor, 600.0, 1e-3);
  const Mesh scaled = scaled_to_print(cube, factor);
  const Box3f box = referenced_bounds(scaled);
  EXPECT_NEAR(box.lo.x, 0, 1e-4);
  EXPECT_NEAR(box.lo.y, 0, 1e-4);
  EXPECT_NEAR(box.lo.z, 0, 1e-4);
  EXPECT_NEAR(box.hi.y, 60.0, 1e-3);
  EXPECT_EQ(scaled.faces, cube.faces);
}

TEST(PrintUnits, RefusesAMeshWithoutHeight) {
  Mesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}};
  flat.faces = {{0, 1, 2}};
  EXPECT_THROW(scale_for_height(flat, 60.0), InvalidInput);
  EXPECT_THROW(scale_for_height(Mesh{}, 60.0), InvalidInput);
}

}  // namespace
}  // namespace skinbank::print
