#include "benchmarks/dense_scan.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace skinbank::bench {
namespace {

constexpr int kMaxLevels = 12;
constexpr std::size_t kGrain = 1024;  // elements per TBB task within a chunk

// Runs body(first, last) over [0, count) in parallel. Every index is written by exactly one call, so
// the result does not depend on how TBB splits the range.
template <class Body>
void parallel_range(std::size_t count, std::size_t grain, const Body& body) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, std::max<std::size_t>(grain, 1)),
                    [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
}

}  // namespace

DenseScanGenerator::DenseScanGenerator(Mesh input, const DenseOptions& options)
    : input_(std::move(input)), options_(options), noise_(options.seed, 1.0) {
  if (options.levels < 0 || options.levels > kMaxLevels)
    throw InvalidInput("dense scan: levels must be in [0, " + std::to_string(kMaxLevels) + "], got " +
                       std::to_string(options.levels));
  if (!std::isfinite(options.amplitude) || options.amplitude < 0.0)
    throw InvalidInput("dense scan: amplitude must be finite and >= 0");
  if (!std::isfinite(options.feature) || options.feature <= 0.0)
    throw InvalidInput("dense scan: feature size must be finite and > 0");
  if (options.chunk == 0) throw InvalidInput("dense scan: chunk must be > 0");
  const std::size_t nv = input_.vertices.size();
  for (const Vec3f& p : input_.vertices)
    if (!is_finite(p)) throw InvalidInput("dense scan: input has a non-finite vertex coordinate");
  for (const Tri& t : input_.faces)
    for (std::uint32_t v : t)
      if (v >= nv)
        throw InvalidInput("dense scan: face index " + std::to_string(v) + " >= vertex count " +
                           std::to_string(nv));
  n_ = 1u << options.levels;

  // Edge map: sort (key, corner) pairs so that edge ids follow (min, max) order whatever the face
  // order; sorting is deterministic because the keys of equal edges are equal.
  const std::size_t nf = input_.faces.size();
  std::vector<std::pair<std::uint64_t, std::uint64_t>> corners(3 * nf);
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = input_.faces[f][k], b = input_.faces[f][(k + 1) % 3];
      if (a > b) std::swap(a, b);
      corners[3 * f + k] = {(std::uint64_t{a} << 32) | b, 3 * f + k};
    }
  std::sort(corners.begin(), corners.end());
  face_edges_.resize(nf);
  double length_sum = 0.0;
  for (std::size_t i = 0; i < corners.size(); ++i) {
    if (i == 0 || corners[i].first != corners[i - 1].first) {
      const auto a = static_cast<std::uint32_t>(corners[i].first >> 32);
      const auto b = static_cast<std::uint32_t>(corners[i].first & 0xffffffffu);
      edge_vertices_.push_back({a, b});
      length_sum += norm(Vec3d(input_.vertices[b]) - Vec3d(input_.vertices[a]));
    }
    face_edges_[corners[i].second / 3][corners[i].second % 3] =
        static_cast<std::uint32_t>(edge_vertices_.size() - 1);
  }
  mean_edge_length_ = edge_vertices_.empty() ? 0.0 : length_sum / static_cast<double>(edge_vertices_.size());
  relief_scale_ = options.amplitude * mean_edge_length_;
  if (mean_edge_length_ > 0.0) noise_ = ReliefNoise(options.seed, options.feature * mean_edge_length_);

  // Area-weighted vertex normals: the sum of the unnormalised face normals (twice the face areas).
  normals_.assign(nv, Vec3d{});
  for (const Tri& t : input_.faces) {
    const Vec3d a(input_.vertices[t[0]]), b(input_.vertices[t[1]]), c(input_.vertices[t[2]]);
    const Vec3d fn = cross(b - a, c - a);
    for (std::uint32_t v : t) normals_[v] += fn;
  }
  for (Vec3d& nrm : normals_) nrm = normalized(nrm);

  // (n - 1) * (n - 2) is 0 for n = 1 and n = 2 even though n - 2 wraps for n = 1.
  const std::uint64_t n = n_;
  edge_base_ = nv;
  face_base_ = edge_base_ + edge_vertices_.size() * (n - 1);
  vertex_count_ = face_base_ + nf * ((n - 1) * (n - 2) / 2);
  triangle_count_ = nf * n * n;
  if (vertex_count_ > 0xffffffffull)
    throw InvalidInput("dense scan: the output would have " + std::to_string(vertex_count_) +
                       " vertices, more than 32-bit indices can address; use fewer levels");
}

