#pragma once
// Small synthetic meshes for tests that need a surface that is not a face.
#include "core/types.h"

namespace skinbank::testing {

//! A sphere of `radius` about the origin: an octahedron split `levels` times, outward-facing.
inline Mesh sphere(int levels, float radius = 1.f) {
  Mesh m{{{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}},
         {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 1}, {5, 2, 1}, {5, 3, 2}, {5, 4, 3}, {5, 1, 4}}};
  for (int l = 0; l < levels; ++l) {
    std::vector<Tri> faces;
    for (const Tri& t : m.faces) {
      std::uint32_t mid[3];
      for (int k = 0; k < 3; ++k) {
        mid[k] = std::uint32_t(m.vertices.size());
        m.vertices.push_back(
            normalized(m.vertices[t[std::size_t(k)]] + m.vertices[t[std::size_t((k + 1) % 3)]]));
      }
      faces.push_back({t[0], mid[0], mid[2]});
      faces.push_back({mid[0], t[1], mid[1]});
      faces.push_back({mid[2], mid[1], t[2]});
      faces.push_back({mid[0], mid[1], mid[2]});
    }
    m.faces = std::move(faces);
  }
  for (Vec3f& v : m.vertices) v = v * radius;
  return m;
}

//! A flat square grid of n x n cells of side `step` in the z = 0 plane.
inline Mesh plane(std::uint32_t n, float step) {
  Mesh m;
  for (std::uint32_t y = 0; y <= n; ++y)
    for (std::uint32_t x = 0; x <= n; ++x) m.vertices.push_back({float(x) * step, float(y) * step, 0});
  for (std::uint32_t y = 0; y < n; ++y)
    for (std::uint32_t x = 0; x < n; ++x) {
      const std::uint32_t a = y * (n + 1) + x;
      m.faces.push_back({a, a + 1, a + n + 2});
      m.faces.push_back({a, a + n + 2, a + n + 1});
    }
  return m;
}

}  // namespace skinbank::testing
