#include "compute/print/printable_mesh.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <numeric>
#include <string>
#include <tuple>
#include <vector>

#include <meshoptimizer.h>
#include <tbb/parallel_sort.h>

#include "compute/print/mesh_shells.h"
#include "compute/print/relief_heightmap.h"

namespace skinbank::print {
namespace {

// Calibrated against /usr/bin/time -v on igea and the bunny: bytes per
// active voxel of the distance grid (value, leaf masks, partly filled leaves, the temporary grids of
// meshToVolume), and per surface cell of the output (VolumeToMesh's point/sign trees and our mesh).
constexpr double kBytesPerVoxel = 8.0;
constexpr double kBytesPerChunkVoxel = 16.0;
constexpr double kBytesPerSurfaceCell = 160.0;
constexpr double kFixedBytes = 64.0 * 1024 * 1024;  //!< libraries, the input copy's buffers
constexpr double kSolidBandVoxels = 3.0;            //!< half-width of the solid's narrow band, in voxels
//! Band beyond the shell's iso-value, in voxels: the meshing reads the corners of the cells the
//! iso-surface crosses, and as the distance changes by at most one voxel per voxel of offset, those
//! corners lie within sqrt(3) voxels beyond the iso-value.
constexpr double kShellExtraVoxels = 2.0;

void initialize_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

std::string mm(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g mm", v);
  return buf;
}

struct SurfaceStats {
  Box3f box;
  double area = 0;
  std::uint64_t triangles = 0;
};

// One pass over the triangles: bounds, area and count, every index checked.
SurfaceStats surface_stats(const SurfaceSource& surface) {
  SurfaceStats s;
  const auto& vertices = surface.vertices;
  surface.for_each_chunk([&](std::span<const Tri> faces) {
    for (const Tri& t : faces) {
      for (std::uint32_t v : t)
        if (v >= vertices.size())
          throw InvalidInput("face " + std::to_string(s.triangles) + " refers to vertex " +
                             std::to_string(v) + " of " + std::to_string(vertices.size()));
      const Vec3d a = static_cast<Vec3d>(vertices[t[0]]);
      const Vec3d b = static_cast<Vec3d>(vertices[t[1]]);
      const Vec3d c = static_cast<Vec3d>(vertices[t[2]]);
      s.area += 0.5 * norm(cross(b - a, c - a));
      for (std::uint32_t v : t) s.box.add(vertices[v]);
      ++s.triangles;
    }
  });
  if (s.triangles == 0) throw InvalidInput("the mesh has no triangles to print");
  return s;
}

void validate(const SurfaceSource& surface, const PrintOptions& o) {
  for (const Vec3f& p : surface.vertices)
    if (!is_finite(p)) throw InvalidInput("the mesh has a non-finite vertex coordinate");
  if (!(o.adaptivity >= 0 && o.adaptivity <= 1)) throw InvalidInput("the adaptivity must be in [0, 1]");
  if (o.mode == PrintMode::Shell && !(o.shell_mm > 0))
    throw InvalidInput("the shell thickness must be positive");
  if (o.mode == PrintMode::Solid && !(o.base_plate_mm > 0))
    throw InvalidInput("the base plate thickness must be positive");
  if (!(o.voxel_mm >= 0) || !std::isfinite(o.voxel_mm)) throw InvalidInput("the voxel size must be positive");
  if (!(o.min_shell_fraction >= 0 && o.min_shell_fraction <= 1))
    throw InvalidInput("the smallest shell kept must be a fraction in [0, 1] of the largest");
}

double default_voxel(const SurfaceStats& s, const PrintOptions& o) {
  const double height = std::max(double(s.box.hi.y) - double(s.box.lo.y), 1e-9);
  // The surface's own resolution: the edge of an equilateral triangle of its mean area. Voxels finer
  // than that add no detail of the surface, only work (the grid grows with the inverse cube of the
  // voxel); a dense surface is voxelised at height/600, a coarse one no coarser than height/300.
  const double edge =
      std::sqrt(4.0 * s.area / (std::sqrt(3.0) * double(std::max<std::uint64_t>(s.triangles, 1))));
  double h = std::clamp(edge, height / 600.0, height / 300.0);
  // Thin features must span a few voxels: the shell's half-thickness, the plate two voxels.
  if (o.mode == PrintMode::Shell)
    h = std::min(h, o.shell_mm / 4.0);
  else
    h = std::min(h, o.base_plate_mm / 3.0);
  return h;
}

MemoryEstimate estimate(const SurfaceStats& s, std::size_t triangles, const PrintOptions& o, double h) {
  MemoryEstimate e;
  e.voxel_mm = h;
  const Vec3d ext = static_cast<Vec3d>(s.box.hi - s.box.lo);
  if (o.mode == PrintMode::Shell) {
    // A band of half-width shell/2 + 3 voxels on both sides of the surface, plus the rims.
    const double band = 0.5 * o.shell_mm + kShellExtraVoxels * h;
    e.voxels = s.area * 2.0 * band / (h * h * h);
    const double chunk_fraction =
        std::min(1.0, double(o.chunk_triangles) / double(std::max<std::size_t>(triangles, 1)));
    const double surface_cells = 2.0 * s.area / (h * h);
    e.bytes = e.voxels * (kBytesPerVoxel + kBytesPerChunkVoxel * chunk_fraction) +
              surface_cells * kBytesPerSurfaceCell;
  } else {
    // The envelope (at most the whole surface), the back plate and the walls, each in a thin band,
    // plus the height map.
    const double depth = ext.z + o.base_plate_mm;
    const double sheet = s.area + ext.x * ext.y + 2.0 * (ext.x + ext.y) * depth;
    e.voxels = sheet * 2.0 * kSolidBandVoxels / (h * h);
    const double columns = (ext.x / h + 5) * (ext.y / h + 5);
    e.bytes = e.voxels * kBytesPerVoxel + (sheet / (h * h)) * kBytesPerSurfaceCell + columns * 6.0;
  }
  e.bytes += kFixedBytes;
  return e;
}

// ---------------------------------------------------------------------------------------------
// Shell: unsigned distance, chunk by chunk.

// The cost of the distance band is in the closest-point tests of every band voxel against the
// triangles near it, as many as there are triangles within a few voxels: a scan whose edges are
// about a voxel long puts dozens there. Simplifying the chunk first (edge collapse within
// `tolerance` voxels, its borders locked so that the chunks still meet and the open rims stay where
// they are) leaves far fewer, larger triangles and changes every distance by at most as much as the
// surface moved (the distance to a set changes by no more than the set does), so the iso-surface
// moves about that much, more only where its two sides meet over a gap about a shell wide. Returns
// the simplifier's own bound of the surface's move, in voxels.
double simplify_for_distance(const std::vector<openvdb::Vec3s>& points,
                             std::vector<openvdb::Vec3I>& triangles, double tolerance) {
  if (triangles.empty() || !(tolerance > 0)) return 0;
  const float scale = meshopt_simplifyScale(points[0].asPointer(), points.size(), sizeof(openvdb::Vec3s));
  if (!(scale > 0)) return 0;
  std::vector<openvdb::Vec3I> kept(triangles.size());
  float error = 0;
  const std::size_t n = meshopt_simplify(
      reinterpret_cast<unsigned int*>(kept.data()), reinterpret_cast<const unsigned int*>(triangles.data()),
      3 * triangles.size(), points[0].asPointer(), points.size(), sizeof(openvdb::Vec3s), 0,
      float(tolerance / scale), meshopt_SimplifyLockBorder, &error);
  if (n == 0) return 0;  // nothing left to measure from: keep the chunk as it came
  kept.resize(n / 3);
  triangles = std::move(kept);
  return double(error) * double(scale);
}

openvdb::FloatGrid::Ptr shell_distance(const SurfaceSource& surface, std::uint64_t total,
                                       const PrintOptions& o, double h, const ProgressFn& progress,
                                       PrintResult& report) {
  const openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(h);
  const float band_voxels = float(0.5 * o.shell_mm / h + kShellExtraVoxels);
  openvdb::FloatGrid::Ptr result;
  std::vector<std::uint32_t> local(surface.vertices.size(), std::numeric_limits<std::uint32_t>::max());
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> triangles;
  const std::size_t chunk = std::max<std::size_t>(o.chunk_triangles, 1);
  std::uint64_t done = 0;
  // The source's chunks are voxelised in pieces of at most o.chunk_triangles.
  surface.for_each_chunk([&](std::span<const Tri> faces) {
    for (std::size_t begin = 0; begin < faces.size(); begin += chunk) {
      const std::size_t end = std::min(faces.size(), begin + chunk);
      // The chunk's own compact vertex list, in index space (meshToVolume's adapter expects that).
      points.clear();
      triangles.clear();
      for (std::size_t f = begin; f < end; ++f) {
        openvdb::Vec3I tri;
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t v = faces[f][k];
          if (local[v] == std::numeric_limits<std::uint32_t>::max()) {
            local[v] = std::uint32_t(points.size());
            const Vec3f& p = surface.vertices[v];
            points.emplace_back(float(p.x / h), float(p.y / h), float(p.z / h));
          }
          tri[k] = local[v];
        }
        triangles.push_back(tri);
      }
      for (std::size_t f = begin; f < end; ++f)
        for (std::uint32_t v : faces[f]) local[v] = std::numeric_limits<std::uint32_t>::max();
      report.distance_bound_mm =
          std::max(report.distance_bound_mm,
                   simplify_for_distance(points, triangles, o.distance_tolerance_voxels) * h);
      report.distance_triangles += triangles.size();
      openvdb::tools::QuadAndTriangleDataAdapter<openvdb::Vec3s, openvdb::Vec3I> adapter(points, triangles);
      openvdb::FloatGrid::Ptr grid = openvdb::tools::meshToVolume<openvdb::FloatGrid>(
          adapter, *xform, band_voxels, band_voxels, openvdb::tools::UNSIGNED_DISTANCE_FIELD);
      // The distance to a union of triangles is the minimum of the distances to its parts.
      if (!result)
        result = grid;
      else
        openvdb::tools::compMin(*result, *grid);
      if (progress) progress("voxelising", done + end, total);
    }
    done += faces.size();
  });
  return result;
}

// ---------------------------------------------------------------------------------------------
// Solid: the level set of the extruded envelope, written column by column.
//
// Inside = columns of the footprint, between the plate z_p and the envelope H(i, j). The value is
// phi = max(z_p - z, z - H, f) with f = -h/2 at footprint columns next to an empty one (the wall sits
// half-way between the columns), so that linear interpolation along every grid edge places the
// surface where the piecewise-linear envelope is. Only a narrow band is written; signedFloodFill then
// sets the rest. Its scanline fill is right when every voxel next to a voxel of the other sign is
// active, so each column's active range spans, besides the plate band, all z between the lowest and
// highest top of itself and its 4 neighbours (the whole wall height at the footprint's border).

openvdb::FloatGrid::Ptr solid_level_set(const HeightMap& map, double z_plate, double h,
                                        const ProgressFn& progress) {
  const float w = float(kSolidBandVoxels * h);
  openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(w);
  grid->setTransform(openvdb::math::Transform::createLinearTransform(h));
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  auto acc = grid->getAccessor();
  const std::int64_t band = std::int64_t(std::ceil(kSolidBandVoxels)) + 1;
  const std::int64_t kp = std::int64_t(std::floor(z_plate / h));
  const std::int64_t di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
  for (std::int64_t j = 0; j < map.ny; ++j) {
    for (std::int64_t i = 0; i < map.nx; ++i) {
      const bool inside = map.covered(i, j);
      bool border = false, any_inside = inside;
      double top_lo = inside ? map.at(i, j) : std::numeric_limits<double>::infinity();
      double top_hi = inside ? map.at(i, j) : -std::numeric_limits<double>::infinity();
      for (int k = 0; k < 4; ++k) {
        if (map.covered(i + di[k], j + dj[k])) {
          any_inside = true;
          top_lo = std::min(top_lo, double(map.at(i + di[k], j + dj[k])));
          top_hi = std::max(top_hi, double(map.at(i + di[k], j + dj[k])));
        } else {
          border = true;
        }
      }
      if (!any_inside) continue;
      if (border || !inside) top_lo = z_plate;  // a wall: the whole height changes sign sideways
      const std::int64_t klo = std::min(kp, std::int64_t(std::floor(top_lo / h))) - band;
      const std::int64_t khi = std::int64_t(std::ceil(top_hi / h)) + band;
      const std::int64_t kplate_hi = kp + band + 1;
      const std::int64_t ktop_lo = std::int64_t(std::floor(top_lo / h)) - band;
      const double height = inside ? double(map.at(i, j)) : top_hi;
      const double side = inside ? (border ? -0.5 * h : -std::numeric_limits<double>::infinity()) : 0.5 * h;
      const openvdb::Int32 x = openvdb::Int32(map.i0 + i), y = openvdb::Int32(map.j0 + j);
      for (std::int64_t k = klo; k <= khi; ++k) {
        if (k > kplate_hi && k < ktop_lo) continue;  // deep inside: left to the flood fill
        const double z = double(k) * h;
        double phi = std::max({z_plate - z, z - height, side});
        phi = std::clamp(phi, -double(w), double(w));
        acc.setValue(openvdb::Coord(x, y, openvdb::Int32(k)), float(phi));
      }
    }
    if (progress) progress("building the solid", std::uint64_t(j + 1), std::uint64_t(map.ny));
  }
  openvdb::tools::signedFloodFill(grid->tree());
  return grid;
}

// ---------------------------------------------------------------------------------------------

//! Extracts the iso-surface and converts it to our mesh: quads split along their shorter diagonal,
//! polygons with a repeated corner reduced or dropped, oriented so that the enclosed volume is
//! positive (one global flip keeps nested shells consistent).
// Where the iso-surface passes exactly through lattice points (a flat top on a voxel plane, common in
// the solid relief), volumeToMesh emits several points at the same position and zero-area triangles
// between them. Slicers and our check see those as touching faces; merging the coincident points and
// dropping the triangles that collapse leaves every edge shared by exactly two triangles (checked on a
// flat relief: 608 duplicate points, 1,216 collapsed triangles, closed and intersection-free after).
// A sort of vertex indices by position: 4 bytes per vertex for the order and the remap each.
void weld_coincident_points(Mesh& m) {
  const std::size_t n = m.vertices.size();
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  const auto key = [&](std::uint32_t i) {
    const Vec3f& p = m.vertices[i];
    return std::tuple(p.x, p.y, p.z, i);
  };
  tbb::parallel_sort(order.begin(), order.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return key(a) < key(b); });
  std::vector<std::uint32_t> remap(n);
  std::size_t merged = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = order[k];
    if (k > 0 && m.vertices[i] == m.vertices[order[k - 1]]) {
      remap[i] = remap[order[k - 1]];
      ++merged;
    } else {
      remap[i] = i;
    }
  }
  std::vector<std::uint32_t>().swap(order);
  if (merged == 0) return;
  // Keep representatives in their original order, then renumber.
  std::size_t next = 0;
  std::vector<std::uint32_t> index(n, std::numeric_limits<std::uint32_t>::max());
  for (std::size_t i = 0; i < n; ++i)
    if (remap[i] == i) {
      index[i] = std::uint32_t(next);
      m.vertices[next++] = m.vertices[i];
    }
  m.vertices.resize(next);
  std::size_t kept = 0;
  for (const Tri& t : m.faces) {
    const Tri r{index[remap[t[0]]], index[remap[t[1]]], index[remap[t[2]]]};
    if (r[0] != r[1] && r[1] != r[2] && r[0] != r[2]) m.faces[kept++] = r;
  }
  m.faces.resize(kept);
}

