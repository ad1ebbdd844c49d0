#include "benchmarks/scan_degradation.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <numeric>
#include <queue>
#include <random>
#include <span>
#include <string>
#include <utility>

namespace skinbank::bench {
namespace {

// Uniform doubles in [0, 1) from 53 bits of a fixed, fully specified engine: std::mt19937_64's output
// sequence is defined by the standard, unlike uniform_real_distribution's.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  //! An integer in [0, n), n > 0.
  std::size_t below(std::size_t n) {
    return std::min(n - 1, static_cast<std::size_t>(uniform() * static_cast<double>(n)));
  }

 private:
  std::mt19937_64 engine_;
};

void check_length(double value, const char* what, bool positive) {
  if (!std::isfinite(value) || value < 0.0 || (positive && value == 0.0))
    throw InvalidInput(std::string("scan degradation: ") + what +
                       (positive ? " must be finite and > 0" : " must be finite and >= 0"));
}

double triangle_area(const Mesh& m, const Tri& t) {
  const Vec3d a(m.vertices[t[0]]), b(m.vertices[t[1]]), c(m.vertices[t[2]]);
  return 0.5 * norm(cross(b - a, c - a));
}

// Undirected edges of the faces with the number of faces using each, sorted by (min, max).
std::vector<std::pair<std::uint64_t, std::uint32_t>> edge_uses(std::span<const Tri> faces) {
  std::vector<std::uint64_t> keys;
  keys.reserve(3 * faces.size());
  for (const Tri& t : faces)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = t[k], b = t[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      keys.push_back((std::uint64_t{a} << 32) | b);
    }
  std::sort(keys.begin(), keys.end());
  std::vector<std::pair<std::uint64_t, std::uint32_t>> uses;
  for (std::uint64_t key : keys) {
    if (uses.empty() || uses.back().first != key) uses.push_back({key, 0});
    ++uses.back().second;
  }
  return uses;
}

// Vertex adjacency with edge lengths (compressed rows), for Dijkstra on the edge graph.
struct EdgeGraph {
  std::vector<std::uint32_t> offsets, neighbours;
  std::vector<double> lengths;

  EdgeGraph(const Mesh& m, const std::vector<std::pair<std::uint64_t, std::uint32_t>>& edges) {
    offsets.assign(m.vertices.size() + 1, 0);
    for (const auto& [key, uses] : edges) {
      ++offsets[(key >> 32) + 1];
      ++offsets[(key & 0xffffffffu) + 1];
    }
    std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
    neighbours.resize(offsets.back());
    lengths.resize(offsets.back());
    std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (const auto& [key, uses] : edges) {
      const auto a = static_cast<std::uint32_t>(key >> 32), b = static_cast<std::uint32_t>(key & 0xffffffffu);
      const double len = norm(Vec3d(m.vertices[a]) - Vec3d(m.vertices[b]));
      neighbours[fill[a]] = b;
      lengths[fill[a]++] = len;
      neighbours[fill[b]] = a;
      lengths[fill[b]++] = len;
    }
  }

  //! Distances from the seeds (vertex, initial distance); exploration stops beyond `limit`.
  std::vector<double> dijkstra(const std::vector<std::pair<std::uint32_t, double>>& seeds,
                               double limit) const {
    std::vector<double> dist(offsets.size() - 1, std::numeric_limits<double>::infinity());
    using Item = std::pair<double, std::uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    for (const auto& [v, d] : seeds)
      if (d < dist[v]) queue.push({dist[v] = d, v});
    while (!queue.empty()) {
      const auto [d, v] = queue.top();
      queue.pop();
      if (d > dist[v] || d > limit) continue;
      for (std::uint32_t k = offsets[v]; k < offsets[v + 1]; ++k) {
        const double nd = d + lengths[k];
        if (nd < dist[neighbours[k]]) queue.push({dist[neighbours[k]] = nd, neighbours[k]});
      }
    }
    return dist;
  }
};

std::vector<Vec3d> area_weighted_normals(const Mesh& m) {
  std::vector<Vec3d> normals(m.vertices.size());
  for (const Tri& t : m.faces) {
    const Vec3d a(m.vertices[t[0]]), b(m.vertices[t[1]]), c(m.vertices[t[2]]);
    const Vec3d fn = cross(b - a, c - a);
    for (std::uint32_t v : t) normals[v] += fn;
  }
  for (Vec3d& n : normals) n = normalized(n);
  return normals;
}

void validate(const Mesh& clean, const DegradeOptions& o) {
  if (clean.faces.empty()) throw InvalidInput("scan degradation: the input mesh has no faces");
  for (const Vec3f& p : clean.vertices)
    if (!is_finite(p)) throw InvalidInput("scan degradation: input has a non-finite vertex coordinate");
  for (const Tri& t : clean.faces) {
    for (std::uint32_t v : t)
      if (v >= clean.vertices.size())
        throw InvalidInput("scan degradation: face index " + std::to_string(v) + " >= vertex count " +
                           std::to_string(clean.vertices.size()));
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0])
      throw InvalidInput("scan degradation: a face repeats a vertex");
  }
  if (o.holes < 0) throw InvalidInput("scan degradation: holes must be >= 0");
  if (o.outliers < 0) throw InvalidInput("scan degradation: outliers must be >= 0");
  if (o.holes > 0 && o.hole_radii.empty())
    throw InvalidInput("scan degradation: holes need at least one radius");
  for (double r : o.hole_radii) check_length(r, "hole radius", true);
  check_length(o.ripple_amplitude, "ripple amplitude", false);
  if (o.ripple_amplitude > 0.0) check_length(o.ripple_period, "ripple period", true);
  check_length(o.outlier_distance, "outlier distance", false);
  for (int k = 0; k < 3; ++k)
    if (!(o.hole_region[k] >= 0 && o.hole_region[k] < o.hole_region[k + 3] && o.hole_region[k + 3] <= 1))
      throw InvalidInput("scan degradation: hole region must be 0 <= lo < hi <= 1 on every axis");
}

