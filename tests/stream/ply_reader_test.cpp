#include <chrono>
#include <cstdio>
#include <map>

#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"
#include "tests/stream/mesh_test_util.h"

namespace skinbank::testing {
namespace {

using stream::MeshReader;

//! Number of undirected edges used by more than two triangles, or by two in the same direction.
std::size_t orientation_violations(const std::vector<Tri>& faces) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::pair<int, int>> uses;  // (a<b) -> (a->b, b->a)
  for (const Tri& t : faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      auto& u = uses[{std::min(a, b), std::max(a, b)}];
      (a < b ? u.first : u.second) += 1;
    }
  std::size_t bad = 0;
  for (const auto& [edge, u] : uses)
    if (u.first + u.second > 2 || u.first > 1 || u.second > 1) ++bad;
  return bad;
}

TEST(PlyReader, IgeaTristripsDecodeToDocumentedCounts) {
  const auto path = data_path("igea.ply");
  auto reader = MeshReader::open(path);
  EXPECT_EQ(reader->info().vertex_count, 134345u);
  EXPECT_EQ(reader->info().face_records, 1u);  // one tristrips record
  const auto t0 = std::chrono::steady_clock::now();
  const Mesh m = read_chunked(*reader, 65536);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("igea.ply: %zu vertices, %zu triangles read in %.1f ms (chunk 65536)\n", m.vertices.size(),
              m.faces.size(), ms);
  RecordProperty("igea_read_ms", std::to_string(ms));
  EXPECT_EQ(m.vertices.size(), 134345u);
  EXPECT_EQ(m.faces.size(), 268686u);
  for (const Tri& t : m.faces) {
    ASSERT_LT(t[0], m.vertices.size());
    ASSERT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
  }
  // Alternating strip orientation must give a consistently oriented surface.
  EXPECT_EQ(orientation_violations(m.faces), 0u);
}

TEST(PlyReader, FacefunsFacesHaveDocumentedCountsAndSharedConnectivity) {
  std::vector<Tri> first;
  for (const char* name :
       {"f18", "f26", "f36", "f46", "f56", "f66", "m18", "m26", "m36", "m46", "m56", "m66"}) {
    const Mesh m = read_chunked(data_path(std::string("facefuns/") + name + ".ply"), 1 << 20);
    EXPECT_EQ(m.vertices.size(), 30204u) << name;
    EXPECT_EQ(m.faces.size(), 59697u) << name;
    if (first.empty())
      first = m.faces;
    else
      EXPECT_EQ(m.faces, first) << name;
  }
}

TEST(PlyReader, OddChunkSizesGiveTheSameMesh) {
  for (const char* name : {"igea.ply", "facefuns/f18.ply"}) {
    const Mesh whole = read_chunked(data_path(name), 1 << 22);
    for (std::size_t chunk : {std::size_t(1), std::size_t(7), std::size_t(4096)}) {
      SCOPED_TRACE(std::string(name) + " chunk " + std::to_string(chunk));
      expect_same_mesh(read_chunked(data_path(name), chunk), whole);
    }
  }
}

TEST(PlyReader, ReadTrianglesReturnsAtLeastTheRequestedCountExceptAtTheEnd) {
  auto reader = MeshReader::open(data_path("igea.ply"));
  std::vector<Tri> out;
  std::size_t total = 0;
  for (std::size_t n; (n = reader->read_triangles(out, 1000)) > 0;) {
    total += n;
    if (total < 268686u) {
      EXPECT_EQ(n, 1000u);  // a strip pauses exactly at the budget
    }
  }
  EXPECT_EQ(total, 268686u);
  EXPECT_EQ(out.size(), total);
}

TEST(PlyReader, RewindRestartsEachPassIndependently) {
  auto reader = MeshReader::open(data_path("facefuns/m36.ply"));
  std::vector<Vec3f> a(100), b(100);
  ASSERT_EQ(reader->read_vertices(a), 100u);
  std::vector<Tri> t1, t2;
  reader->read_triangles(t1, 50);
  reader->rewind_vertices();
  ASSERT_EQ(reader->read_vertices(b), 100u);
  EXPECT_EQ(a, b);
  reader->rewind_triangles();
  reader->read_triangles(t2, 50);
  EXPECT_EQ(t1, t2);
}

std::string ascii_octahedron_ply(const Mesh& m) {
  std::string s =
      "ply\r\nformat ascii 1.0\r\ncomment made by a test\r\nelement vertex 6\r\n"
      "property float x\r\nproperty float y\r\nproperty float z\r\nelement face 8\r\n"
      "property list uchar int vertex_indices\r\nend_header\r\n";
  char line[128];
  for (const Vec3f& v : m.vertices) {
    std::snprintf(line, sizeof line, "%.9g %.9g   %.9g\r\n", v.x, v.y, v.z);
    s += line;
  }
  for (const Tri& t : m.faces) {
    std::snprintf(line, sizeof line, "3 %u\t%u %u\r\n", t[0], t[1], t[2]);
    s += line;
  }
  return s;
}

TEST(PlyReader, AsciiWithCrlfAndTabs) {
  TempDir dir;
  const Mesh ref = octahedron();
  write_bytes(dir / "a.ply", ascii_octahedron_ply(ref));
  expect_same_mesh(read_chunked(dir / "a.ply", 3), ref);
}

//! Big-endian, double coordinates in odd order among extra properties, an extra element between
//! vertices and faces, `vertex_index`, uchar indices and a quad that is fan-triangulated.
TEST(PlyReader, BigEndianDoubleOddOrderExtraElementsQuads) {
  TempDir dir;
  std::string s =
      "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty uchar red\nproperty double z\n"
      "property float32 nx\nproperty float64 x\nproperty list uint8 int16 junk\nproperty double y\n"
      "element material 2\nproperty int id\nproperty list int uint names\n"
      "element face 2\nproperty int flags\nproperty list int uchar vertex_index\nproperty ushort "
      "tag\nend_header\n";
  const double xyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5}, {0, 1, -0.25}};
  for (int i = 0; i < 4; ++i) {
    put<std::uint8_t>(s, 200, true);
    put<double>(s, xyz[i][2], true);
    put<float>(s, 0.5f, true);
    put<double>(s, xyz[i][0], true);
    put<std::uint8_t>(s, 2, true);
    put<std::int16_t>(s, -7, true);
    put<std::int16_t>(s, 9, true);
    put<double>(s, xyz[i][1], true);
  }
  for (int i = 0; i < 2; ++i) {
    put<std::int32_t>(s, i, true);
    put<std::int32_t>(s, 3, true);
    for (int k = 0; k < 3; ++k) put<std::uint32_t>(s, 77, true);
  }
  // A quad, then a triangle.
  put<std::int32_t>(s, 1, true);
  put<std::int32_t>(s, 4, true);
  for (std::uint8_t v : {0, 1, 2, 3}) put<std::uint8_t>(s, v, true);
  put<std::uint16_t>(s, 5, true);
  put<std::int32_t>(s, 1, true);
  put<std::int32_t>(s, 3, true);
  for (std::uint8_t v : {2, 1, 0}) put<std::uint8_t>(s, v, true);
  put<std::uint16_t>(s, 5, true);
  write_bytes(dir / "be.ply", s);

  const Mesh m = read_chunked(dir / "be.ply", 1);
  ASSERT_EQ(m.vertices.size(), 4u);
  for (int i = 0; i < 4; ++i)
    EXPECT_EQ(m.vertices[i], (Vec3f{float(xyz[i][0]), float(xyz[i][1]), float(xyz[i][2])})) << i;
  EXPECT_EQ(m.faces, (std::vector<Tri>{{0, 1, 2}, {0, 2, 3}, {2, 1, 0}}));
}