Mesh extract(openvdb::FloatGrid::Ptr& grid, double iso, double adaptivity) {
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*grid, points, tris, quads, iso, adaptivity, true);
  grid.reset();
  Mesh out;
  out.vertices.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    out.vertices[i] = {points[i].x(), points[i].y(), points[i].z()};
  std::vector<openvdb::Vec3s>().swap(points);
  out.faces.reserve(tris.size() + 2 * quads.size());
  auto add = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    if (a != b && b != c && a != c) out.faces.push_back({a, b, c});
  };
  for (const auto& t : tris) add(t[0], t[1], t[2]);
  std::vector<openvdb::Vec3I>().swap(tris);
  for (const auto& q : quads) {
    const Vec3f& p0 = out.vertices[q[0]];
    const Vec3f& p1 = out.vertices[q[1]];
    const Vec3f& p2 = out.vertices[q[2]];
    const Vec3f& p3 = out.vertices[q[3]];
    if (squared_norm(p2 - p0) <= squared_norm(p3 - p1)) {
      add(q[0], q[1], q[2]);
      add(q[0], q[2], q[3]);
    } else {
      add(q[0], q[1], q[3]);
      add(q[1], q[2], q[3]);
    }
  }
  std::vector<openvdb::Vec4I>().swap(quads);
  weld_coincident_points(out);
  double volume = 0;
  for (const Tri& t : out.faces)
    volume += dot(static_cast<Vec3d>(out.vertices[t[0]]),
                  cross(static_cast<Vec3d>(out.vertices[t[1]]), static_cast<Vec3d>(out.vertices[t[2]])));
  if (volume < 0)
    for (Tri& t : out.faces) std::swap(t[1], t[2]);
  return out;
}

}  // namespace

