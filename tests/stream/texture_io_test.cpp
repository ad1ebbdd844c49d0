// 16-bit grayscale PNGs with text chunks, and per-vertex texture coordinates of an OBJ.
#include <gtest/gtest.h>

#include <fstream>

#include "stream/exr_image.h"
#include "stream/mesh_reader.h"
#include "stream/obj_texcoords.h"
#include "stream/png_writer.h"
#include "tests/common/test_data.h"

namespace skinbank::stream {
namespace {

TEST(Gray16Png, RoundTripsValuesAndText) {
  testing::TempDir dir;
  std::vector<std::uint16_t> gray(7 * 3);
  for (std::size_t i = 0; i < gray.size(); ++i) gray[i] = std::uint16_t(i * 3121 + 7);
  gray[5] = 65535;
  const std::vector<PngText> texts = {{"Description", "d = 0.5 + 2 * value"}, {"skinbank", "{\"scale\": 2}"}};
  write_png_gray16(dir / "m.png", 7, 3, gray, texts);
  EXPECT_FALSE(std::filesystem::exists(dir / "m.png.partial"));
  const Gray16Image back = read_png_gray16(dir / "m.png");
  EXPECT_EQ(back.width, 7u);
  EXPECT_EQ(back.height, 3u);
  EXPECT_EQ(back.gray, gray);
  EXPECT_EQ(back.texts, texts);
  EXPECT_THROW(write_png_gray16(dir / "bad.png", 7, 4, gray), InvalidInput);
  std::ofstream(dir / "not.png") << "hello";
  EXPECT_THROW(read_png_gray16(dir / "not.png"), FormatError);
  const std::vector<std::uint8_t> rgba(4 * 4, 255);
  write_png(dir / "rgba.png", 2, 2, rgba);
  EXPECT_THROW(read_png_gray16(dir / "rgba.png"), FormatError);
}

TEST(ObjTexcoords, TheTemplateHasOneCoordinatePerVertex) {
  const std::vector<TexCoord> uv = read_obj_vertex_texcoords(testing::data_path("canonical_face_model.obj"));
  ASSERT_EQ(uv.size(), 468u);
  for (const TexCoord& t : uv) {
    EXPECT_GE(t[0], 0.f);
    EXPECT_LE(t[0], 1.f);
    EXPECT_GE(t[1], 0.f);
    EXPECT_LE(t[1], 1.f);
  }
  // f 174/43 ... : vertex 174 has vt 43 of the file.
  std::ifstream in(testing::data_path("canonical_face_model.obj"));
  std::vector<TexCoord> vt;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("vt ", 0) == 0) {
      float u, v;
      std::sscanf(line.c_str(), "vt %f %f", &u, &v);
      vt.push_back({u, v});
    }
  EXPECT_EQ(uv[173], vt[42]);
}

TEST(ObjTexcoords, SeamsAndMissingCoordinatesAreErrors) {
  testing::TempDir dir;
  std::ofstream(dir / "seam.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
                                     "f 1/1 2/2 3/3\nf 2/4 4/4 3/3\n";
  try {
    read_obj_vertex_texcoords(dir / "seam.obj");
    ADD_FAILURE() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("line 10"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("seam"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "plain.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  EXPECT_THROW(read_obj_vertex_texcoords(dir / "plain.obj"), FormatError);
}

TEST(ExrFloat, RoundTripsValuesAndAttributes) {
  testing::TempDir dir;
  std::vector<float> values(5 * 4);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = float(i) * 1.25e-7f - 3e-6f;
  const std::vector<ExrAttribute> attributes = {{"skinbank", "{\"units\": \"scan\"}"}};
  write_exr_float(dir / "m.exr", 5, 4, values, attributes);
  const ExrFloatImage back = read_exr_float(dir / "m.exr");
  EXPECT_EQ(back.width, 5u);
  EXPECT_EQ(back.height, 4u);
  EXPECT_EQ(back.values, values);
  bool found = false;
  for (const auto& a : back.attributes) found = found || a == attributes[0];
  EXPECT_TRUE(found);
  EXPECT_THROW(write_exr_float(dir / "bad.exr", 5, 5, values), InvalidInput);
  std::ofstream(dir / "not.exr") << "hello";
  EXPECT_THROW(read_exr_float(dir / "not.exr"), FormatError);
}

TEST(IgnoredAttributes, ReadersNameWhatTheyDoNotKeep) {
  testing::TempDir dir;
  std::ofstream(dir / "c.ply")
      << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\n"
         "element face 1\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n"
         "element material 2\nproperty uchar red\nend_header\n"
         "0 0 0 0 0 1 255 0 0\n1 0 0 0 0 1 0 255 0\n0 1 0 0 0 1 0 0 255\n"
         "3 0 1 2 6 0 0 1 0 0 1\n1\n2\n";
  const Mesh m = read_mesh(dir / "c.ply");  // positions and the face still read
  ASSERT_EQ(m.faces.size(), 1u);
  const auto reader = MeshReader::open(dir / "c.ply");
  const std::vector<std::string> expected = {"vertex properties nx, ny, nz, red, green, blue",
                                             "face properties texcoord", "element material (2)"};
  EXPECT_EQ(reader->info().ignored, expected);
  EXPECT_EQ(
      ignored_attributes_message(reader->info()),
      (dir / "c.ply").string() + ": not kept: " + expected[0] + "; " + expected[1] + "; " + expected[2]);
  const auto obj = MeshReader::open(testing::data_path("canonical_face_model.obj"));
  EXPECT_EQ(obj->info().ignored, std::vector<std::string>{"468 texture coordinates (vt)"});
  const auto plain = MeshReader::open(testing::data_path("facefuns/f26.ply"));
  EXPECT_TRUE(plain->info().ignored.empty());
  EXPECT_EQ(ignored_attributes_message(plain->info()), "");
}

}  // namespace
}  // namespace skinbank::stream
