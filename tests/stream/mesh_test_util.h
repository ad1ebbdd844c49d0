#pragma once
// Helpers shared by the stream tests: reading a whole mesh in chunks of a given size, writing bytes,
// little/big-endian encoding for hand-built binary files, and a small closed test mesh.
#include <gtest/gtest.h>

#include <bit>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank::testing {

//! Reads every vertex and triangle of an open reader in chunks of `chunk` (vertices and triangles).
inline Mesh read_chunked(stream::MeshReader& reader, std::size_t chunk) {
  Mesh m;
  std::vector<Vec3f> buf(chunk);
  for (std::size_t n; (n = reader.read_vertices(buf)) > 0;)
    m.vertices.insert(m.vertices.end(), buf.begin(), buf.begin() + n);
  while (reader.read_triangles(m.faces, chunk) > 0) {
  }
  return m;
}

inline Mesh read_chunked(const std::filesystem::path& path, std::size_t chunk) {
  auto reader = stream::MeshReader::open(path);
  return read_chunked(*reader, chunk);
}

inline void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

//! Appends v's bytes in little- or big-endian order.
template <class T>
void put(std::string& out, T v, bool big_endian = false) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  static_assert(std::endian::native == std::endian::little);
  if (big_endian)
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  out.append(b, sizeof(T));
}

//! An octahedron: 6 vertices, 8 outward-facing triangles (a closed, consistently oriented mesh).
inline Mesh octahedron() {
  Mesh m;
  m.vertices = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1.5f}};
  m.faces = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return m;
}

//! A w x h grid of distinct vertices (z varies), two triangles per cell; every vertex is used.
inline Mesh grid(int w, int h) {
  Mesh m;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) m.vertices.push_back({0.1f * i, 0.1f * j, 0.01f * float(i * j) - 0.3f});
  for (int j = 0; j + 1 < h; ++j)
    for (int i = 0; i + 1 < w; ++i) {
      const std::uint32_t a = std::uint32_t(j * w + i), b = a + 1, c = a + std::uint32_t(w), d = c + 1;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, c});
    }
  return m;
}

inline void expect_same_mesh(const Mesh& a, const Mesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.faces.size(), b.faces.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i)
    ASSERT_EQ(a.vertices[i], b.vertices[i]) << "vertex " << i;
  for (std::size_t i = 0; i < a.faces.size(); ++i) ASSERT_EQ(a.faces[i], b.faces[i]) << "face " << i;
}

//! Expects f() to throw FormatError whose what() names `file`; returns the message.
template <class F>
std::string expect_format_error(F&& f, const std::filesystem::path& file) {
  try {
    f();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected FormatError, got " << typeid(e).name() << ": " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected FormatError for " << file;
  return {};
}

}  // namespace skinbank::testing
