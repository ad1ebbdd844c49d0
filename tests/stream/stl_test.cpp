#include <algorithm>
#include <cstring>

#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/test_data.h"
#include "tests/stream/mesh_test_util.h"

namespace skinbank::testing {
namespace {

using stream::MeshReader;

std::string ascii_stl(const Mesh& m, const std::string& name = "test") {
  std::string s = "solid " + name + "\n";
  char buf[160];
  for (const Tri& t : m.faces) {
    s += "  facet normal 0 0 0\n    outer loop\n";
    for (std::uint32_t i : t) {
      std::snprintf(buf, sizeof buf, "      vertex %.9g %.9g %.9g\n", m.vertices[i].x, m.vertices[i].y,
                    m.vertices[i].z);
      s += buf;
    }
    s += "    endloop\n  endfacet\n";
  }
  return s + "endsolid " + name + "\n";
}

TEST(StlReader, AsciiIsWeldedInFirstOccurrenceOrder) {
  TempDir dir;
  const Mesh ref = octahedron();
  write_bytes(dir / "a.stl", ascii_stl(ref));
  auto reader = MeshReader::open(dir / "a.stl");
  EXPECT_EQ(reader->info().vertex_count, 6u);
  EXPECT_EQ(reader->info().face_records, 8u);
  const Mesh m = read_chunked(*reader, 3);
  // First occurrence order: 0 2 4 1 3 5 of the original.
  const std::uint32_t order[] = {0, 2, 4, 1, 3, 5};
  ASSERT_EQ(m.vertices.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(m.vertices[i], ref.vertices[order[i]]);
  ASSERT_EQ(m.faces.size(), ref.faces.size());
  for (std::size_t f = 0; f < m.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(m.vertices[m.faces[f][k]], ref.vertices[ref.faces[f][k]]);
}

TEST(StlReader, NegativeZeroWeldsWithZero) {
  TempDir dir;
  write_bytes(
      dir / "z.stl",
      "solid z\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
      "facet normal 0 0 1\nouter loop\nvertex -0 0 -0.0\nvertex 0 1 0\nvertex -1 0 0\nendloop\nendfacet\n"
      "endsolid z\n");
  const Mesh m = stream::read_mesh(dir / "z.stl");
  EXPECT_EQ(m.vertices.size(), 4u);
  EXPECT_EQ(m.faces, (std::vector<Tri>{{0, 1, 2}, {0, 2, 3}}));
}

TEST(StlReader, AsciiWithSeveralSolidsReadsThemAll) {
  TempDir dir;
  const Mesh ref = octahedron();
  write_bytes(dir / "two.stl", ascii_stl(ref, "first part") + ascii_stl(ref, "second"));
  const Mesh m = stream::read_mesh(dir / "two.stl");
  EXPECT_EQ(m.vertices.size(), 6u);
  EXPECT_EQ(m.faces.size(), 16u);
  write_bytes(dir / "junk.stl", ascii_stl(ref) + "garbage\n");
  expect_format_error([&] { stream::read_mesh(dir / "junk.stl"); }, dir / "junk.stl");
}

TEST(StlReader, BinaryRoundTripOfRealMeshKeepsCornerPositions) {
  TempDir dir;
  const Mesh ref = stream::read_mesh(data_path("stanford-bunny.obj"));
  stream::write_mesh(dir / "bunny.stl", ref);
  EXPECT_EQ(std::filesystem::file_size(dir / "bunny.stl"), 84 + 50 * ref.faces.size());
  const Mesh m = read_chunked(dir / "bunny.stl", 4096);
  ASSERT_EQ(m.faces.size(), ref.faces.size());
  EXPECT_LE(m.vertices.size(), ref.vertices.size());
  for (std::size_t f = 0; f < m.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(m.vertices[m.faces[f][k]], ref.vertices[ref.faces[f][k]]) << f;
}

TEST(StlReader, BinaryRoundTripOfDistinctVerticesIsExact) {
  TempDir dir;
  const Mesh ref = grid(13, 9);
  stream::write_mesh(dir / "g.stl", ref);
  // All positions are distinct, so welding finds every vertex again (renumbered in first-use order)
  // and every triangle's corners are the original positions.
  const Mesh m = read_chunked(dir / "g.stl", 7);
  ASSERT_EQ(m.vertices.size(), ref.vertices.size());
  ASSERT_EQ(m.faces.size(), ref.faces.size());
  std::vector<bool> used(m.vertices.size(), false);
  for (std::size_t f = 0; f < m.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(m.vertices[m.faces[f][k]], ref.vertices[ref.faces[f][k]]) << f;
      used[m.faces[f][k]] = true;
    }
  EXPECT_EQ(std::count(used.begin(), used.end(), true), std::ptrdiff_t(m.vertices.size()));
}

TEST(StlReader, BinaryWhoseHeaderStartsWithSolidIsStillBinary) {
  TempDir dir;
  const Mesh ref = octahedron();
  stream::write_mesh(dir / "o.stl", ref);
  std::string bytes = file_bytes(dir / "o.stl");
  std::memcpy(bytes.data(), "solid pretending to be ascii", 28);
  write_bytes(dir / "o.stl", bytes);
  const Mesh m = stream::read_mesh(dir / "o.stl");
  EXPECT_EQ(m.vertices.size(), 6u);
  EXPECT_EQ(m.faces.size(), 8u);
}

TEST(StlReader, OddChunkSizesGiveTheSameMesh) {
  TempDir dir;
  stream::write_mesh(dir / "f.stl", stream::read_mesh(data_path("facefuns/f18.ply")));
  const Mesh whole = read_chunked(dir / "f.stl", 1 << 20);
  EXPECT_EQ(whole.faces.size(), 59697u);
  for (std::size_t chunk : {std::size_t(1), std::size_t(7), std::size_t(4096)})
    expect_same_mesh(read_chunked(dir / "f.stl", chunk), whole);
}

}  // namespace
}  // namespace skinbank::testing
