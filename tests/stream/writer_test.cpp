#include <unistd.h>

#include "stream/file_hash.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/test_data.h"
#include "tests/stream/mesh_test_util.h"

namespace skinbank::testing {
namespace {

using stream::MeshWriter;

TEST(MeshWriter, PlyAndObjRoundTripsOfRealMeshesAreExact) {
  TempDir dir;
  for (const char* src : {"facefuns/f46.ply", "stanford-bunny.obj", "igea.ply"}) {
    const Mesh ref = stream::read_mesh(data_path(src));
    for (const char* ext : {".ply", ".obj"}) {
      SCOPED_TRACE(std::string(src) + " -> " + ext);
      const auto out = dir / (std::string("out") + ext);
      stream::write_mesh(out, ref);
      EXPECT_FALSE(std::filesystem::exists(out.string() + ".partial"));
      expect_same_mesh(read_chunked(out, 4096), ref);
    }
  }
}

TEST(MeshWriter, ChunkedWritesMatchOneShotWrite) {
  TempDir dir;
  const Mesh ref = grid(20, 15);
  for (const char* ext : {".ply", ".obj", ".stl"}) {
    const auto whole = dir / (std::string("whole") + ext), parts = dir / (std::string("parts") + ext);
    stream::write_mesh(whole, ref);
    auto w = MeshWriter::open(parts, ref.vertices.size(), ref.faces.size());
    for (std::size_t i = 0; i < ref.vertices.size(); i += 7)
      w->write_vertices(
          std::span(ref.vertices).subspan(i, std::min<std::size_t>(7, ref.vertices.size() - i)));
    for (std::size_t i = 0; i < ref.faces.size(); i += 5)
      w->write_triangles(std::span(ref.faces).subspan(i, std::min<std::size_t>(5, ref.faces.size() - i)));
    w->finish();
    EXPECT_EQ(file_bytes(whole), file_bytes(parts)) << ext;
  }
}

TEST(MeshWriter, PlyHeaderHasDocumentedLayout) {
  TempDir dir;
  stream::write_mesh(dir / "o.ply", octahedron());
  const std::string bytes = file_bytes(dir / "o.ply");
  EXPECT_NE(bytes.find("format binary_little_endian 1.0\n"), std::string::npos);
  EXPECT_NE(bytes.find("element vertex 6\nproperty float x\nproperty float y\nproperty float z\n"),
            std::string::npos);
  EXPECT_NE(bytes.find("element face 8\nproperty list uchar uint vertex_indices\nend_header\n"),
            std::string::npos);
  const std::size_t header = bytes.find("end_header\n") + 11;
  EXPECT_EQ(bytes.size(), header + 6 * 12 + 8 * 13);
}

TEST(MeshWriter, WithoutFinishNothingIsLeftBehind) {
  TempDir dir;
  for (const char* name : {"x.ply", "x.obj", "x.stl"}) {
    {
      auto w = MeshWriter::open(dir / name, 6, 8);
      EXPECT_TRUE(std::filesystem::exists(dir / (std::string(name) + ".partial")));
      w->write_vertices(octahedron().vertices);
    }
    EXPECT_FALSE(std::filesystem::exists(dir / name));
    EXPECT_FALSE(std::filesystem::exists(dir / (std::string(name) + ".partial")));
  }
}

TEST(MeshWriter, CountMismatchAndBadIndicesAreInvalidInput) {
  TempDir dir;
  const Mesh m = octahedron();
  {
    auto w = MeshWriter::open(dir / "a.ply", 6, 9);
    w->write_vertices(m.vertices);
    w->write_triangles(m.faces);
    EXPECT_THROW(w->finish(), InvalidInput);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "a.ply"));
  {
    auto w = MeshWriter::open(dir / "b.obj", 6, 1);
    w->write_vertices(m.vertices);
    const Tri bad[] = {{0, 1, 6}};
    EXPECT_THROW(w->write_triangles(bad), InvalidInput);
  }
  {
    auto w = MeshWriter::open(dir / "c.stl", 5, 0);
    EXPECT_THROW(w->write_vertices(m.vertices), InvalidInput);  // more than declared
  }
  {
    auto w = MeshWriter::open(dir / "d.ply", 6, 8);
    EXPECT_THROW(w->write_triangles(m.faces), InvalidInput);  // before the vertices
  }
  {
    auto w = MeshWriter::open(dir / "e.ply", 1, 0);
    const Vec3f nan[] = {{0, NAN, 0}};
    EXPECT_THROW(w->write_vertices(nan), InvalidInput);
  }
  EXPECT_THROW(MeshWriter::open(dir / "f.off", 1, 0), InvalidInput);
}

TEST(MeshWriter, UncreatableFileIsFormatErrorNamingIt) {
  TempDir dir;
  const auto path = dir / "no-such-dir" / "m.ply";
  expect_format_error([&] { stream::write_mesh(path, octahedron()); }, path);
}

TEST(MeshWriter, DiskFullIsFormatErrorNamingTheFile) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  TempDir dir;
  // The partial file is a link to /dev/full, where every write fails with ENOSPC.
  for (const char* name : {"full.ply", "full.obj", "full.stl"}) {
    const auto path = dir / name;
    std::filesystem::create_symlink("/dev/full", path.string() + ".partial");
    expect_format_error([&] { stream::write_mesh(path, grid(50, 50)); }, path);
    EXPECT_FALSE(std::filesystem::exists(path));
  }
}

TEST(FileHash, MatchesStreamingHasherAndChangesWithContent) {
  TempDir dir;
  std::string bytes(3 * (1 << 20) + 12345, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = char((i * 2654435761u) >> 13);
  write_bytes(dir / "a.bin", bytes);
  const std::string h = stream::hash_file(dir / "a.bin");
  ASSERT_EQ(h.size(), 8 + 16);
  EXPECT_EQ(h.substr(0, 8), "xxh3-64:");
  EXPECT_EQ(h.find_first_not_of("0123456789abcdef", 8), std::string::npos);
  stream::StreamingHasher hasher;
  const auto* p = reinterpret_cast<const std::byte*>(bytes.data());
  for (std::size_t i = 0; i < bytes.size(); i += 100003)
    hasher.update(std::span(p + i, std::min<std::size_t>(100003, bytes.size() - i)));
  EXPECT_EQ(hasher.digest(), h);
  bytes[bytes.size() / 2] ^= 1;
  write_bytes(dir / "b.bin", bytes);
  EXPECT_NE(stream::hash_file(dir / "b.bin"), h);
}

TEST(FileHash, KnownValueOfEmptyInput) {
  // XXH3_64bits of zero bytes, from the xxHash reference (also `xxhsum -H3 /dev/null`).
  TempDir dir;
  write_bytes(dir / "empty", "");
  EXPECT_EQ(stream::hash_file(dir / "empty"), "xxh3-64:2d06800538d394c2");
  EXPECT_THROW(stream::hash_file(dir / "missing"), FormatError);
}

}  // namespace
}  // namespace skinbank::testing
