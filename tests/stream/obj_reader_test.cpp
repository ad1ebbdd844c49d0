#include <sys/stat.h>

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

// A material library is read only when it is a regular file beside the scan, of a bounded size; else
// the texture is left unnamed and the reason is in the warning, at once (a FIFO would block for ever,
// /dev/zero never end).
TEST(ObjReader, AMaterialLibraryIsReadOnlyWhenARegularSmallFileBesideTheScan) {
  TempDir dir;
  std::filesystem::create_directories(dir / "scan");
  write_bytes(dir / "scan" / "good.mtl", "newmtl skin\nmap_Kd skin.png\n");
  write_bytes(dir / "outside.mtl", "newmtl skin\nmap_Kd stolen.png\n");
  ASSERT_EQ(::mkfifo((dir / "scan" / "fifo.mtl").c_str(), 0644), 0);
  std::filesystem::create_symlink(dir / "outside.mtl", dir / "scan" / "link.mtl");
  write_bytes(dir / "scan" / "big.mtl", "newmtl skin\nmap_Kd big.png\n" + std::string(2 << 20, '#') + "\n");
  const auto texture_with = [&](const std::string& library, std::string& warning) {
    write_bytes(dir / "scan" / "a.obj",
                "mtllib " + library +
                    "\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl skin\n"
                    "f 1/1 2/2 3/3\n");
    const auto reader = MeshReader::open(dir / "scan" / "a.obj");
    warning = stream::ignored_attributes_message(reader->info(), stream::AttributeUse::Kept);
    return reader->info().attributes.texture;
  };
  std::string warning;
  EXPECT_EQ(texture_with("good.mtl", warning), "skin.png");
  EXPECT_EQ(warning, "");
  const std::pair<std::string, std::string> refused[] = {{"fifo.mtl", "not a regular file (a FIFO)"},
                                                         {"/dev/zero", "not beside the scan"},
                                                         {"../outside.mtl", "not beside the scan"},
                                                         {"link.mtl", "not beside the scan"},
                                                         {"/etc/passwd", "not beside the scan"},
                                                         {"big.mtl", "larger than"},
                                                         {"missing.mtl", "no such file"}};
  for (const auto& [library, why] : refused) {
    SCOPED_TRACE(library);
    EXPECT_EQ(texture_with(library, warning), "");
    EXPECT_NE(warning.find(why), std::string::npos) << warning;
  }
}

}  // namespace
}  // namespace skinbank::testing
