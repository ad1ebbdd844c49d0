// `skinbank render` draws a mesh file's (or a bank subject's) own colours: its vertex colours, or its
// texture by its texture coordinates (v upward, as OBJ has it), and the plain surface with --colour
// shaded; and
// --view face frames a face from the front whatever the file's axes.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "stream/png_writer.h"
#include "tests/common/attribute_layouts.h"
#include "tests/common/attributed_meshes.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"
#include "tests/render/read_png.h"

namespace skinbank {
namespace {

using stream::ColourType;
using stream::TexCoordKind;
using testing::q;
using testing::run;

std::array<int, 4> centre_pixel(const std::filesystem::path& png) {
  const testing::Png p = testing::read_png(png);
  const std::size_t i = (std::size_t(p.height / 2) * p.width + p.width / 2) * 4;
  return {p.rgba[i], p.rgba[i + 1], p.rgba[i + 2], p.rgba[i + 3]};
}

TEST(ColourRender, VertexColoursAndTexturesAreDrawnAndShadedOnRequest) {
  testing::TempDir dir;
  const Mesh face = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  // One colour on every vertex: the unlit picture shows it exactly.
  testing::AttributedMesh coloured =
      testing::with_attributes(face, testing::layout_of(ColourType::UInt8, 3, false, TexCoordKind::None));
  for (std::size_t i = 0; i < coloured.vertex.colour_u8.size(); i += 3) {
    coloured.vertex.colour_u8[i] = 20;
    coloured.vertex.colour_u8[i + 1] = 160;
    coloured.vertex.colour_u8[i + 2] = 240;
  }
  testing::write_attributed(dir / "c.ply", coloured);
  const std::string picture = " --unlit --size 120 --aa 1 -o ";
  ASSERT_EQ(run("render " + q(dir / "c.ply") + picture + q(dir / "c.png")).code, 0);
  EXPECT_EQ(centre_pixel(dir / "c.png"), (std::array<int, 4>{20, 160, 240, 255}));
  ASSERT_EQ(run("render " + q(dir / "c.ply") + " --colour shaded" + picture + q(dir / "s.png")).code, 0);
  EXPECT_EQ(centre_pixel(dir / "s.png"), (std::array<int, 4>{200, 196, 188, 255}));
  // The same scan in a bank: its stored colours are drawn on its subject.
  ASSERT_EQ(run("add " + q(dir / "bank.h5") + " " + q(dir / "c.ply") + " --id c").code, 0);
  ASSERT_EQ(run("render " + q(dir / "bank.h5") + " --subject c" + picture + q(dir / "b.png")).code, 0);
  EXPECT_EQ(centre_pixel(dir / "b.png"), (std::array<int, 4>{20, 160, 240, 255}));

  // A texture of four colours, every corner at (0.25, 0.75): the centre of its upper left texel.
  testing::AttributedMesh textured = testing::with_attributes(
      face, testing::layout_of(ColourType::None, 0, false, TexCoordKind::PerCorner, "t.png"));
  for (stream::CornerTexCoords& c : textured.corners) c = {0.25f, 0.75f, 0.25f, 0.75f, 0.25f, 0.75f};
  testing::write_attributed(dir / "t.obj", textured);
  const std::vector<std::uint8_t> texels = {200, 10, 10,  255, 10,  200, 10, 255,   // top row
                                            10,  10, 200, 255, 250, 250, 10, 255};  // bottom row
  stream::write_png(dir / "t.png", 2, 2, texels);
  ASSERT_EQ(run("render " + q(dir / "t.obj") + picture + q(dir / "t.png.png")).code, 0);
  EXPECT_EQ(centre_pixel(dir / "t.png.png"), (std::array<int, 4>{200, 10, 10, 255}));
  // Without its image the texture is named as not drawn, and the surface is plain.
  std::filesystem::remove(dir / "t.png");
  const testing::Outcome missing = run("render " + q(dir / "t.obj") + picture + q(dir / "m.png"));
  EXPECT_EQ(missing.code, 0) << missing.out;
  EXPECT_NE(missing.out.find("t.png: no such file"), std::string::npos) << missing.out;
  EXPECT_EQ(centre_pixel(dir / "m.png"), (std::array<int, 4>{200, 196, 188, 255}));
}

//! Pixels covered in one picture and not in the other.
std::size_t coverage_difference(const std::filesystem::path& a, const std::filesystem::path& b) {
  const testing::Png p = testing::read_png(a), r = testing::read_png(b);
  EXPECT_EQ(p.rgba.size(), r.rgba.size());
  std::size_t n = 0;
  for (std::size_t i = 3; i < std::min(p.rgba.size(), r.rgba.size()); i += 4)
    n += (p.rgba[i] > 127) != (r.rgba[i] > 127);
  return n;
}

TEST(ColourRender, TheFaceViewFramesAFaceFromTheFrontWhateverItsAxes) {
  testing::TempDir dir;
  Mesh face = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  const std::string picture = " --size 160 --aa 1 -o ";
  ASSERT_EQ(run("render " + q(testing::data_path("facefuns/f26.ply")) + picture + q(dir / "front.png")).code,
            0);
  // +z up, the face toward -y (as head-related transfer function scans have it).
  for (Vec3f& v : face.vertices) v = {v.x, -v.z, v.y};
  stream::write_mesh(dir / "zup.ply", face);
  ASSERT_EQ(run("render " + q(dir / "zup.ply") + picture + q(dir / "zup_front.png")).code, 0);
  const testing::Outcome r =
      run("render " + q(dir / "zup.ply") + " --view face" + picture + q(dir / "zup_face.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::size_t pixels = 160 * 160;
  EXPECT_GT(coverage_difference(dir / "zup_front.png", dir / "front.png"), pixels / 10);
  EXPECT_LT(coverage_difference(dir / "zup_face.png", dir / "front.png"), pixels / 25);
}

}  // namespace
}  // namespace skinbank