// The point with barycentric weights (wa, wb, wc) on triangle (a, b, c), displaced along the
// interpolated normal by the relief. Edge points are always evaluated from the edge's (min, max)
// end points with weight 0 on a third vertex, so both faces of an edge get the same bits.
Vec3d DenseScanGenerator::point(std::uint32_t a, std::uint32_t b, std::uint32_t c, double wa, double wb,
                                double wc) const {
  const Vec3d p =
      Vec3d(input_.vertices[a]) * wa + Vec3d(input_.vertices[b]) * wb + Vec3d(input_.vertices[c]) * wc;
  if (relief_scale_ == 0.0) return p;
  const Vec3d nrm = normalized(normals_[a] * wa + normals_[b] * wb + normals_[c] * wc);
  return p + nrm * (relief_scale_ * noise_(p));
}

// Output index of grid point (i, j) of input face f: i steps from corner 0 towards corner 1, j steps
// from corner 0 towards corner 2 (0 <= i, j and i + j <= n).
std::uint32_t DenseScanGenerator::grid_index(std::uint32_t f, std::uint32_t i, std::uint32_t j) const {
  const std::uint32_t n = n_;
  const Tri& t = input_.faces[f];
  // The point `steps` segments from corner k along face edge k (corner k -> corner k+1).
  auto edge_point = [&](int k, std::uint32_t steps) {
    const std::uint32_t e = face_edges_[f][k];
    const std::uint32_t local = t[k] == edge_vertices_[e][0] ? steps - 1 : n - steps - 1;
    return static_cast<std::uint32_t>(edge_base_ + std::uint64_t{e} * (n - 1) + local);
  };
  if (j == 0) return i == 0 ? t[0] : (i == n ? t[1] : edge_point(0, i));
  if (i == 0) return j == n ? t[2] : edge_point(2, n - j);
  if (i + j == n) return edge_point(1, j);
  // Interior rows j = 1 .. n-2 hold n-1-j points each (i = 1 .. n-1-j).
  const std::uint64_t row_start = std::uint64_t{j - 1} * (n - 1) - std::uint64_t{j - 1} * j / 2;
  const std::uint64_t per_face = std::uint64_t{n - 1} * (n - 2) / 2;
  return static_cast<std::uint32_t>(face_base_ + f * per_face + row_start + (i - 1));
}