TEST(PlyReader, EveryScalarTypeNameIsAccepted) {
  TempDir dir;
  const char* types[] = {"char", "uchar", "short", "ushort", "int",   "uint",   "float",   "double",
                         "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  for (const char* coord : types) {
    for (bool ascii : {false, true}) {
      SCOPED_TRACE(std::string(coord) + (ascii ? " ascii" : " binary"));
      std::string s = std::string("ply\nformat ") + (ascii ? "ascii" : "binary_little_endian") +
                      " 1.0\nelement vertex 3\n";
      for (const char* t : types) s += std::string("property ") + t + " p_" + t + "\n";
      s += std::string("property ") + coord + " x\nproperty " + coord + " y\nproperty " + coord + " z\n";
      s += "element face 1\nproperty list uchar uint vertex_indices\nend_header\n";
      for (int v = 0; v < 3; ++v) {
        if (ascii) {
          for (std::size_t k = 0; k < std::size(types); ++k) s += "1 ";
          s += std::to_string(v) + " " + std::to_string(v + 1) + " " + std::to_string(2 * v) + "\n";
          continue;
        }
        put<std::int8_t>(s, 1), put<std::uint8_t>(s, 1), put<std::int16_t>(s, 1), put<std::uint16_t>(s, 1);
        put<std::int32_t>(s, 1), put<std::uint32_t>(s, 1), put<float>(s, 1), put<double>(s, 1);
        put<std::int8_t>(s, 1), put<std::uint8_t>(s, 1), put<std::int16_t>(s, 1), put<std::uint16_t>(s, 1);
        put<std::int32_t>(s, 1), put<std::uint32_t>(s, 1), put<float>(s, 1), put<double>(s, 1);
        for (int c : {v, v + 1, 2 * v}) {
          const std::string t = coord;
          if (t == "char" || t == "int8")
            put<std::int8_t>(s, std::int8_t(c));
          else if (t == "uchar" || t == "uint8")
            put<std::uint8_t>(s, std::uint8_t(c));
          else if (t == "short" || t == "int16")
            put<std::int16_t>(s, std::int16_t(c));
          else if (t == "ushort" || t == "uint16")
            put<std::uint16_t>(s, std::uint16_t(c));
          else if (t == "int" || t == "int32")
            put<std::int32_t>(s, c);
          else if (t == "uint" || t == "uint32")
            put<std::uint32_t>(s, std::uint32_t(c));
          else if (t == "float" || t == "float32")
            put<float>(s, float(c));
          else
            put<double>(s, double(c));
        }
      }
      if (ascii)
        s += "3 0 1 2\n";
      else {
        put<std::uint8_t>(s, 3);
        for (std::uint32_t i : {0u, 1u, 2u}) put<std::uint32_t>(s, i);
      }
      write_bytes(dir / "t.ply", s);
      const Mesh m = read_chunked(dir / "t.ply", 2);
      ASSERT_EQ(m.vertices.size(), 3u);
      for (int v = 0; v < 3; ++v) EXPECT_EQ(m.vertices[v], (Vec3f{float(v), float(v + 1), float(2 * v)}));
      EXPECT_EQ(m.faces, (std::vector<Tri>{{0, 1, 2}}));
    }
  }
}

