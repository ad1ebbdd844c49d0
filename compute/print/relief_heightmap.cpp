#include "compute/print/relief_heightmap.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/errors.h"

namespace skinbank::print {

HeightMap rasterize_heightmap(const Mesh& mesh, double spacing, std::int64_t margin, std::size_t chunk,
                              const std::function<void(std::uint64_t)>& advance) {
  Box3f box;
  for (const Tri& t : mesh.faces)
    for (std::uint32_t v : t) box.add(mesh.vertices[v]);
  return rasterize_heightmap(surface_of(mesh, chunk), box, spacing, margin, chunk, advance);
}

HeightMap rasterize_heightmap(const SurfaceSource& surface, const Box3f& box, double spacing,
                              std::int64_t margin, std::size_t chunk,
                              const std::function<void(std::uint64_t)>& advance) {
  if (!(spacing > 0)) throw InvalidInput("rasterize_heightmap: the spacing must be positive");
  HeightMap map;
  map.spacing = spacing;
  if (box.empty()) return map;
  map.i0 = std::int64_t(std::floor(box.lo.x / spacing)) - margin;
  map.j0 = std::int64_t(std::floor(box.lo.y / spacing)) - margin;
  map.nx = std::int64_t(std::ceil(box.hi.x / spacing)) + margin - map.i0 + 1;
  map.ny = std::int64_t(std::ceil(box.hi.y / spacing)) + margin - map.j0 + 1;
  if (double(map.nx) * double(map.ny) >= double(1u << 31))
    throw InvalidInput("the relief height map would have more than 2^31 columns; use a larger voxel");
  map.z.assign(std::size_t(map.nx * map.ny), HeightMap::kEmpty);

  chunk = std::max<std::size_t>(chunk, 1);
  surface.for_each_chunk([&](std::span<const Tri> faces) {
    for (std::size_t begin = 0; begin < faces.size(); begin += chunk) {
      const std::size_t end = std::min(faces.size(), begin + chunk);
      for (std::size_t f = begin; f < end; ++f) {
        const Tri& t = faces[f];
        // In column units relative to column (0, 0), in double.
        double x[3], y[3], z[3];
        for (int k = 0; k < 3; ++k) {
          const Vec3f& p = surface.vertices[t[k]];
          x[k] = p.x / spacing - double(map.i0);
          y[k] = p.y / spacing - double(map.j0);
          z[k] = p.z;
        }
        const double area2 = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
        if (std::abs(area2) < 1e-12) continue;
        // Edge functions, inclusive with a tolerance so that a column centre on a shared edge is
        // covered by both triangles (no cracks between them).
        const double tol = -1e-9 * std::abs(area2), orient = area2 > 0 ? 1.0 : -1.0;
        const std::int64_t ilo =
            std::max<std::int64_t>(0, std::int64_t(std::ceil(std::min({x[0], x[1], x[2]}))));
        const std::int64_t ihi =
            std::min<std::int64_t>(map.nx - 1, std::int64_t(std::floor(std::max({x[0], x[1], x[2]}))));
        const std::int64_t jlo =
            std::max<std::int64_t>(0, std::int64_t(std::ceil(std::min({y[0], y[1], y[2]}))));
        const std::int64_t jhi =
            std::min<std::int64_t>(map.ny - 1, std::int64_t(std::floor(std::max({y[0], y[1], y[2]}))));
        for (std::int64_t j = jlo; j <= jhi; ++j)
          for (std::int64_t i = ilo; i <= ihi; ++i) {
            const double px = double(i), py = double(j);
            double w[3];
            for (int k = 0; k < 3; ++k) {
              const int a = (k + 1) % 3, b = (k + 2) % 3;
              w[k] = orient * ((x[b] - x[a]) * (py - y[a]) - (y[b] - y[a]) * (px - x[a]));
            }
            if (w[0] < tol || w[1] < tol || w[2] < tol) continue;
            const double s = w[0] + w[1] + w[2];
            const float h = float((w[0] * z[0] + w[1] * z[1] + w[2] * z[2]) / s);
            float& cell = map.at(i, j);
            cell = std::max(cell, h);
          }
      }
      if (advance) advance(end - begin);
    }
  });
  return map;
}

std::uint64_t remove_small_islands(HeightMap& map, std::uint64_t min_columns) {
  const std::int64_t nx = map.nx;
  std::vector<std::uint8_t> seen(map.z.size(), 0);
  std::vector<std::int64_t> stack, island;
  std::uint64_t removed = 0;
  const std::int64_t di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
  for (std::size_t start = 0; start < map.z.size(); ++start) {
    if (seen[start] || map.z[start] == HeightMap::kEmpty) continue;
    island.clear();
    seen[start] = 1;
    stack.push_back(std::int64_t(start));
    while (!stack.empty()) {
      const std::int64_t c = stack.back();
      stack.pop_back();
      island.push_back(c);
      const std::int64_t i = c % nx, j = c / nx;
      for (int k = 0; k < 4; ++k) {
        const std::int64_t a = i + di[k], b = j + dj[k];
        if (!map.covered(a, b)) continue;
        const std::size_t n = std::size_t(a + nx * b);
        if (!seen[n]) {
          seen[n] = 1;
          stack.push_back(std::int64_t(n));
        }
      }
    }
    if (island.size() < min_columns) {
      for (std::int64_t c : island) map.z[std::size_t(c)] = HeightMap::kEmpty;
      removed += island.size();
    }
  }
  return removed;
}

std::uint64_t fill_enclosed_holes(HeightMap& map) {
  const std::int64_t nx = map.nx, ny = map.ny;
  if (nx == 0 || ny == 0) return 0;
  // 0 = covered, 1 = empty and reachable from the border, 2 = empty and enclosed (a hole).
  std::vector<std::uint8_t> state(std::size_t(nx * ny), 0);
  std::vector<std::int64_t> stack;
  auto idx = [nx](std::int64_t i, std::int64_t j) { return std::size_t(i + nx * j); };
  for (std::int64_t j = 0; j < ny; ++j)
    for (std::int64_t i = 0; i < nx; ++i)
      if (map.at(i, j) == HeightMap::kEmpty) state[idx(i, j)] = 2;
  auto seed = [&](std::int64_t i, std::int64_t j) {
    if (state[idx(i, j)] == 2) {
      state[idx(i, j)] = 1;
      stack.push_back(std::int64_t(idx(i, j)));
    }
  };
  for (std::int64_t i = 0; i < nx; ++i) {
    seed(i, 0);
    seed(i, ny - 1);
  }
  for (std::int64_t j = 0; j < ny; ++j) {
    seed(0, j);
    seed(nx - 1, j);
  }
  const std::int64_t di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
  while (!stack.empty()) {
    const std::int64_t c = stack.back();
    stack.pop_back();
    const std::int64_t i = c % nx, j = c / nx;
    for (int k = 0; k < 4; ++k) {
      const std::int64_t a = i + di[k], b = j + dj[k];
      if (a >= 0 && b >= 0 && a < nx && b < ny) seed(a, b);
    }
  }
  // Each hole separately: start from the mean of its rim, then relax towards the harmonic membrane.
  std::uint64_t filled = 0;
  std::vector<std::int64_t> cells;
  for (std::size_t start = 0; start < state.size(); ++start) {
    if (state[start] != 2) continue;
    cells.clear();
    state[start] = 3;
    stack.push_back(std::int64_t(start));
    double rim = 0;
    std::uint64_t rim_count = 0;
    std::int64_t ilo = nx, ihi = 0, jlo = ny, jhi = 0;
    while (!stack.empty()) {
      const std::int64_t c = stack.back();
      stack.pop_back();
      cells.push_back(c);
      const std::int64_t i = c % nx, j = c / nx;
      ilo = std::min(ilo, i);
      ihi = std::max(ihi, i);
      jlo = std::min(jlo, j);
      jhi = std::max(jhi, j);
      for (int k = 0; k < 4; ++k) {
        const std::int64_t a = i + di[k], b = j + dj[k];  // enclosed: never off the grid
        std::uint8_t& s = state[idx(a, b)];
        if (s == 0) {
          rim += map.at(a, b);
          ++rim_count;
        } else if (s == 2) {
          s = 3;
          stack.push_back(std::int64_t(idx(a, b)));
        }
      }
    }
    const float init = rim_count ? float(rim / double(rim_count)) : 0.f;
    for (std::int64_t c : cells) map.z[std::size_t(c)] = init;
    // SOR with the optimal factor for an n x n square; O(n) sweeps converge to well below a voxel.
    const double n = double(std::max(ihi - ilo, jhi - jlo) + 2);
    const double omega = 2.0 / (1.0 + std::sin(std::numbers::pi / n));
    const int sweeps = int(std::min(4.0 * n + 20.0, 5000.0));
    for (int s = 0; s < sweeps; ++s)
      for (std::int64_t c : cells) {
        const std::int64_t i = c % nx, j = c / nx;
        const double avg =
            0.25 * (double(map.at(i + 1, j)) + map.at(i - 1, j) + map.at(i, j + 1) + map.at(i, j - 1));
        float& z = map.z[std::size_t(c)];
        z = float(z + omega * (avg - z));
      }
    filled += cells.size();
  }
  return filled;
}

}  // namespace skinbank::print
