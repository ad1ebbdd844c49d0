#pragma once
// Small meshes generated in code for the renderer tests.
#include <cmath>
#include <vector>

#include "core/types.h"

namespace skinbank::testing {

//! A UV sphere, faces counter-clockwise seen from outside; poles on the y axis.
inline Mesh make_sphere(Vec3f center, float radius, int stacks = 64, int slices = 128) {
  Mesh m;
  const float pi = 3.14159265358979f;
  m.vertices.push_back(center + Vec3f{0, radius, 0});
  for (int i = 1; i < stacks; ++i) {
    const float theta = pi * float(i) / float(stacks);
    for (int j = 0; j < slices; ++j) {
      const float phi = 2 * pi * float(j) / float(slices);
      m.vertices.push_back(
          center +
          Vec3f{std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi)} * radius);
    }
  }
  m.vertices.push_back(center + Vec3f{0, -radius, 0});
  const auto ring = [&](int i, int j) { return std::uint32_t(1 + (i - 1) * slices + (j % slices)); };
  const std::uint32_t south = std::uint32_t(m.vertices.size() - 1);
  for (int j = 0; j < slices; ++j) m.faces.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i < stacks - 1; ++i)
    for (int j = 0; j < slices; ++j) {
      m.faces.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.faces.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  for (int j = 0; j < slices; ++j) m.faces.push_back({ring(stacks - 1, j), south, ring(stacks - 1, j + 1)});
  return m;
}

//! A (cells+1)^2 vertex grid over [0,1]^2 in the plane z = 0, facing +z.
inline Mesh make_grid(int cells) {
  Mesh m;
  for (int y = 0; y <= cells; ++y)
    for (int x = 0; x <= cells; ++x) m.vertices.push_back({float(x) / cells, float(y) / cells, 0.f});
  const auto at = [&](int x, int y) { return std::uint32_t(y * (cells + 1) + x); };
  for (int y = 0; y < cells; ++y)
    for (int x = 0; x < cells; ++x) {
      m.faces.push_back({at(x, y), at(x + 1, y), at(x + 1, y + 1)});
      m.faces.push_back({at(x, y), at(x + 1, y + 1), at(x, y + 1)});
    }
  return m;
}

//! a followed by b (b's indices shifted).
inline Mesh merge(Mesh a, const Mesh& b) {
  const auto offset = std::uint32_t(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (Tri t : b.faces) a.faces.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  return a;
}

}  // namespace skinbank::testing