TEST(PlyReader, TristripsRestartAlternateAndSkipDegenerates) {
  TempDir dir;
  // Two strip records. The first: 0 1 2 3 4, then -1, then 5 6 7 with a stitching repeat 7 7 8.
  const std::vector<int> strip1 = {0, 1, 2, 3, 4, -1, 5, 6, 7, 7, 8};
  const std::vector<int> strip2 = {1, 2, 3};
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 9\nproperty float x\nproperty float y\n"
      "property float z\nelement tristrips 2\nproperty list int int vertex_indices\nend_header\n";
  for (int i = 0; i < 9; ++i) {
    put<float>(s, float(i));
    put<float>(s, float(i % 2));
    put<float>(s, 0);
  }
  for (const auto* strip : {&strip1, &strip2}) {
    put<std::int32_t>(s, std::int32_t(strip->size()));
    for (int v : *strip) put<std::int32_t>(s, v);
  }
  write_bytes(dir / "s.ply", s);
  // Run 0 1 2 3 4: (0,1,2) (2,1,3) (2,3,4). Run 5 6 7 7 8: (5,6,7); (7,6,7), (7,7,8) are degenerate
  // but keep the parity, so the next would be even again. Second record: (1,2,3).
  const std::vector<Tri> expected = {{0, 1, 2}, {2, 1, 3}, {2, 3, 4}, {5, 6, 7}, {1, 2, 3}};
  for (std::size_t chunk : {std::size_t(1), std::size_t(2), std::size_t(100)})
    EXPECT_EQ(read_chunked(dir / "s.ply", chunk).faces, expected) << chunk;
}

TEST(PlyReader, ElementsInAnyOrder) {
  TempDir dir;
  // Faces before vertices (legal PLY, rare in practice).
  std::string s =
      "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
      "3 2 1 0\n0 0 0\n1 0 0\n0 1 0\n";
  write_bytes(dir / "o.ply", s);
  const Mesh m = read_chunked(dir / "o.ply", 5);
  EXPECT_EQ(m.vertices, (std::vector<Vec3f>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}));
  EXPECT_EQ(m.faces, (std::vector<Tri>{{2, 1, 0}}));
}

TEST(MeshFormat, FromExtensionIgnoresCaseAndRejectsOthers) {
  EXPECT_EQ(stream::format_from_extension("a/b.PLY"), stream::MeshFormat::Ply);
  EXPECT_EQ(stream::format_from_extension("b.Obj"), stream::MeshFormat::Obj);
  EXPECT_EQ(stream::format_from_extension("b.stl"), stream::MeshFormat::Stl);
  EXPECT_THROW(stream::format_from_extension("b.off"), InvalidInput);
  EXPECT_THROW(stream::format_from_extension("ply"), InvalidInput);
}

}  // namespace
}  // namespace skinbank::testing
