// Scan attributes end to end through the skinbank command: a coloured PLY (8-bit RGB and normals,
// float RGBA and texture coordinates per vertex) and a textured OBJ (vt per corner, texture in its
// material library) are added and reconstituted with identical attributes; a transfer carries the
// skin's colours with normals recomputed on the new shape; what add cannot keep is named once.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "compute/vertex_normals.h"
#include "stream/mesh_reader.h"
#include "tests/common/attribute_layouts.h"
#include "tests/common/attributed_meshes.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using stream::AttributeLayout;
using stream::ColourType;
using stream::TexCoordKind;
using testing::AttributedMesh;
using testing::layout_of;
using testing::Outcome;
using testing::q;
using testing::run;

// The scans: f26 with 8-bit RGB colours and normals, and a float `quality` add does not keep
// (written by hand, binary); f18 with float RGBA and s, t and a texture (PLY); m56 as OBJ with vt per
// corner and normals (vn, not kept), its texture in skin.mtl.
const AttributeLayout kRgb = layout_of(ColourType::UInt8, 3, true, TexCoordKind::None);
const AttributeLayout kRgba = layout_of(ColourType::Float32, 4, false, TexCoordKind::PerVertex, "f18.png");
const AttributeLayout kCorners =
    layout_of(ColourType::None, 0, true, TexCoordKind::PerCorner, "m56 skin.png");

AttributedMesh scan(const char* file, const AttributeLayout& l) {
  return testing::with_attributes(stream::read_mesh(testing::data_path(file)), l);
}

void write_rgb_with_quality(const std::filesystem::path& path, const AttributedMesh& a) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\nelement vertex " << a.mesh.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty float quality\n"
         "property float nx\nproperty float ny\nproperty float nz\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face "
      << a.mesh.faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i) {
    const Vec3f& p = a.mesh.vertices[i];
    const Vec3f& n = a.vertex.normals[i];
    const float values[7] = {p.x, p.y, p.z, 0.5f, n.x, n.y, n.z};
    out.write(reinterpret_cast<const char*>(values), sizeof values);
    out.write(reinterpret_cast<const char*>(&a.vertex.colour_u8[3 * i]), 3);
  }
  for (const Tri& t : a.mesh.faces) {
    const char three = 3;
    out.write(&three, 1);
    out.write(reinterpret_cast<const char*>(t.data()), 12);
  }
}

std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class ScanAttributes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    bank_ = dir_->path() / "bank.h5";
    ASSERT_TRUE(
        testing::shared_fixture("bank-scan-attributes", dir_->path(), [](const std::filesystem::path& into) {
          write_rgb_with_quality(into / "f26c.ply", scan("facefuns/f26.ply", kRgb));
          testing::write_attributed(into / "f18f.ply", scan("facefuns/f18.ply", kRgba));
          testing::write_attributed(into / "m56t.obj", scan("facefuns/m56.ply", kCorners));
          for (const char* file : {"f26c.ply", "f18f.ply", "m56t.obj"}) {
            const Outcome r = run("add " + q(into / "bank.h5") + " " + q(into / file));
            std::ofstream(into / (std::string(file) + ".out")) << r.out;
            if (r.code != 0) {
              ADD_FAILURE() << "add " << file << ":\n" << r.out;
              return false;
            }
          }
          return true;
        }));
  }
  static void TearDownTestSuite() { delete dir_; }
  //! The subject's own round trip: every attribute as the scan had it, every face, as many vertices
  //! (their positions are reconstituted, equal to about 1e-7 of the diagonal, not bit for bit).
  static void expect_round_trip(const AttributedMesh& got, const AttributedMesh& want) {
    testing::expect_same_attributes(got, want, false);
    EXPECT_TRUE(testing::same_bytes(got.mesh.faces, want.mesh.faces));
    ASSERT_EQ(got.mesh.vertices.size(), want.mesh.vertices.size());
    Box3f box;
    for (const Vec3f& p : want.mesh.vertices) box.add(p);
    float worst = 0;
    for (std::size_t i = 0; i < want.mesh.vertices.size(); ++i)
      worst = std::max(worst, norm(got.mesh.vertices[i] - want.mesh.vertices[i]));
    EXPECT_LT(worst, 1e-5f * box.diagonal());
  }
  static AttributedMesh reconstitute(const std::string& args, const std::string& out) {
    const Outcome r = run("reconstitute " + q(bank_) + " " + args + " -o " + q(dir_->path() / out));
    EXPECT_EQ(r.code, 0) << r.out;
    return testing::read_attributed(dir_->path() / out);
  }
  static testing::TempDir* dir_;
  static std::filesystem::path bank_;
};
testing::TempDir* ScanAttributes::dir_ = nullptr;
std::filesystem::path ScanAttributes::bank_;

