#pragma once
// Meshes with attributes for the tests: a real mesh given colours, normals and texture coordinates
// computed from its positions (so every value is known without storing it), written through the
// mesh writers and read back whole through the readers, and compared bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"

namespace skinbank::testing {

struct AttributedMesh {
  Mesh mesh;
  stream::AttributeLayout layout;
  stream::VertexAttributes vertex;               //!< one row per vertex
  std::vector<stream::CornerTexCoords> corners;  //!< one per face (per-corner layout)
};

//! `mesh` with the attributes of `layout`, each a function of the positions: colours from the
//! coordinates (8-bit: their fractional parts scaled to 0..255; float: the fractional parts, alpha
//! from z), normals the unit position direction, texture coordinates the position in the bounding box
//! (per corner: moved by the face's index, so that corners of one vertex differ, as at seams).
inline AttributedMesh with_attributes(const Mesh& mesh, const stream::AttributeLayout& layout) {
  AttributedMesh a;
  a.mesh = mesh;
  a.layout = layout;
  Box3f box;
  for (const Vec3f& p : mesh.vertices) box.add(p);
  const Vec3f size = box.hi - box.lo;
  const auto frac = [](float x) { return x - std::floor(x); };
  const auto uv = [&](const Vec3f& p) {
    return stream::TexCoord{(p.x - box.lo.x) / size.x, (p.y - box.lo.y) / size.y};
  };
  const std::size_t channels = std::size_t(layout.colour_channels);
  for (const Vec3f& p : mesh.vertices) {
    const float c[4] = {frac(p.x * 0.37f), frac(p.y * 0.53f), frac(p.z * 0.71f), frac(p.z * 0.13f + 0.5f)};
    for (std::size_t k = 0; k < channels; ++k) {
      if (layout.colour == stream::ColourType::UInt8)
        a.vertex.colour_u8.push_back(std::uint8_t(c[k] * 255.f));
      if (layout.colour == stream::ColourType::Float32) a.vertex.colour_f32.push_back(c[k]);
    }
    if (layout.normals) a.vertex.normals.push_back(normalized(p - box.center()));
    if (layout.texcoords == stream::TexCoordKind::PerVertex) a.vertex.texcoords.push_back(uv(p));
  }
  if (layout.texcoords == stream::TexCoordKind::PerCorner)
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      stream::CornerTexCoords c;
      for (int i = 0; i < 3; ++i) {
        const stream::TexCoord t = uv(mesh.vertices[mesh.faces[f][i]]);
        c[2 * i] = t[0] * 0.5f + float(f % 2) * 0.5f;
        c[2 * i + 1] = t[1];
      }
      a.corners.push_back(c);
    }
  return a;
}

inline void write_attributed(const std::filesystem::path& path, const AttributedMesh& a) {
  auto w = stream::MeshWriter::open(path, a.mesh.vertices.size(), a.mesh.faces.size(), {}, a.layout);
  w->write_attributed_vertices(a.mesh.vertices, a.vertex);
  w->write_textured_triangles(a.mesh.faces, a.corners);
  w->finish();
}

//! Everything the reader reads, in chunks of `chunk`.
inline AttributedMesh read_attributed(const std::filesystem::path& path, std::size_t chunk = 4096) {
  AttributedMesh a;
  auto reader = stream::MeshReader::open(path);
  a.layout = reader->info().attributes;
  std::vector<Vec3f> buf(chunk);
  stream::VertexAttributes part;
  for (std::size_t n; (n = reader->read_vertices_and_attributes(buf, part)) > 0;) {
    a.mesh.vertices.insert(a.mesh.vertices.end(), buf.begin(), buf.begin() + std::ptrdiff_t(n));
    auto append = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
    append(a.vertex.colour_u8, part.colour_u8);
    append(a.vertex.colour_f32, part.colour_f32);
    append(a.vertex.normals, part.normals);
    append(a.vertex.texcoords, part.texcoords);
  }
  while (reader->read_triangles_and_texcoords(a.mesh.faces, a.corners, chunk) > 0) {
  }
  return a;
}

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

//! The same attribute values, bit for bit (and, unless `geometry` is false, the same mesh).
inline void expect_same_attributes(const AttributedMesh& got, const AttributedMesh& want,
                                   bool geometry = true) {
  EXPECT_EQ(got.layout, want.layout);
  if (geometry) {
    EXPECT_TRUE(same_bytes(got.mesh.vertices, want.mesh.vertices));
    EXPECT_TRUE(same_bytes(got.mesh.faces, want.mesh.faces));
  }
  EXPECT_TRUE(same_bytes(got.vertex.colour_u8, want.vertex.colour_u8));
  EXPECT_TRUE(same_bytes(got.vertex.colour_f32, want.vertex.colour_f32));
  EXPECT_TRUE(same_bytes(got.vertex.normals, want.vertex.normals));
  EXPECT_TRUE(same_bytes(got.vertex.texcoords, want.vertex.texcoords));
  EXPECT_TRUE(same_bytes(got.corners, want.corners));
}

}  // namespace skinbank::testing
