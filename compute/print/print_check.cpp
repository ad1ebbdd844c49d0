#include "compute/print/print_check.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <numeric>
#include <utility>
#include <vector>

#include "compute/detail/triangle_intersection.h"
#include "compute/print/detail/disjoint_sets.h"
#include "core/errors.h"

namespace skinbank::print {
namespace {

bool valid(const Mesh& mesh, const Tri& t) {
  const std::size_t n = mesh.vertices.size();
  return t[0] < n && t[1] < n && t[2] < n && t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
}

//! Edge statistics and shells, with the edges grouped by their smaller vertex (a CSR table, 8 bytes
//! per half-edge) rather than a hash map. With `faulty`, the triangles of every edge that is not
//! shared by exactly two oppositely oriented triangles are appended to it.
void check_edges(const Mesh& mesh, PrintCheck& out, std::vector<std::uint32_t>* faulty = nullptr,
                 bool open_borders = false) {
  const std::size_t nv = mesh.vertices.size(), nf = mesh.faces.size();
  std::vector<std::uint32_t> offset(nv + 1, 0);
  for (const Tri& t : mesh.faces)
    if (valid(mesh, t))
      for (int e = 0; e < 3; ++e) ++offset[std::min(t[e], t[(e + 1) % 3]) + 1];
  std::partial_sum(offset.begin(), offset.end(), offset.begin());
  struct HalfEdge {
    std::uint32_t other;
    std::uint32_t face_dir;  // face << 1 | (1 when traversed from the smaller to the larger vertex)
  };
  std::vector<HalfEdge> edges(offset[nv]);
  {
    std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t f = 0; f < nf; ++f) {
      const Tri& t = mesh.faces[f];
      if (!valid(mesh, t)) continue;
      for (int e = 0; e < 3; ++e) {
        const std::uint32_t a = t[e], b = t[(e + 1) % 3];
        edges[fill[std::min(a, b)]++] = {std::max(a, b), std::uint32_t(f << 1) | (a < b ? 1u : 0u)};
      }
    }
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 4096),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t v = r.begin(); v != r.end(); ++v)
                        std::sort(edges.begin() + offset[v], edges.begin() + offset[v + 1],
                                  [](const HalfEdge& x, const HalfEdge& y) { return x.other < y.other; });
                    });
  DisjointSets sets(nf);
  for (std::size_t v = 0; v < nv; ++v) {
    for (std::uint32_t i = offset[v]; i < offset[v + 1];) {
      std::uint32_t j = i + 1;
      while (j < offset[v + 1] && edges[j].other == edges[i].other) ++j;
      const std::uint32_t uses = j - i;
      if (uses == 1)
        ++out.boundary_edges;
      else if (uses > 2)
        ++out.nonmanifold_edges;
      else if ((edges[i].face_dir & 1u) == (edges[i + 1].face_dir & 1u))
        ++out.misoriented_edges;
      const bool bad = uses > 2 || (uses == 1 && !open_borders) ||
                       (uses == 2 && (edges[i].face_dir & 1u) == (edges[i + 1].face_dir & 1u));
      if (faulty && bad)
        for (std::uint32_t k = i; k < j; ++k) faulty->push_back(edges[k].face_dir >> 1);
      for (std::uint32_t k = i + 1; k < j; ++k) sets.unite(edges[i].face_dir >> 1, edges[k].face_dir >> 1);
      i = j;
    }
  }
  for (std::size_t f = 0; f < nf; ++f)
    if (valid(mesh, mesh.faces[f]) && sets.find(std::uint32_t(f)) == f) ++out.shells;
}