// Step 2: cuts one hole of radius r; returns false (mesh unchanged) if no admissible centre was found.
bool cut_hole(Mesh& m, double r, const Box3f& region, bool restricted, Random& random, HoleReport& report) {
  const auto edges = edge_uses(m.faces);
  const EdgeGraph graph(m, edges);
  std::vector<std::pair<std::uint32_t, double>> boundary;
  double length_sum = 0.0;
  for (const auto& [key, uses] : edges) {
    const auto a = static_cast<std::uint32_t>(key >> 32), b = static_cast<std::uint32_t>(key & 0xffffffffu);
    length_sum += norm(Vec3d(m.vertices[a]) - Vec3d(m.vertices[b]));
    if (uses == 1) {
      boundary.push_back({a, 0.0});
      boundary.push_back({b, 0.0});
    }
  }
  // Removed faces reach up to one edge beyond the radius; the margin keeps a strip of at least a few
  // faces between the hole and any existing boundary so the hole is its own loop.
  const double margin = 0.25 * r + 3.0 * length_sum / static_cast<double>(edges.size());
  const double needed = r + margin;
  const std::vector<double> to_boundary = graph.dijkstra(boundary, std::numeric_limits<double>::infinity());

  std::vector<double> cumulative_area(m.faces.size());
  double total = 0.0;
  for (std::size_t f = 0; f < m.faces.size(); ++f) cumulative_area[f] = total += triangle_area(m, m.faces[f]);

  // A restricted region rejects more centres; the default region rejects none (same random stream).
  const int attempts = restricted ? 4000 : 200;
  for (int attempt = 0; attempt < attempts; ++attempt) {
    const double pick = random.uniform() * total;
    const std::size_t f = std::min<std::size_t>(
        m.faces.size() - 1,
        std::upper_bound(cumulative_area.begin(), cumulative_area.end(), pick) - cumulative_area.begin());
    // Uniform point in the triangle (Turk, "Generating random points in triangles", Graphics Gems 1990).
    const double s = std::sqrt(random.uniform()), t = random.uniform();
    const Tri& tri = m.faces[f];
    const Vec3d a(m.vertices[tri[0]]), b(m.vertices[tri[1]]), c(m.vertices[tri[2]]);
    const Vec3d p = a * (1.0 - s) + b * (s * (1.0 - t)) + c * (s * t);
    if (restricted && (p.x < region.lo.x || p.y < region.lo.y || p.z < region.lo.z || p.x > region.hi.x ||
                       p.y > region.hi.y || p.z > region.hi.z))
      continue;
    std::vector<std::pair<std::uint32_t, double>> seeds;
    double clearance = std::numeric_limits<double>::infinity();
    for (std::uint32_t v : tri) {
      const double d = norm(Vec3d(m.vertices[v]) - p);
      seeds.push_back({v, d});
      clearance = std::min(clearance, to_boundary[v] + d);
    }
    if (clearance < needed) continue;

    const std::vector<double> dist = graph.dijkstra(seeds, r);
    std::vector<Tri> kept;
    kept.reserve(m.faces.size());
    report = HoleReport{Vec3f(p), r, 0.0, 0};
    for (const Tri& face : m.faces) {
      if (dist[face[0]] < r || dist[face[1]] < r || dist[face[2]] < r) {
        report.area += triangle_area(m, face);
        ++report.faces_removed;
      } else {
        kept.push_back(face);
      }
    }
    m.faces = std::move(kept);
    return true;
  }
  return false;
}

}  // namespace