TEST_F(ScanAttributes, AddNamesOnlyWhatItDoesNotKeep) {
  const std::string out = text_of(dir_->path() / "f26c.ply.out");
  // Made in the fixture's folder, so the file name differs from this copy's: match from "not kept".
  const auto at = out.find(": not kept: vertex properties quality\n");
  ASSERT_NE(at, std::string::npos) << out;
  EXPECT_EQ(out.find(": not kept:", at + 1), std::string::npos) << out;
  EXPECT_EQ(out.find("red"), std::string::npos) << out;
  EXPECT_EQ(text_of(dir_->path() / "f18f.ply.out").find("not kept"), std::string::npos);
  EXPECT_NE(text_of(dir_->path() / "m56t.obj.out").find(" normals (vn)\n"), std::string::npos)
      << text_of(dir_->path() / "m56t.obj.out");
  const Outcome v = run("verify " + q(bank_));
  EXPECT_EQ(v.code, 0) << v.out;
  const Outcome info = run("info " + q(bank_) + " f26c");
  EXPECT_NE(info.out.find("attributes: vertex colours (8-bit RGB), normals\n"), std::string::npos)
      << info.out;
  const Outcome textured = run("info " + q(bank_) + " m56t");
  EXPECT_NE(textured.out.find("attributes: texture coordinates per corner, texture m56 skin.png\n"),
            std::string::npos)
      << textured.out;
}

TEST_F(ScanAttributes, ColouredPlyRoundTripsExactly) {
  expect_round_trip(reconstitute("--skin f26c", "f26c.ply"), scan("facefuns/f26.ply", kRgb));
  expect_round_trip(reconstitute("--skin f18f", "f18f.ply"), scan("facefuns/f18.ply", kRgba));
  EXPECT_NE(text_of(dir_->path() / "f18f.ply").find("comment TextureFile f18.png\n"), std::string::npos);
}

TEST_F(ScanAttributes, TexturedObjRoundTripsExactly) {
  AttributedMesh want = scan("facefuns/m56.ply", kCorners);
  want.layout.normals = false;  // written as vn, which the OBJ reader does not read
  want.vertex.normals.clear();
  expect_round_trip(reconstitute("--skin m56t", "m56t.obj"), want);
  EXPECT_NE(text_of(dir_->path() / "m56t.mtl").find("map_Kd m56 skin.png"), std::string::npos);
  // The same corners in PLY (a texcoord list per face).
  const AttributedMesh ply = reconstitute("--skin m56t", "m56t.ply");
  EXPECT_EQ(ply.layout.texcoords, TexCoordKind::PerCorner);
  EXPECT_TRUE(testing::same_bytes(ply.corners, want.corners));
}

TEST_F(ScanAttributes, TransferCarriesTheSkinsColoursWithNewNormals) {
  const AttributedMesh skin = scan("facefuns/f26.ply", kRgb);
  for (const std::string& args :
       {std::string("--skin f26c --shape m56t"), std::string("--skin f26c --exaggerate 0.5")}) {
    SCOPED_TRACE(args);
    const AttributedMesh got = reconstitute(args, "t.ply");
    EXPECT_EQ(got.layout, kRgb);
    EXPECT_TRUE(testing::same_bytes(got.vertex.colour_u8, skin.vertex.colour_u8));
    ASSERT_EQ(got.mesh.vertices.size(), skin.mesh.vertices.size());
    // Normals of the new geometry, not the stored ones.
    const std::vector<Vec3f> normals = area_weighted_normals(got.mesh.vertices, got.mesh.faces);
    EXPECT_TRUE(testing::same_bytes(got.vertex.normals, normals));
    EXPECT_FALSE(testing::same_bytes(got.vertex.normals, skin.vertex.normals));
  }
  // The skin's texture coordinates go with it too.
  const AttributedMesh t = reconstitute("--skin m56t --shape f26c", "t.obj");
  EXPECT_TRUE(testing::same_bytes(t.corners, scan("facefuns/m56.ply", kCorners).corners));
}

}  // namespace
}  // namespace skinbank