void DenseScanGenerator::generate_vertices(const VertexSink& sink) const {
  const std::uint32_t n = n_;
  const double inv_n = 1.0 / n;
  const std::size_t chunk = options_.chunk;
  std::vector<Vec3f> buffer;

  // Input vertices (displaced like every other point, so the relief has no lattice of fixed points).
  const std::size_t nv = input_.vertices.size();
  for (std::size_t first = 0; first < nv; first += chunk) {
    const std::size_t count = std::min(chunk, nv - first);
    buffer.resize(count);
    parallel_range(count, kGrain, [&](std::size_t lo, std::size_t hi) {
      for (std::size_t k = lo; k < hi; ++k) {
        const auto v = static_cast<std::uint32_t>(first + k);
        buffer[k] = Vec3f(point(v, v, v, 1.0, 0.0, 0.0));
      }
    });
    sink(buffer);
  }

  // Edge interior points, from the (min) end to the (max) end of every edge.
  const std::size_t per_edge = n - 1;
  if (per_edge > 0) {
    const std::size_t ne = edge_vertices_.size();
    const std::size_t edges_per_chunk = std::max<std::size_t>(1, chunk / per_edge);
    for (std::size_t first = 0; first < ne; first += edges_per_chunk) {
      const std::size_t count = std::min(edges_per_chunk, ne - first);
      buffer.resize(count * per_edge);
      parallel_range(count, kGrain / per_edge + 1, [&](std::size_t lo, std::size_t hi) {
        for (std::size_t k = lo; k < hi; ++k) {
          const auto [a, b] = edge_vertices_[first + k];
          for (std::uint32_t s = 1; s < n; ++s)
            buffer[k * per_edge + (s - 1)] = Vec3f(point(a, b, b, (n - s) * inv_n, s * inv_n, 0.0));
        }
      });
      sink(buffer);
    }
  }

  // Face interior points, row by row (j = 1 .. n-2, i = 1 .. n-1-j), matching grid_index.
  const std::size_t per_face = std::size_t{n - 1} * (n >= 2 ? n - 2 : 0) / 2;
  if (per_face > 0) {
    const std::size_t nf = input_.faces.size();
    const std::size_t faces_per_chunk = std::max<std::size_t>(1, chunk / per_face);
    for (std::size_t first = 0; first < nf; first += faces_per_chunk) {
      const std::size_t count = std::min(faces_per_chunk, nf - first);
      buffer.resize(count * per_face);
      parallel_range(count, kGrain / per_face + 1, [&](std::size_t lo, std::size_t hi) {
        for (std::size_t k = lo; k < hi; ++k) {
          const Tri& t = input_.faces[first + k];
          Vec3f* out = buffer.data() + k * per_face;
          for (std::uint32_t j = 1; j + 1 < n; ++j)
            for (std::uint32_t i = 1; i + j < n; ++i)
              *out++ = Vec3f(point(t[0], t[1], t[2], (n - i - j) * inv_n, i * inv_n, j * inv_n));
        }
      });
      sink(buffer);
    }
  }
}

void DenseScanGenerator::generate_triangles(const TriangleSink& sink) const {
  const std::uint32_t n = n_;
  const std::size_t per_face = std::size_t{n} * n;
  const std::size_t nf = input_.faces.size();
  const std::size_t faces_per_chunk = std::max<std::size_t>(1, options_.chunk / per_face);
  const std::size_t row = n + 1;  // grid table stride: index (i, j) at j * row + i
  std::vector<Tri> buffer;
  for (std::size_t first = 0; first < nf; first += faces_per_chunk) {
    const std::size_t count = std::min(faces_per_chunk, nf - first);
    buffer.resize(count * per_face);
    parallel_range(count, kGrain / per_face + 1, [&](std::size_t lo, std::size_t hi) {
      std::vector<std::uint32_t> grid(row * row);
      for (std::size_t k = lo; k < hi; ++k) {
        const auto f = static_cast<std::uint32_t>(first + k);
        for (std::uint32_t j = 0; j <= n; ++j)
          for (std::uint32_t i = 0; i + j <= n; ++i) grid[j * row + i] = grid_index(f, i, j);
        Tri* out = buffer.data() + k * per_face;
        // Row j: the "upward" triangle at every i, and the "downward" one between two upward ones.
        // Both have the parent's orientation (corner 0 -> 1 -> 2 is i, then j).
        for (std::uint32_t j = 0; j < n; ++j)
          for (std::uint32_t i = 0; i + j < n; ++i) {
            *out++ = {grid[j * row + i], grid[j * row + i + 1], grid[(j + 1) * row + i]};
            if (i + j + 1 < n)
              *out++ = {grid[j * row + i + 1], grid[(j + 1) * row + i + 1], grid[(j + 1) * row + i]};
          }
      }
    });
    sink(buffer);
  }
}

}  // namespace skinbank::bench
