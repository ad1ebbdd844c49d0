#include "compute/print/print_decimation.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/combinable.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <span>
#include <unordered_map>
#include <utility>

#include "compute/embree_scene.h"
#include "compute/print/print_check.h"
#include "compute/print/print_units.h"

namespace skinbank::print {
namespace {

struct DeviationSums {
  double max = 0, sum = 0;
};

// The distance of each of the vertices `points` from the triangles `faces` over `vertices`: most are
// within a few tolerances, so each query starts with that radius and only the rare miss searches
// everywhere.
void measure(const std::vector<Vec3f>& vertices, const std::vector<Tri>& faces,
             const std::vector<std::uint32_t>& points, double tolerance, Decimation& d) {
  const TriangleScene scene(TriangleScene::Borrow{}, vertices, faces, TriangleScene::Build::Medium);
  const float near_radius = float(4 * tolerance);
  tbb::combinable<DeviationSums> sums;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 4096), [&](const auto& range) {
    DeviationSums& s = sums.local();
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const Vec3f& p = vertices[points[i]];
      ClosestPoint c = scene.closest_point(p, near_radius);
      if (!c.found) c = scene.closest_point(p, std::numeric_limits<float>::infinity());
      const double distance = c.found ? double(c.distance) : std::numeric_limits<double>::infinity();
      s.max = std::max(s.max, distance);
      s.sum += distance;
    }
  });
  const DeviationSums all = sums.combine([](const DeviationSums& a, const DeviationSums& b) {
    return DeviationSums{std::max(a.max, b.max), a.sum + b.sum};
  });
  d.max_deviation_mm = all.max;
  d.mean_deviation_mm = points.empty() ? 0.0 : all.sum / double(points.size());
}

std::vector<std::uint32_t> referenced_vertices(const Mesh& mesh) {
  std::vector<bool> used(mesh.vertices.size(), false);
  for (const Tri& t : mesh.faces)
    for (std::uint32_t v : t) used[v] = true;
  std::vector<std::uint32_t> list;
  for (std::size_t v = 0; v < used.size(); ++v)
    if (used[v]) list.push_back(std::uint32_t(v));
  return list;
}

}  // namespace

namespace {

// Blocks of this many tolerances along each axis are simplified one by one, their borders locked, so
// that they can run in parallel and a block whose result fails the check can be done again alone:
// split into eight, down to blocks of 1/2^kSplits of that size, the faulty ones of which are put back
// as they were. Simplification cannot fold the mesh where it does not touch it, so the faults stay
// where they arose.
constexpr double kBlockTolerances = 200;
constexpr int kSplits = 4;
constexpr int kRepairRounds = 12;

struct BlockPass {
  std::vector<Tri> faces;
  std::vector<std::uint32_t> block;  //!< of each face
  double bound = 0;
};

struct Block {
  std::vector<Tri> original, result;
  Vec3d origin;
  double size = 0;
  int depth = 0;
  bool put_back = false, split = false;
  double bound = 0;
};

// One block's triangles simplified with their border locked (global vertex indices in and out).
std::vector<Tri> simplify_block(const std::vector<Vec3f>& vertices, std::span<const Tri> faces,
                                double tolerance, double& bound) {
  std::vector<std::uint32_t> global;
  std::vector<Vec3f> local_vertices;
  std::vector<Tri> local(faces.size());
  std::unordered_map<std::uint32_t, std::uint32_t> index;
  index.reserve(faces.size());
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto [it, added] = index.try_emplace(faces[f][k], std::uint32_t(global.size()));
      if (added) {
        global.push_back(faces[f][k]);
        local_vertices.push_back(vertices[faces[f][k]]);
      }
      local[f][k] = it->second;
    }
  const float scale = meshopt_simplifyScale(&local_vertices[0].x, local_vertices.size(), sizeof(Vec3f));
  std::vector<Tri> kept(local.size());
  float error = 0;
  // A target of no triangles: the tolerance alone ends the collapse. Collapses that would flip a
  // triangle are refused by the simplifier; those that make an edge non-manifold or the surface
  // intersect itself are not, which the check after the pass catches.
  const std::size_t n = meshopt_simplify(
      reinterpret_cast<unsigned int*>(kept.data()), reinterpret_cast<const unsigned int*>(local.data()),
      3 * local.size(), &local_vertices[0].x, local_vertices.size(), sizeof(Vec3f), 0,
      float(tolerance / double(std::max(scale, 1e-30f))), meshopt_SimplifyLockBorder, &error);
  kept.resize(n / 3);
  for (Tri& t : kept)
    for (std::uint32_t& v : t) v = global[v];
  bound = double(error) * double(scale);
  return kept;
}