DegradedScan degrade_scan(const Mesh& clean, const DegradeOptions& options) {
  validate(clean, options);
  DegradedScan out;
  DegradeReport& report = out.report;
  Mesh& m = out.mesh;
  m = clean;
  Random random(options.seed);

  Box3f box;
  for (const Vec3f& p : clean.vertices) box.add(p);
  const double size = box.diagonal();
  report.face_size = size;
  report.input_triangles = clean.faces.size();

  // 1. Decimation. target_error 1 (the whole extent) lets the triangle count alone stop the simplifier.
  if (options.target_triangles > 0 && options.target_triangles < m.faces.size()) {
    std::vector<std::uint32_t> indices(3 * m.faces.size());
    for (std::size_t f = 0; f < m.faces.size(); ++f)
      for (int k = 0; k < 3; ++k) indices[3 * f + k] = m.faces[f][k];
    std::vector<std::uint32_t> simplified(indices.size());
    float error = 0.f;
    const std::size_t count =
        meshopt_simplify(simplified.data(), indices.data(), indices.size(), &m.vertices[0].x,
                         m.vertices.size(), sizeof(Vec3f), 3 * options.target_triangles, 1.0f, 0, &error);
    m.faces.resize(count / 3);
    for (std::size_t f = 0; f < m.faces.size(); ++f)
      m.faces[f] = {simplified[3 * f], simplified[3 * f + 1], simplified[3 * f + 2]};
    report.simplify_error = error;
  }
  report.decimated_triangles = m.faces.size();

  // 2. Holes, with centres in the chosen part of the input's bounding box.
  const bool restricted = options.hole_region != std::array<double, 6>{0, 0, 0, 1, 1, 1};
  Box3f region;
  {
    const Vec3f ext = box.hi - box.lo;
    const auto& f = options.hole_region;
    region.lo = {box.lo.x + float(f[0]) * ext.x, box.lo.y + float(f[1]) * ext.y,
                 box.lo.z + float(f[2]) * ext.z};
    region.hi = {box.lo.x + float(f[3]) * ext.x, box.lo.y + float(f[4]) * ext.y,
                 box.lo.z + float(f[5]) * ext.z};
  }
  for (int h = 0; h < options.holes; ++h) {
    const double r = options.hole_radii[static_cast<std::size_t>(h) % options.hole_radii.size()] * size;
    HoleReport hole;
    if (cut_hole(m, r, region, restricted, random, hole)) report.holes.push_back(hole);
  }

  // 3. Unreferenced vertices, order kept.
  {
    constexpr std::uint32_t kUnused = 0xffffffffu;
    std::vector<std::uint32_t> remap(m.vertices.size(), kUnused);
    for (const Tri& t : m.faces)
      for (std::uint32_t v : t) remap[v] = 0;
    std::vector<Vec3f> kept;
    for (std::size_t v = 0; v < m.vertices.size(); ++v)
      if (remap[v] != kUnused) {
        remap[v] = static_cast<std::uint32_t>(kept.size());
        kept.push_back(m.vertices[v]);
      }
    report.vertices_removed = m.vertices.size() - kept.size();
    m.vertices = std::move(kept);
    for (Tri& t : m.faces)
      for (std::uint32_t& v : t) v = remap[v];
  }

  // 4. Scan-line ripples along the viewing direction z, as a function of the height y.
  report.ripple_amplitude = options.ripple_amplitude * size;
  report.ripple_period = options.ripple_period * size;
  if (report.ripple_amplitude > 0.0) {
    const double k = 2.0 * std::numbers::pi / report.ripple_period;
    for (Vec3f& p : m.vertices) p.z = static_cast<float>(p.z + report.ripple_amplitude * std::sin(k * p.y));
  }

  // 5. Outliers: distinct vertices (partial Fisher-Yates), each moved along its normal, random sign.
  report.outlier_distance = options.outlier_distance * size;
  const std::size_t outliers =
      std::min<std::size_t>(static_cast<std::size_t>(options.outliers), m.vertices.size());
  if (outliers > 0) {
    const std::vector<Vec3d> normals = area_weighted_normals(m);
    std::vector<std::uint32_t> order(m.vertices.size());
    std::iota(order.begin(), order.end(), 0u);
    for (std::size_t i = 0; i < outliers; ++i) {
      std::swap(order[i], order[i + random.below(order.size() - i)]);
      const std::uint32_t v = order[i];
      const double sign = random.uniform() < 0.5 ? -1.0 : 1.0;
      m.vertices[v] = Vec3f(Vec3d(m.vertices[v]) + normals[v] * (sign * report.outlier_distance));
      report.outlier_vertices.push_back(v);
    }
  }
  return out;
}

std::size_t count_boundary_loops(const Mesh& mesh) {
  for (const Tri& t : mesh.faces)
    for (std::uint32_t v : t)
      if (v >= mesh.vertices.size()) throw InvalidInput("count_boundary_loops: face index out of range");
  std::vector<std::uint32_t> parent(mesh.vertices.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  std::vector<char> on_boundary(mesh.vertices.size(), 0);
  for (const auto& [key, uses] : edge_uses(mesh.faces)) {
    if (uses != 1) continue;
    const auto a = static_cast<std::uint32_t>(key >> 32), b = static_cast<std::uint32_t>(key & 0xffffffffu);
    on_boundary[a] = on_boundary[b] = 1;
    parent[find(a)] = find(b);
  }
  std::size_t loops = 0;
  for (std::uint32_t v = 0; v < parent.size(); ++v) loops += on_boundary[v] && find(v) == v;
  return loops;
}

}  // namespace skinbank::bench
