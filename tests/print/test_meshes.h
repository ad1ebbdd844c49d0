#pragma once
// Small meshes built in code for the print tests.
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>

#include "core/types.h"

namespace skinbank::testing {

//! Unit cube [0,1]^3 shifted by `offset`, outward oriented, 12 triangles.
inline Mesh cube(Vec3f offset = {}, float size = 1.f) {
  Mesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back(offset + Vec3f{float(i & 1), float((i >> 1) & 1), float((i >> 2) & 1)} * size);
  const std::uint32_t q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                 {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) {
    m.faces.push_back({f[0], f[1], f[2]});
    m.faces.push_back({f[0], f[2], f[3]});
  }
  return m;
}

//! Appends b to a (indices shifted).
inline void append(Mesh& a, const Mesh& b) {
  const auto base = std::uint32_t(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (Tri t : b.faces) a.faces.push_back({t[0] + base, t[1] + base, t[2] + base});
}

//! Icosphere: an icosahedron subdivided `levels` times, projected onto the sphere; outward oriented.
inline Mesh icosphere(float radius, Vec3f center, int levels) {
  const float t = (1.f + std::sqrt(5.f)) / 2.f;
  Mesh m;
  m.vertices = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  m.faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back((m.vertices[a] + m.vertices[b]) * 0.5f);
      return mid[key] = std::uint32_t(m.vertices.size() - 1);
    };
    std::vector<Tri> faces;
    for (const Tri& f : m.faces) {
      const std::uint32_t a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      faces.push_back({f[0], a, c});
      faces.push_back({f[1], b, a});
      faces.push_back({f[2], c, b});
      faces.push_back({a, b, c});
    }
    m.faces = std::move(faces);
  }
  for (Vec3f& p : m.vertices) p = center + normalized(p) * radius;
  return m;
}

//! An open height-field patch over [0, size]^2 (n x n quads), z = a gentle bump, facing +z; the quads
//! whose centre lies within `hole` (half-width, around the centre) are left out: a square hole.
inline Mesh bumpy_patch(float size, int n, float hole) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float x = size * float(i) / float(n), y = size * float(j) / float(n);
      const float u = x / size - 0.5f, v = y / size - 0.5f;
      m.vertices.push_back({x, y, 0.2f * size * std::exp(-8.f * (u * u + v * v))});
    }
  auto id = [n](int i, int j) { return std::uint32_t(i + (n + 1) * j); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const float cx = size * (float(i) + 0.5f) / float(n) - size / 2,
                  cy = size * (float(j) + 0.5f) / float(n) - size / 2;
      if (std::abs(cx) < hole && std::abs(cy) < hole) continue;
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

}  // namespace skinbank::testing