// Groups the faces into blocks of cells `cell` wide from `origin`, by their centroids.
std::vector<Block> make_blocks(const std::vector<Vec3f>& vertices, std::span<const Tri> faces,
                               const Vec3d& origin, double cell, int depth) {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(faces.size());
  tbb::parallel_for(std::size_t(0), faces.size(), [&](std::size_t f) {
    const Vec3d c = (static_cast<Vec3d>(vertices[faces[f][0]]) + static_cast<Vec3d>(vertices[faces[f][1]]) +
                     static_cast<Vec3d>(vertices[faces[f][2]])) /
                    3.0;
    const auto axis = [&](double v, double o) {
      return std::uint64_t(std::clamp(std::floor((v - o) / cell), 0.0, double((1 << 21) - 1)));
    };
    keyed[f] = {axis(c.x, origin.x) << 42 | axis(c.y, origin.y) << 21 | axis(c.z, origin.z),
                std::uint32_t(f)};
  });
  tbb::parallel_sort(keyed.begin(), keyed.end());
  std::vector<Block> blocks;
  for (std::size_t i = 0; i < keyed.size(); ++i) {
    if (i == 0 || keyed[i].first != keyed[i - 1].first) {
      Block b;
      const std::uint64_t k = keyed[i].first, mask = (1u << 21) - 1;
      b.origin = origin + Vec3d{double(k >> 42), double((k >> 21) & mask), double(k & mask)} * cell;
      b.size = cell;
      b.depth = depth;
      blocks.push_back(std::move(b));
    }
    blocks.back().original.push_back(faces[keyed[i].second]);
  }
  return blocks;
}

void simplify_blocks(const std::vector<Vec3f>& vertices, std::vector<Block>& blocks, std::size_t first,
                     double tolerance) {
  tbb::parallel_for(first, blocks.size(), [&](std::size_t b) {
    blocks[b].result = simplify_block(vertices, blocks[b].original, tolerance, blocks[b].bound);
  });
}

// The faces simplified block by block over a grid of cells `cell` wide starting at `origin`; the
// blocks whose results the check finds faults in are split and done again, or put back.
// The faulty triangles of the assembled pass (indices into pass.faces). With `changed` (per block,
// true for those done again or put back since the last check), only the triangles whose boxes meet
// the cells (of size `cell`) that the changed blocks' triangles' boxes meet are checked, as a part cut
// out of the mesh: every fault the change can make involves a changed triangle and triangles touching
// or crossing it, and the rest was checked before.
std::vector<std::uint32_t> faults_near(const std::vector<Vec3f>& vertices, const BlockPass& pass,
                                       const std::vector<bool>& changed, double cell) {
  if (changed.empty()) return faulty_triangles(Mesh{vertices, pass.faces});
  Box3f all;
  std::vector<Box3f> boxes(pass.faces.size());
  for (std::size_t f = 0; f < pass.faces.size(); ++f) {
    for (std::uint32_t v : pass.faces[f]) boxes[f].add(vertices[v]);
    all.add(boxes[f]);
  }
  const Vec3d lo = static_cast<Vec3d>(all.lo);
  const Vec3d ext = static_cast<Vec3d>(all.hi - all.lo);
  const std::int64_t n[3] = {std::int64_t(ext.x / cell) + 1, std::int64_t(ext.y / cell) + 1,
                             std::int64_t(ext.z / cell) + 1};
  if (double(n[0]) * double(n[1]) * double(n[2]) > double(1 << 24))
    return faulty_triangles(Mesh{vertices, pass.faces});
  std::vector<char> flagged(std::size_t(n[0] * n[1] * n[2]), 0);
  const auto cells = [&](const Box3f& b, auto&& visit) {
    std::int64_t a[3], z[3];
    const double blo[3] = {b.lo.x, b.lo.y, b.lo.z}, bhi[3] = {b.hi.x, b.hi.y, b.hi.z},
                 o[3] = {lo.x, lo.y, lo.z};
    for (int k = 0; k < 3; ++k) {
      a[k] = std::clamp<std::int64_t>(std::int64_t((blo[k] - o[k]) / cell), 0, n[k] - 1);
      z[k] = std::clamp<std::int64_t>(std::int64_t((bhi[k] - o[k]) / cell), 0, n[k] - 1);
    }
    for (std::int64_t k = a[2]; k <= z[2]; ++k)
      for (std::int64_t j = a[1]; j <= z[1]; ++j)
        for (std::int64_t i = a[0]; i <= z[0]; ++i)
          if (visit(std::size_t((k * n[1] + j) * n[0] + i))) return true;
    return false;
  };
  for (std::size_t f = 0; f < pass.faces.size(); ++f)
    if (changed[pass.block[f]]) cells(boxes[f], [&](std::size_t c) { return (flagged[c] = 1, false); });
  Mesh part;
  part.vertices = vertices;
  std::vector<std::uint32_t> index;
  for (std::size_t f = 0; f < pass.faces.size(); ++f)
    if (cells(boxes[f], [&](std::size_t c) { return flagged[c] != 0; })) {
      part.faces.push_back(pass.faces[f]);
      index.push_back(std::uint32_t(f));
    }
  std::vector<std::uint32_t> faulty = faulty_triangles(part, true);
  for (std::uint32_t& f : faulty) f = index[f];
  return faulty;
}