double surface_height_mm(double part_height_mm, const PrintOptions& options) {
  if (!(part_height_mm > 0) || !std::isfinite(part_height_mm))
    throw InvalidInput("the height must be positive");
  if (options.mode == PrintMode::Solid) return part_height_mm;
  const double surface = part_height_mm - options.shell_mm;
  if (!(surface > 0))
    throw InvalidInput("a part " + mm(part_height_mm) + " tall cannot hold a shell " + mm(options.shell_mm) +
                       " thick");
  return surface;
}

double default_voxel_mm(const SurfaceSource& mesh_mm, const PrintOptions& options) {
  return default_voxel(surface_stats(mesh_mm), options);
}

MemoryEstimate estimate_memory(const SurfaceSource& mesh_mm, const PrintOptions& options) {
  const SurfaceStats s = surface_stats(mesh_mm);
  const double h = options.voxel_mm > 0 ? options.voxel_mm : default_voxel(s, options);
  return estimate(s, s.triangles, options, h);
}

namespace {
double suggest_voxel(const SurfaceStats& s, const PrintOptions& options) {
  if (double(options.max_memory_bytes) < 2 * kFixedBytes)
    throw InvalidInput("the memory limit is below the minimum of " +
                       std::to_string(int(2 * kFixedBytes / (1024 * 1024))) + " MiB");
  double h = options.voxel_mm > 0 ? options.voxel_mm : default_voxel(s, options);
  for (int i = 0; i < 1000 && estimate(s, s.triangles, options, h).bytes > double(options.max_memory_bytes);
       ++i)
    h *= 1.02;
  // Round up to 3 significant digits so the suggestion can be typed.
  const double scale = std::pow(10.0, std::floor(std::log10(h)) - 2);
  return std::ceil(h / scale) * scale;
}
}  // namespace

