#pragma once
// The height field of a surface seen from +z: for each column (x, y) of a regular grid, the largest z
// of the surface above it. Extruded down to a plane it is the union of the triangles' prisms to that
// plane, the solid relief of printable_mesh.h.
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "compute/print/surface_source.h"
#include "core/types.h"

namespace skinbank::print {

struct HeightMap {
  static constexpr float kEmpty = -std::numeric_limits<float>::infinity();  //!< no surface above
  double spacing = 1;   //!< column spacing (the voxel size), same unit as the mesh
  std::int64_t i0 = 0;  //!< column (i, j) is at x = (i0 + i) * spacing, y = (j0 + j) * spacing
  std::int64_t j0 = 0;
  std::int64_t nx = 0, ny = 0;
  std::vector<float> z;  //!< nx * ny heights, row-major in j (index i + nx * j); kEmpty where uncovered

  float at(std::int64_t i, std::int64_t j) const { return z[std::size_t(i + nx * j)]; }
  float& at(std::int64_t i, std::int64_t j) { return z[std::size_t(i + nx * j)]; }
  bool covered(std::int64_t i, std::int64_t j) const {
    return i >= 0 && j >= 0 && i < nx && j < ny && at(i, j) != kEmpty;
  }
};

//! Rasterises every triangle (projected along z) at the column centres, keeping the largest z; a
//! margin of `margin` empty columns surrounds the mesh's box. Triangles are visited in chunks of
//! `chunk` and `advance(n)` is called after each (may be empty). Triangles seen edge-on (zero projected
//! area) add nothing: their neighbours cover the columns. Indices must be valid.
//! \pre spacing > 0, the grid must have fewer than 2^31 columns (\throw InvalidInput otherwise).
HeightMap rasterize_heightmap(const Mesh& mesh, double spacing, std::int64_t margin = 2,
                              std::size_t chunk = 1 << 17,
                              const std::function<void(std::uint64_t)>& advance = {});
//! The same over a streamed surface whose referenced bounding box is `box` (one pass over the triangles).
HeightMap rasterize_heightmap(const SurfaceSource& surface, const Box3f& box, double spacing,
                              std::int64_t margin = 2, std::size_t chunk = 1 << 17,
                              const std::function<void(std::uint64_t)>& advance = {});

//! Empties every 4-connected island of covered columns smaller than `min_columns` (slivers of the
//! outline that would print as hair-thin pillars). Returns the number of columns emptied.
std::uint64_t remove_small_islands(HeightMap& map, std::uint64_t min_columns);

//! Fills every hole of the covered region (empty columns not 4-connected to the grid border) with a
//! membrane: the harmonic interpolation of the surrounding heights (Gauss-Seidel with
//! over-relaxation). Returns the number of columns filled.
std::uint64_t fill_enclosed_holes(HeightMap& map);

}  // namespace skinbank::print