// The vertices in `kept` must survive: a block whose result lost one is treated as faulty.
BlockPass simplify_in_blocks(const std::vector<Vec3f>& vertices, const std::vector<Tri>& faces,
                             const Vec3d& origin, double cell, double tolerance,
                             std::span<const std::uint32_t> kept) {
  std::vector<Block> blocks = make_blocks(vertices, faces, origin, cell, 0);
  simplify_blocks(vertices, blocks, 0, tolerance);
  BlockPass pass;
  const auto assemble = [&] {
    pass.faces.clear();
    pass.block.clear();
    for (std::size_t b = 0; b < blocks.size(); ++b) {
      if (blocks[b].split) continue;
      const std::vector<Tri>& use = blocks[b].put_back ? blocks[b].original : blocks[b].result;
      pass.faces.insert(pass.faces.end(), use.begin(), use.end());
      pass.block.insert(pass.block.end(), use.size(), std::uint32_t(b));
    }
  };
  assemble();
  std::vector<bool> changed_block;  // empty: check the whole mesh
  for (int round = 0; round < kRepairRounds; ++round) {
    std::vector<std::uint32_t> faulty_blocks;
    for (std::uint32_t f : faults_near(vertices, pass, changed_block, cell / double(1 << kSplits)))
      faulty_blocks.push_back(pass.block[f]);
    for (std::uint32_t v : kept)
      for (std::size_t b = 0; b < blocks.size(); ++b) {
        const Block& k = blocks[b];
        const auto has = [v](const std::vector<Tri>& faces) {
          return std::any_of(faces.begin(), faces.end(),
                             [v](const Tri& t) { return t[0] == v || t[1] == v || t[2] == v; });
        };
        if (!k.split && !k.put_back && has(k.original) && !has(k.result))
          faulty_blocks.push_back(std::uint32_t(b));
      }
    std::sort(faulty_blocks.begin(), faulty_blocks.end());
    faulty_blocks.erase(std::unique(faulty_blocks.begin(), faulty_blocks.end()), faulty_blocks.end());
    const std::size_t first_new = blocks.size();
    bool changed = false;
    changed_block.assign(blocks.size(), false);
    for (std::uint32_t b : faulty_blocks) {
      if (blocks[b].put_back) continue;  // a fault of the mesh as it came, or beside it
      changed = true;
      if (blocks[b].depth >= kSplits) {
        blocks[b].put_back = true;
        changed_block[b] = true;
        continue;
      }
      blocks[b].split = true;
      std::vector<Block> children = make_blocks(vertices, blocks[b].original, blocks[b].origin,
                                                0.5 * blocks[b].size, blocks[b].depth + 1);
      std::vector<Tri>().swap(blocks[b].original);
      std::vector<Tri>().swap(blocks[b].result);
      for (Block& c : children) blocks.push_back(std::move(c));
    }
    if (!changed) break;
    changed_block.resize(blocks.size(), true);  // the new blocks
    simplify_blocks(vertices, blocks, first_new, tolerance);
    assemble();
  }
  for (const Block& b : blocks)
    if (!b.split && !b.put_back) pass.bound = std::max(pass.bound, b.bound);
  return pass;
}

}  // namespace

Decimation decimate_print(Mesh& mesh, double tolerance_mm) {
  if (!(tolerance_mm > 0) || !std::isfinite(tolerance_mm))
    throw InvalidInput("the decimation tolerance must be positive");
  if (mesh.faces.empty() || mesh.vertices.empty())
    throw InvalidInput("the mesh has no triangles to decimate");
  Decimation d;
  d.tolerance_mm = tolerance_mm;
  d.triangles_before = mesh.faces.size();
  const std::vector<std::uint32_t> before = referenced_vertices(mesh);
  Box3f box;
  std::uint32_t lowest = before.front(), highest = before.front();
  for (std::uint32_t v : before) {
    box.add(mesh.vertices[v]);
    if (mesh.vertices[v].y < mesh.vertices[lowest].y) lowest = v;
    if (mesh.vertices[v].y > mesh.vertices[highest].y) highest = v;
  }
  // The part's height is measured between these two: they are kept, so decimation does not change it.
  const std::uint32_t extremes[2] = {lowest, highest};
  const double cell = kBlockTolerances * tolerance_mm;
  // Two passes over grids offset by half a block: the second simplifies what the first kept locked
  // along its block borders.
  for (const double shift : {0.0, 0.5}) {
    const Vec3d origin = static_cast<Vec3d>(box.lo) - Vec3d{1, 1, 1} * (shift * cell);
    BlockPass pass = simplify_in_blocks(mesh.vertices, mesh.faces, origin, cell, tolerance_mm, extremes);
    mesh.faces = std::move(pass.faces);
    d.bound_mm = std::max(d.bound_mm, pass.bound);
  }
  if (mesh.faces.empty()) throw SolverError("decimation left no triangles");
  mesh.faces.shrink_to_fit();
  d.triangles_after = mesh.faces.size();
  // Every vertex of the mesh before decimation is still in the array (removed ones are merely
  // unreferenced), so each is measured against the decimated surface before they are dropped.
  mesh.vertices.reserve(mesh.vertices.size() + 1);  // Embree's borrowed arrays: one element of slack
  measure(mesh.vertices, mesh.faces, before, tolerance_mm, d);
  drop_unreferenced(mesh);
  return d;
}

}  // namespace skinbank::print
