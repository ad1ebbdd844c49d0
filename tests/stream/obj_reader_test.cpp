#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"
#include "tests/stream/mesh_test_util.h"

namespace skinbank::testing {
namespace {

using stream::MeshReader;

TEST(ObjReader, BunnyHasDocumentedCounts) {
  auto reader = MeshReader::open(data_path("stanford-bunny.obj"));
  EXPECT_EQ(reader->info().format, stream::MeshFormat::Obj);
  EXPECT_EQ(reader->info().vertex_count, 35947u);
  EXPECT_EQ(reader->info().face_records, 69451u);
  const Mesh m = read_chunked(*reader, 65536);
  EXPECT_EQ(m.vertices.size(), 35947u);
  EXPECT_EQ(m.faces.size(), 69451u);
}

TEST(ObjReader, TemplateWithUvCornersHasDocumentedCounts) {
  const Mesh m = stream::read_mesh(data_path("canonical_face_model.obj"));
  EXPECT_EQ(m.vertices.size(), 468u);
  EXPECT_EQ(m.faces.size(), 898u);
  // First face line is "f 174/43 156/119 134/220".
  EXPECT_EQ(m.faces[0], (Tri{173, 155, 133}));
}

TEST(ObjReader, OddChunkSizesGiveTheSameMesh) {
  const Mesh whole = read_chunked(data_path("stanford-bunny.obj"), 1 << 20);
  for (std::size_t chunk : {std::size_t(1), std::size_t(7), std::size_t(4096)}) {
    SCOPED_TRACE(chunk);
    expect_same_mesh(read_chunked(data_path("stanford-bunny.obj"), chunk), whole);
  }
}

TEST(ObjReader, AllCornerFormsNegativeIndicesPolygonsAndIgnoredStatements) {
  TempDir dir;
  write_bytes(dir / "a.obj",
              "# comment\nmtllib x.mtl\no thing\ng group\n"
              "v 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv\t0 1 0 0.5 0.5 0.5\r\n"
              "vt 0 0\nvn 0 0 1\nvp 0.1\ns off\nusemtl m\n"
              "f 1 2 3 # trailing comment\nf 1/1 3/1 4/1\nf 1//1 2//1 3//1\nf 1/1/1 2/1/1 3/1/1 4/1/1\n"
              "f -4 -3 -2\n"
              "v 2 2 2\n"
              "f -1 -2 -3\n"
              "l 1 2\np 1\n");
  const Mesh m = read_chunked(dir / "a.obj", 2);
  EXPECT_EQ(m.vertices, (std::vector<Vec3f>{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 2, 2}}));
  EXPECT_EQ(m.faces,
            (std::vector<Tri>{{0, 1, 2}, {0, 2, 3}, {0, 1, 2}, {0, 1, 2}, {0, 2, 3}, {0, 1, 2}, {4, 3, 2}}));
}

TEST(ObjReader, FileWithoutFinalNewline) {
  TempDir dir;
  write_bytes(dir / "b.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3");
  const Mesh m = stream::read_mesh(dir / "b.obj");
  EXPECT_EQ(m.vertices.size(), 3u);
  EXPECT_EQ(m.faces, (std::vector<Tri>{{0, 1, 2}}));
}

}  // namespace
}  // namespace skinbank::testing