//! Pairs of triangles whose boxes share a cell of a uniform grid (cells about twice the median
//! triangle size, so a triangle overlaps a few cells) are tested exactly; a pair is tested only in
//! the cell holding the low corner of the intersection of their boxes, so once.
std::uint64_t count_self_intersections(const Mesh& mesh, const Box3f& bounds,
                                       std::vector<std::uint32_t>* faulty = nullptr) {
  std::mutex faulty_mutex;
  const std::size_t nf = mesh.faces.size();
  std::vector<Box3f> boxes(nf);
  std::vector<float> sizes;
  sizes.reserve(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    if (!valid(mesh, mesh.faces[f])) continue;
    for (std::uint32_t v : mesh.faces[f]) boxes[f].add(mesh.vertices[v]);
    const Vec3f d = boxes[f].hi - boxes[f].lo;
    sizes.push_back(std::max({d.x, d.y, d.z}));
  }
  if (sizes.empty()) return 0;
  std::nth_element(sizes.begin(), sizes.begin() + sizes.size() / 2, sizes.end());
  const Vec3f extent = bounds.hi - bounds.lo;
  const double span = std::max({double(extent.x), double(extent.y), double(extent.z), 1e-30});
  double cell = std::max(2.0 * sizes[sizes.size() / 2], span * 1e-6);
  cell = std::max(cell, span / double(1 << 20));  // cell coordinates fit 21 bits
  const Vec3d origin = static_cast<Vec3d>(bounds.lo);
  auto cell_of = [&](const Vec3f& p, int axis) {
    return std::uint64_t(std::clamp((double(p[axis]) - origin[axis]) / cell, 0.0, double((1 << 21) - 1)));
  };
  auto key = [](std::uint64_t x, std::uint64_t y, std::uint64_t z) { return x << 42 | y << 21 | z; };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> entries;
  entries.reserve(nf * 3);
  for (std::size_t f = 0; f < nf; ++f) {
    if (boxes[f].empty()) continue;
    const std::uint64_t x0 = cell_of(boxes[f].lo, 0), x1 = cell_of(boxes[f].hi, 0);
    const std::uint64_t y0 = cell_of(boxes[f].lo, 1), y1 = cell_of(boxes[f].hi, 1);
    const std::uint64_t z0 = cell_of(boxes[f].lo, 2), z1 = cell_of(boxes[f].hi, 2);
    for (std::uint64_t x = x0; x <= x1; ++x)
      for (std::uint64_t y = y0; y <= y1; ++y)
        for (std::uint64_t z = z0; z <= z1; ++z) entries.emplace_back(key(x, y, z), std::uint32_t(f));
  }
  tbb::parallel_sort(entries.begin(), entries.end());
  std::vector<std::size_t> starts;
  for (std::size_t i = 0; i < entries.size(); ++i)
    if (i == 0 || entries[i].first != entries[i - 1].first) starts.push_back(i);
  starts.push_back(entries.size());
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, starts.size() - 1, 256), std::uint64_t(0),
      [&](const tbb::blocked_range<std::size_t>& r, std::uint64_t count) {
        for (std::size_t c = r.begin(); c != r.end(); ++c) {
          const std::uint64_t here = entries[starts[c]].first;
          for (std::size_t i = starts[c]; i < starts[c + 1]; ++i)
            for (std::size_t j = i + 1; j < starts[c + 1]; ++j) {
              const Box3f& a = boxes[entries[i].second];
              const Box3f& b = boxes[entries[j].second];
              const Vec3f lo = cwise_max(a.lo, b.lo), hi = cwise_min(a.hi, b.hi);
              if (lo.x > hi.x || lo.y > hi.y || lo.z > hi.z) continue;
              if (key(cell_of(lo, 0), cell_of(lo, 1), cell_of(lo, 2)) != here) continue;
              if (triangles_intersect(mesh.vertices, mesh.faces[entries[i].second],
                                      mesh.faces[entries[j].second])) {
                ++count;
                if (faulty) {
                  const std::lock_guard lock(faulty_mutex);
                  faulty->push_back(entries[i].second);
                  faulty->push_back(entries[j].second);
                }
              }
            }
        }
        return count;
      },
      [](std::uint64_t a, std::uint64_t b) { return a + b; });
}

}  // namespace

std::vector<std::uint32_t> faulty_triangles(const Mesh& mesh, bool open_borders) {
  if (mesh.faces.size() >= (std::size_t(1) << 30))
    throw InvalidInput("faulty_triangles: more than 2^30 triangles");
  std::vector<std::uint32_t> faulty;
  Box3f bounds;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    if (!valid(mesh, mesh.faces[f])) {
      faulty.push_back(std::uint32_t(f));
      continue;
    }
    for (std::uint32_t v : mesh.faces[f]) bounds.add(mesh.vertices[v]);
  }
  PrintCheck counts;
  check_edges(mesh, counts, &faulty, open_borders);
  count_self_intersections(mesh, bounds, &faulty);
  std::sort(faulty.begin(), faulty.end());
  faulty.erase(std::unique(faulty.begin(), faulty.end()), faulty.end());
  return faulty;
}

PrintCheck check_printable(const Mesh& mesh, const PrintCheckOptions& options) {
  // Half-edge offsets are 32-bit: 3 per triangle.
  if (mesh.faces.size() >= (std::size_t(1) << 30))
    throw InvalidInput("check_printable: more than 2^30 triangles");
  PrintCheck out;
  out.triangles = mesh.faces.size();
  std::vector<char> used(mesh.vertices.size(), 0);
  for (const Tri& t : mesh.faces) {
    if (!valid(mesh, t)) {
      ++out.degenerate_triangles;
      continue;
    }
    for (std::uint32_t v : t) {
      used[v] = 1;
      out.bounds.add(mesh.vertices[v]);
    }
  }
  out.vertices = std::uint64_t(std::count(used.begin(), used.end(), 1));
  // Volume by the divergence theorem: the sum of signed tetrahedra to a reference point (the box
  // centre, which keeps the terms small), in double.
  const Vec3d ref = static_cast<Vec3d>(out.bounds.center());
  for (const Tri& t : mesh.faces) {
    if (!valid(mesh, t)) continue;
    const Vec3d a = static_cast<Vec3d>(mesh.vertices[t[0]]) - ref;
    const Vec3d b = static_cast<Vec3d>(mesh.vertices[t[1]]) - ref;
    const Vec3d c = static_cast<Vec3d>(mesh.vertices[t[2]]) - ref;
    const Vec3d n = cross(b - a, c - a);
    out.area += 0.5 * norm(n);
    out.volume += dot(a, cross(b, c)) / 6.0;
  }
  check_edges(mesh, out);
  if (options.self_intersections) out.self_intersections = count_self_intersections(mesh, out.bounds);
  return out;
}

}  // namespace skinbank::print
