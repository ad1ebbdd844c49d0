// Malformed, truncated and hostile inputs: every one must raise FormatError naming the file (never
// crash, never read a truncated file as if it were whole, never allocate from an unchecked count).
// Also run under -DSKINBANK_SANITIZE=ON (AddressSanitizer + UBSan), as meshoptimizer does for its
// ...MemorySafe tests.
#include <atomic>
#include <cstdlib>
#include <limits>
#include <new>

#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/test_data.h"
#include "tests/stream/mesh_test_util.h"

// The largest single allocation made by this program, to show that hostile counts are rejected
// before anything is allocated from them.
static std::atomic<std::size_t> g_largest_allocation{0};

void* operator new(std::size_t n) {
  std::size_t cur = g_largest_allocation.load(std::memory_order_relaxed);
  while (n > cur && !g_largest_allocation.compare_exchange_weak(cur, n)) {
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// Out of line, so that GCC does not pair an inlined free() with the operator new call it came from
// (-Wmismatched-new-delete); they are a matching pair by construction.
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace skinbank::testing {
namespace {

using stream::MeshReader;

struct Outcome {
  bool ok = false;
  std::size_t vertices = 0, triangles = 0;
  std::uint64_t declared_vertices = 0;
};

//! Opens and reads everything; FormatError must name the file, any other exception fails the test.
Outcome try_read(const std::filesystem::path& path, std::size_t chunk = 3) {
  Outcome o;
  try {
    auto reader = MeshReader::open(path);
    o.declared_vertices = reader->info().vertex_count;
    const Mesh m = read_chunked(*reader, chunk);
    o.vertices = m.vertices.size();
    o.triangles = m.faces.size();
    for (const Tri& t : m.faces)
      for (std::uint32_t i : t) EXPECT_LT(i, m.vertices.size()) << path;
    o.ok = true;
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
  return o;
}

//! try_read() on the first len bytes of full, written to a fresh file next to `path`. (A fresh name
//! each time: rewriting one file in place makes ext4 flush it on every close, which is slow.)
Outcome try_prefix(const std::filesystem::path& path, const std::string& full, std::size_t len) {
  auto p = path;
  p.replace_filename(path.stem().string() + "-" + std::to_string(len) + path.extension().string());
  write_bytes(p, full.substr(0, len));
  const Outcome o = try_read(p);
  std::filesystem::remove(p);
  return o;
}

void expect_bad(const std::filesystem::path& path, const std::string& bytes, const std::string& why = {}) {
  SCOPED_TRACE(why.empty() ? bytes.substr(0, 200) : why);
  write_bytes(path, bytes);
  const Outcome o = try_read(path);
  EXPECT_FALSE(o.ok) << "read " << o.vertices << " vertices, " << o.triangles << " triangles";
}

//! Every prefix of `full`: either a FormatError naming the file, or (binary: only the full length)
//! every declared vertex and all `triangles` triangles.
void every_truncation(const std::filesystem::path& path, const std::string& full, std::size_t triangles,
                      bool success_only_when_whole) {
  std::size_t successes = 0;
  for (std::size_t len = 0; len <= full.size(); ++len) {
    SCOPED_TRACE("length " + std::to_string(len) + " of " + std::to_string(full.size()));
    const Outcome o = try_prefix(path, full, len);
    if (!o.ok) continue;
    ++successes;
    if (success_only_when_whole) {
      EXPECT_EQ(len, full.size());
    }
    EXPECT_EQ(o.vertices, o.declared_vertices);
    EXPECT_EQ(o.triangles, triangles);
  }
  EXPECT_GE(successes, 1u);  // the whole file reads
}

std::string octahedron_file(const TempDir& dir, const char* ext) {
  stream::write_mesh(dir / (std::string("src") + ext), octahedron());
  return file_bytes(dir / (std::string("src") + ext));
}

std::string binary_ply_header(std::uint64_t vertices, std::uint64_t faces, const char* list = "uchar int") {
  return "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(faces) +
         "\nproperty list " + list + " vertex_indices\nend_header\n";
}
std::string ascii_ply_header(std::uint64_t vertices, std::uint64_t faces) {
  return "ply\nformat ascii 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(faces) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}
std::string three_vertices() {
  std::string s;
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) put<float>(s, v);
  return s;
}

TEST(Malformed, BinaryPlyTruncatedAtEveryLength) {
  TempDir dir;
  every_truncation(dir / "t.ply", octahedron_file(dir, ".ply"), 8, true);
}

TEST(Malformed, BinaryTristripsPlyTruncatedAtEveryLength) {
  TempDir dir;
  std::string s =
      "ply\nformat binary_big_endian 1.0\nelement vertex 5\nproperty double x\nproperty double y\n"
      "property double z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n";
  for (int i = 0; i < 15; ++i) put<double>(s, 0.5 * i, true);
  put<std::int32_t>(s, 7, true);
  for (int v : {0, 1, 2, -1, 2, 3, 4}) put<std::int32_t>(s, v, true);
  every_truncation(dir / "t.ply", s, 2, true);
}

TEST(Malformed, AsciiPlyTruncatedAtEveryLength) {
  TempDir dir;
  std::string s = ascii_ply_header(6, 8);
  for (const Vec3f& v : octahedron().vertices)
    s += std::to_string(v.x) + " " + std::to_string(v.y) + " " + std::to_string(v.z) + "\n";
  for (const Tri& t : octahedron().faces)
    s += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) + "\n";
  // A cut inside the last number can leave a shorter valid number; counts must still be complete.
  every_truncation(dir / "t.ply", s, 8, false);
}

TEST(Malformed, ObjTruncatedAtEveryLength) {
  TempDir dir;
  const std::string full = octahedron_file(dir, ".obj");
  // OBJ declares no counts, so a cut at a line boundary is a smaller valid file; what must hold is
  // that every read is consistent with the counting pass and never indexes past the vertices.
  for (std::size_t len = 0; len <= full.size(); ++len) {
    SCOPED_TRACE(len);
    const Outcome o = try_prefix(dir / "t.obj", full, len);
    if (o.ok) {
      EXPECT_EQ(o.vertices, o.declared_vertices);
    }
  }
  EXPECT_TRUE(try_prefix(dir / "t.obj", full, full.size()).ok);
}

TEST(Malformed, BinaryStlTruncatedAtEveryLength) {
  TempDir dir;
  every_truncation(dir / "t.stl", octahedron_file(dir, ".stl"), 8, true);
}

TEST(Malformed, AsciiStlTruncatedAtEveryLength) {
  TempDir dir;
  std::string s = "solid t\n";
  const Mesh m = octahedron();
  for (const Tri& t : m.faces) {
    s += "facet normal 0 0 1\n outer loop\n";
    for (std::uint32_t i : t)
      s += "  vertex " + std::to_string(m.vertices[i].x) + " " + std::to_string(m.vertices[i].y) + " " +
           std::to_string(m.vertices[i].z) + "\n";
    s += " endloop\nendfacet\n";
  }
  s += "endsolid t\n";
  every_truncation(dir / "t.stl", s, 8, false);
}

TEST(Malformed, CountsLargerThanTheFile) {
  TempDir dir;
  const auto p = dir / "c.ply";
  expect_bad(p, binary_ply_header(4, 0) + three_vertices(), "4 vertices declared, 3 stored");
  expect_bad(p, binary_ply_header(3, 1) + three_vertices(), "a face declared, none stored");
  expect_bad(p, ascii_ply_header(3, 1) + "0 0 0\n1 0 0\n0 1 0\n", "ascii face missing");
  expect_bad(p, ascii_ply_header(100, 0) + "0 0 0\n1 0 0\n0 1 0\n", "ascii count beyond the bytes");
}

TEST(Malformed, HostileHugeCountsAreRejectedBeforeAllocating) {
  TempDir dir;
  const auto p = dir / "h.ply";
  const std::uint64_t huge = 1ull << 40;
  stream::ReaderOptions no_cap;
  no_cap.max_elements = std::numeric_limits<std::uint64_t>::max();
  const std::string files[] = {
      binary_ply_header(huge, 0) + three_vertices(), binary_ply_header(3, huge) + three_vertices(),
      ascii_ply_header(huge, 0) + "0 0 0\n", ascii_ply_header(3, huge) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
      binary_ply_header(std::numeric_limits<std::uint64_t>::max(), 0) + three_vertices()};
  for (const std::string& f : files) {
    write_bytes(p, f);
    g_largest_allocation = 0;
    for (const auto& opt : {stream::ReaderOptions{}, no_cap}) {
      expect_format_error([&] { stream::read_mesh(p, opt); }, p);
    }
    EXPECT_LT(g_largest_allocation.load(), std::size_t(16) << 20) << f.substr(0, 120);
  }
  // Binary STL with 2^32-1 facets declared in 84 bytes.
  std::string stl(80, 'x');
  put<std::uint32_t>(stl, 0xFFFFFFFFu);
  write_bytes(dir / "h.stl", stl);
  g_largest_allocation = 0;
  expect_format_error([&] { stream::read_mesh(dir / "h.stl"); }, dir / "h.stl");
  EXPECT_LT(g_largest_allocation.load(), std::size_t(16) << 20);
}

TEST(Malformed, MaxElementsCapsEveryFormat) {
  TempDir dir;
  stream::ReaderOptions cap;
  cap.max_elements = 5;  // the octahedron has 6 vertices and 8 faces
  for (const char* ext : {".ply", ".obj", ".stl"}) {
    const auto p = dir / (std::string("cap") + ext);
    stream::write_mesh(p, octahedron());
    expect_format_error([&] { MeshReader::open(p, cap); }, p);
    EXPECT_NO_THROW(MeshReader::open(p));
  }
}

TEST(Malformed, AbsurdListLengths) {
  TempDir dir;
  const auto p = dir / "l.ply";
  std::string s = binary_ply_header(3, 1) + three_vertices();
  put<std::uint8_t>(s, 255);  // 255 corners, 12 bytes left
  for (int i = 0; i < 3; ++i) put<std::int32_t>(s, i);
  expect_bad(p, s, "uchar list beyond the file");

  s = binary_ply_header(3, 1, "int int") + three_vertices();
  put<std::int32_t>(s, std::numeric_limits<std::int32_t>::max());
  expect_bad(p, s, "int list 2^31-1");

  s = binary_ply_header(3, 1, "int int") + three_vertices();
  put<std::int32_t>(s, -5);
  expect_bad(p, s, "negative list length");

  s = binary_ply_header(3, 1, "ushort int") + three_vertices();
  put<std::uint16_t>(s, 2000);  // the bytes are there, but no face has 2000 corners
  for (int i = 0; i < 2000; ++i) put<std::int32_t>(s, i % 3);
  expect_bad(p, s, "2000-corner face");

  s = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n" +
      three_vertices();
  put<std::int32_t>(s, 1 << 30);
  put<std::int32_t>(s, 0);
  expect_bad(p, s, "strip longer than the file");

  expect_bad(p, ascii_ply_header(3, 1) + "0 0 0\n1 0 0\n0 1 0\n200 0 1 2\n", "ascii list beyond the file");
  expect_bad(p, ascii_ply_header(3, 1) + "0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n",
             "ascii uchar count out of range");
}

TEST(Malformed, IndicesOutOfRange) {
  TempDir dir;
  const auto p = dir / "i.ply";
  for (std::int32_t bad : {3, -1, -2, std::numeric_limits<std::int32_t>::max()}) {
    std::string s = binary_ply_header(3, 1) + three_vertices();
    put<std::uint8_t>(s, 3);
    for (std::int32_t v : {0, 1, bad}) put<std::int32_t>(s, v);
    expect_bad(p, s, "face index " + std::to_string(bad));
  }
  std::string s = binary_ply_header(3, 1, "uchar uint") + three_vertices();
  put<std::uint8_t>(s, 3);
  for (std::uint32_t v : {0u, 1u, 0xFFFFFFFFu}) put<std::uint32_t>(s, v);
  expect_bad(p, s, "uint index 2^32-1");
  s = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n" +
      three_vertices();
  put<std::int32_t>(s, 4);
  for (std::int32_t v : {0, 1, -2, 2}) put<std::int32_t>(s, v);
  expect_bad(p, s, "strip index -2");
  expect_bad(p, ascii_ply_header(3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "ascii index 3");

  const auto o = dir / "i.obj";
  for (const char* f :
       {"f 1 2 4\n", "f 0 1 2\n", "f -4 1 2\n", "f 1 2\n", "f 1 x 2\n", "f 1/1 2/ /3\n", "f\n"}) {
    expect_bad(o, std::string("v 0 0 0\nv 1 0 0\nv 0 1 0\n") + f, f);
  }
  const std::string msg = expect_format_error([&] { stream::read_mesh(o); }, o);
  EXPECT_NE(msg.find("line 4"), std::string::npos) << msg;
}

TEST(Malformed, NonFiniteCoordinates) {
  TempDir dir;
  const auto p = dir / "n.ply";
  for (float bad : {NAN, INFINITY, -INFINITY}) {
    std::string s = binary_ply_header(3, 0);
    for (float v : {0.f, 0.f, 0.f, 1.f, bad, 0.f, 0.f, 1.f, 0.f}) put<float>(s, v);
    expect_bad(p, s, "binary float");
    const std::string msg = expect_format_error([&] { stream::read_mesh(p); }, p);
    const std::size_t header = binary_ply_header(3, 0).size();
    EXPECT_NE(msg.find("byte " + std::to_string(header + 12)), std::string::npos) << msg;  // vertex 1
  }
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
      "property double z\nend_header\n";
  for (double v : {0.0, 1e300, 0.0}) put<double>(s, v);
  expect_bad(p, s, "double beyond float range");
  for (const char* v : {"nan", "inf", "-inf", "1e39", "1.0.0", "x"})
    expect_bad(p, ascii_ply_header(3, 0) + "0 0 0\n1 " + v + " 0\n0 1 0\n", v);
  const auto o = dir / "n.obj";
  for (const char* v : {"v 0 nan 0\n", "v 0 0 inf\n", "v 0 0\n", "v 1e40 0 0\n", "v a b c\n"})
    expect_bad(o, std::string("v 1 1 1\n") + v, v);
  const auto t = dir / "n.stl";
  std::string stl(80, 'b');
  put<std::uint32_t>(stl, 1);
  for (float v : {0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, NAN, 0.f, 0.f, 1.f, 0.f}) put<float>(stl, v);
  put<std::uint16_t>(stl, 0);
  expect_bad(t, stl, "binary STL NaN");
  expect_bad(t,
             "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex nan 0 0\nvertex 0 1 0\n"
             "endloop\nendfacet\nendsolid s\n",
             "ascii STL NaN");
}

TEST(Malformed, BadHeaders) {
  TempDir dir;
  const auto p = dir / "b.ply";
  const std::string v3 = "property float x\nproperty float y\nproperty float z\n";
  const std::string cases[] = {
      "",
      "ply",
      "plyx\nformat ascii 1.0\nend_header\n",
      "PLY\nformat ascii 1.0\nend_header\n",
      "ply\nformat utf8 1.0\nelement vertex 0\n" + v3 + "end_header\n",
      "ply\nformat ascii\nelement vertex 0\n" + v3 + "end_header\n",
      "ply\nformat ascii 1.0\nelement vertex 0\n" + v3,  // no end_header
      "ply\nformat ascii 1.0\nproperty float x\nelement vertex 0\n" + v3 + "end_header\n",
      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float16 x\nend_header\n",
      "ply\nformat ascii 1.0\nelement vertex -5\n" + v3 + "end_header\n",
      "ply\nformat ascii 1.0\nelement vertex abc\n" + v3 + "end_header\n",
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
      "ply\nformat ascii 1.0\nelement point 1\n" + v3 + "end_header\n0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\n" + v3 +
          "element face 0\nproperty list uchar int corners\nend_header\n0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\n" + v3 +
          "element face 0\nproperty list uchar float vertex_indices\nend_header\n0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\n" + v3 +
          "element face 0\nproperty list float int vertex_indices\nend_header\n0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\n" + v3 +
          "element face 0\nproperty int vertex_indices\nend_header\n0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\n" + v3 + "element empty 5\nend_header\n0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\n" + v3 + "bogus line\nend_header\n0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\n" + v3 + "element vertex 1\n" + v3 +
          "end_header\n0 0 0\n0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\nproperty "
      "float z\nend_header\n1 0 0 0\n",
      "ply\nformat ascii 1.0\nelement vertex 1\n" + std::string(2 << 20, ' ') + "\n" + v3 +
          "end_header\n0 0 0\n",
  };
  for (const std::string& c : cases) expect_bad(p, c);
  write_bytes(p, cases[2]);
  const std::string msg = expect_format_error([&] { MeshReader::open(p); }, p);
  EXPECT_NE(msg.find("line 1"), std::string::npos) << msg;
}

TEST(Malformed, BadStlAndObjFiles) {
  TempDir dir;
  const auto t = dir / "b.stl";
  const std::string facet =
      "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n";
  expect_bad(t, "", "empty");
  expect_bad(t, "hello world\n", "neither format");
  expect_bad(t, "solid s\n" + facet, "no endsolid");
  expect_bad(
      t, "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n",
      "two corners");
  expect_bad(
      t,
      "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nvertex 1 1 0\n"
      "endloop\nendfacet\nendsolid\n",
      "four corners");
  expect_bad(t, "solid s\n" + facet + "junk\nendsolid s\n", "unknown keyword");
  const auto o = dir / "b.obj";
  expect_bad(o, "v 0 0 0\n" + std::string(2 << 20, 'x') + "\n", "line longer than the buffer");
  expect_bad(dir / "missing.ply", "", "written, then removed below");
  std::filesystem::remove(dir / "missing.ply");
  expect_format_error([&] { MeshReader::open(dir / "missing.ply"); }, dir / "missing.ply");
  std::filesystem::create_directory(dir / "d.obj");
  expect_format_error([&] { MeshReader::open(dir / "d.obj"); }, dir / "d.obj");
}

TEST(Malformed, EmptyBinaryStlIsValid) {
  TempDir dir;
  write_bytes(dir / "e.stl", std::string(80, 'e') + std::string(4, '\0'));
  const Outcome o = try_read(dir / "e.stl");
  EXPECT_TRUE(o.ok);
  EXPECT_EQ(o.vertices, 0u);
  EXPECT_EQ(o.triangles, 0u);
}

}  // namespace
}  // namespace skinbank::testing