double suggest_voxel_mm(const SurfaceSource& mesh_mm, const PrintOptions& options) {
  return suggest_voxel(surface_stats(mesh_mm), options);
}

PrintResult make_printable(const SurfaceSource& mesh_mm, const PrintOptions& options,
                           const ProgressFn& progress) {
  validate(mesh_mm, options);
  const SurfaceStats stats = surface_stats(mesh_mm);
  PrintResult result;
  const double h = options.voxel_mm > 0 ? options.voxel_mm : default_voxel(stats, options);
  result.voxel_mm = h;
  if (options.mode == PrintMode::Shell && options.shell_mm < 2 * h)
    throw InvalidInput("the shell (" + mm(options.shell_mm) + ") must be at least two voxels (" + mm(h) +
                       ") thick; use a smaller --voxel");
  if (options.mode == PrintMode::Solid && options.base_plate_mm < 2 * h)
    throw InvalidInput("the base plate (" + mm(options.base_plate_mm) + ") must be at least two voxels (" +
                       mm(h) + ") thick; use a smaller --voxel");
  result.estimate = estimate(stats, stats.triangles, options, h);
  if (result.estimate.bytes > double(options.max_memory_bytes)) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "voxel size %s would need about %.1f GiB (limit %.1f GiB, --max-memory); try --voxel %s",
                  mm(h).c_str(), result.estimate.bytes / double(1ull << 30),
                  double(options.max_memory_bytes) / double(1ull << 30),
                  mm(suggest_voxel(stats, options)).c_str());
    throw InvalidInput(buf);
  }
  initialize_openvdb();
  openvdb::FloatGrid::Ptr grid;
  double iso = 0;
  if (options.mode == PrintMode::Shell) {
    grid = shell_distance(mesh_mm, stats.triangles, options, h, progress, result);
    iso = 0.5 * options.shell_mm;
  } else {
    std::uint64_t done = 0;
    HeightMap map =
        rasterize_heightmap(mesh_mm, stats.box, h, 2, options.chunk_triangles, [&](std::uint64_t n) {
          done += n;
          if (progress) progress("rasterising", done, stats.triangles);
        });
    // Islands first: a hole's membrane must not be anchored on a sliver that is then removed.
    if (options.min_island_mm2 > 0)
      result.islands_removed =
          remove_small_islands(map, std::uint64_t(std::ceil(options.min_island_mm2 / (h * h))));
    if (options.fill_holes) result.holes_filled = fill_enclosed_holes(map);
    grid = solid_level_set(map, double(stats.box.lo.z) - options.base_plate_mm, h, progress);
  }
  result.active_voxels = grid->activeVoxelCount();
  if (progress) progress("meshing", 0, 0);
  result.mesh = extract(grid, iso, options.adaptivity);
  const ShellRemoval shells = remove_small_shells(result.mesh, options.min_shell_fraction);
  result.shells_removed = shells.removed;
  result.shell_triangles_removed = shells.triangles_removed;
  result.shell_volume_removed = shells.volume_removed;
  return result;
}

double default_voxel_mm(const Mesh& mesh_mm, const PrintOptions& options) {
  return default_voxel_mm(surface_of(mesh_mm, options.chunk_triangles), options);
}
MemoryEstimate estimate_memory(const Mesh& mesh_mm, const PrintOptions& options) {
  return estimate_memory(surface_of(mesh_mm, options.chunk_triangles), options);
}
double suggest_voxel_mm(const Mesh& mesh_mm, const PrintOptions& options) {
  return suggest_voxel_mm(surface_of(mesh_mm, options.chunk_triangles), options);
}
PrintResult make_printable(const Mesh& mesh_mm, const PrintOptions& options, const ProgressFn& progress) {
  return make_printable(surface_of(mesh_mm, options.chunk_triangles), options, progress);
}

}  // namespace skinbank::print
