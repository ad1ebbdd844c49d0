// A coloured, textured OBJ scan (float RGB on its v lines, texture coordinates shared per vertex, a
// material library naming a PNG beside it) through add and reconstitute: the output carries the
// colours, as many vt as the scan and the image itself beside it (copied, linked, or left out on
// request); an image changed since add is refused and leaves no output.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "stream/mesh_reader.h"
#include "stream/png_writer.h"
#include "tests/common/attribute_layouts.h"
#include "tests/common/attributed_meshes.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using stream::ColourType;
using stream::TexCoordKind;
using testing::AttributedMesh;
using testing::Outcome;
using testing::q;
using testing::run;

std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t lines_starting(const std::filesystem::path& p, const std::string& prefix) {
  std::ifstream in(p);
  std::size_t n = 0;
  for (std::string line; std::getline(in, line);) n += line.rfind(prefix, 0) == 0;
  return n;
}

//! A 64 x 64 RGBA image whose pixels depend on `seed`.
void write_texture(const std::filesystem::path& path, std::uint8_t seed) {
  std::vector<std::uint8_t> rgba(64 * 64 * 4);
  for (std::size_t i = 0; i < rgba.size(); ++i) rgba[i] = std::uint8_t(i * 7 + seed);
  stream::write_png(path, 64, 64, rgba);
}

class TextureOutput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    scans_ = dir_->path() / "scans";
    std::filesystem::create_directories(scans_);
    // f26 with float colours and one texture coordinate per vertex, given at every corner (as a
    // texture unwrap without seams has them); the writer shares them per vertex.
    AttributedMesh a = testing::with_attributes(
        stream::read_mesh(testing::data_path("facefuns/f26.ply")),
        testing::layout_of(ColourType::Float32, 3, false, TexCoordKind::PerVertex, "f26_tex_0.png"));
    a.layout.texcoords = TexCoordKind::PerCorner;
    for (const Tri& t : a.mesh.faces) {
      stream::CornerTexCoords c;
      for (int i = 0; i < 3; ++i) {
        c[2 * i] = a.vertex.texcoords[t[i]][0];
        c[2 * i + 1] = a.vertex.texcoords[t[i]][1];
      }
      a.corners.push_back(c);
    }
    a.vertex.texcoords.clear();
    testing::write_attributed(scans_ / "f26_tex.obj", a);
    write_texture(scans_ / "f26_tex_0.png", 1);
    *want_ = a;
    const Outcome r =
        run("add " + q(dir_->path() / "bank.h5") + " " + q(scans_ / "f26_tex.obj") + " --id f26");
    ASSERT_EQ(r.code, 0) << r.out;
  }
  static void TearDownTestSuite() { delete dir_; }

  static Outcome reconstitute(const std::string& args, const std::filesystem::path& out) {
    std::filesystem::create_directories(out.parent_path());
    return run("reconstitute " + q(dir_->path() / "bank.h5") + " --skin f26 " + args + " -o " + q(out));
  }

  // The parts of the one test below (each ctest process makes the fixture again, and an add is most
  // of this test's time).
  static void copied_beside_with_colours_and_shared_texcoords();
  static void linked_or_none_on_request();
  static void another_image_of_that_name_is_left_alone();
  static void changed_image_refused_and_nothing_written();

  static testing::TempDir* dir_;
  static std::filesystem::path scans_;
  static AttributedMesh* want_;
};
testing::TempDir* TextureOutput::dir_ = nullptr;
std::filesystem::path TextureOutput::scans_;
AttributedMesh* TextureOutput::want_ = new AttributedMesh;

void TextureOutput::copied_beside_with_colours_and_shared_texcoords() {
  const std::filesystem::path out = dir_->path() / "copy" / "face.obj";
  const Outcome r = reconstitute("", out);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::filesystem::path image = out.parent_path() / "f26_tex_0.png";
  ASSERT_TRUE(std::filesystem::is_regular_file(std::filesystem::symlink_status(image)));
  EXPECT_EQ(text_of(image), text_of(scans_ / "f26_tex_0.png"));
  EXPECT_NE(text_of(out.parent_path() / "face.mtl").find("map_Kd f26_tex_0.png\n"), std::string::npos);
  // As many vt as the scan has (one per vertex), not one per corner.
  EXPECT_EQ(lines_starting(out, "vt "), lines_starting(scans_ / "f26_tex.obj", "vt "));
  EXPECT_EQ(lines_starting(out, "vt "), want_->mesh.vertices.size());
  const AttributedMesh got = testing::read_attributed(out);
  EXPECT_EQ(got.layout, want_->layout);
  EXPECT_TRUE(testing::same_bytes(got.vertex.colour_f32, want_->vertex.colour_f32));
  EXPECT_TRUE(testing::same_bytes(got.corners, want_->corners));
  // PLY names the image in its header and gets it too.
  const std::filesystem::path ply = dir_->path() / "ply" / "face.ply";
  ASSERT_EQ(reconstitute("", ply).code, 0);
  EXPECT_NE(text_of(ply).find("comment TextureFile f26_tex_0.png\n"), std::string::npos);
  EXPECT_EQ(text_of(ply.parent_path() / "f26_tex_0.png"), text_of(scans_ / "f26_tex_0.png"));
}

void TextureOutput::another_image_of_that_name_is_left_alone() {
  // An image of the same name beside the output (another scan's) is not replaced: this output's
  // material names its own copy, under the output's name.
  const std::filesystem::path out = dir_->path() / "shared" / "face.obj";
  std::filesystem::create_directories(out.parent_path());
  write_texture(out.parent_path() / "f26_tex_0.png", 7);
  const std::string other = text_of(out.parent_path() / "f26_tex_0.png");
  ASSERT_EQ(reconstitute("", out).code, 0);
  EXPECT_EQ(text_of(out.parent_path() / "f26_tex_0.png"), other);
  EXPECT_NE(text_of(out.parent_path() / "face.mtl").find("map_Kd face_f26_tex_0.png\n"), std::string::npos);
  EXPECT_EQ(text_of(out.parent_path() / "face_f26_tex_0.png"), text_of(scans_ / "f26_tex_0.png"));
  // The same image of that name is used as it is.
  const std::filesystem::path again = dir_->path() / "copy" / "again.obj";
  ASSERT_EQ(reconstitute("", again).code, 0);
  EXPECT_NE(text_of(again.parent_path() / "again.mtl").find("map_Kd f26_tex_0.png\n"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(again.parent_path() / "again_f26_tex_0.png"));
}

void TextureOutput::linked_or_none_on_request() {
  const std::filesystem::path linked = dir_->path() / "link" / "face.obj";
  ASSERT_EQ(reconstitute("--texture link", linked).code, 0);
  const std::filesystem::path image = linked.parent_path() / "f26_tex_0.png";
  ASSERT_TRUE(std::filesystem::is_symlink(image));
  EXPECT_TRUE(std::filesystem::equivalent(image, scans_ / "f26_tex_0.png"));

  const std::filesystem::path none = dir_->path() / "none" / "face.obj";
  ASSERT_EQ(reconstitute("--texture none", none).code, 0);
  EXPECT_FALSE(std::filesystem::exists(none.parent_path() / "f26_tex_0.png"));
  EXPECT_FALSE(std::filesystem::exists(none.parent_path() / "face.mtl"));
  EXPECT_EQ(text_of(none).find("mtllib"), std::string::npos);
  EXPECT_EQ(lines_starting(none, "vt "), want_->mesh.vertices.size());  // the coordinates stay

  // Beside the scan: the image there is the scan's own, left as it is.
  const std::filesystem::path beside = scans_ / "back.obj";
  ASSERT_EQ(reconstitute("", beside).code, 0);
  EXPECT_TRUE(std::filesystem::is_regular_file(std::filesystem::symlink_status(scans_ / "f26_tex_0.png")));
  EXPECT_FALSE(std::filesystem::exists(scans_ / "f26_tex_0.png.partial"));
}

void TextureOutput::changed_image_refused_and_nothing_written() {
  const std::filesystem::path image = scans_ / "f26_tex_0.png", kept = scans_ / "kept.png";
  std::filesystem::rename(image, kept);
  write_texture(image, 2);
  const std::filesystem::path out = dir_->path() / "changed" / "face.obj";
  const Outcome changed = reconstitute("", out);
  EXPECT_EQ(changed.code, 1) << changed.out;
  EXPECT_NE(changed.out.find("f26_tex_0.png: the texture image of "), std::string::npos) << changed.out;
  EXPECT_NE(changed.out.find("has changed since its scan was added"), std::string::npos) << changed.out;
  EXPECT_TRUE(std::filesystem::is_empty(out.parent_path()));
  // Gone, or replaced by something that is not a file: named.
  std::filesystem::remove(image);
  std::filesystem::create_directory(image);
  const Outcome dir = reconstitute("", out);
  EXPECT_EQ(dir.code, 1) << dir.out;
  EXPECT_NE(dir.out.find("f26_tex_0.png: not a regular file"), std::string::npos) << dir.out;
  EXPECT_TRUE(std::filesystem::is_empty(out.parent_path()));
  // Without the image the output can still be made, naming none.
  EXPECT_EQ(reconstitute("--texture none", out).code, 0);
  std::filesystem::remove(image);
  std::filesystem::rename(kept, image);
  EXPECT_EQ(reconstitute("", out).code, 0);
}

TEST_F(TextureOutput, TheImageGoesBesideEveryOutputAsAskedAndAChangedOneIsRefused) {
  {
    SCOPED_TRACE("copied");
    copied_beside_with_colours_and_shared_texcoords();
  }
  {
    SCOPED_TRACE("another image of that name");
    another_image_of_that_name_is_left_alone();
  }
  {
    SCOPED_TRACE("linked or none");
    linked_or_none_on_request();
  }
  {
    SCOPED_TRACE("changed");
    changed_image_refused_and_nothing_written();
  }
}

}  // namespace
}  // namespace skinbank
