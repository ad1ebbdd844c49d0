#pragma once
// A scanned surface (open, with holes, any triangle soup) made into a closed, printable solid by way of
// a sparse distance grid (OpenVDB; Museth, "VDB: High-resolution sparse volumes with dynamic topology",
// ACM TOG 2013):
//  - Shell: the unsigned distance to the surface, voxelised chunk by chunk and composited by minimum,
//    then the iso-surface at half the shell thickness: a closed wall of that thickness centred on the
//    surface, with rounded rims at open borders. Holes narrower than the shell close over.
//  - Solid: a relief with a flat back. The solid is the union of every triangle's prism extruded along
//    -z down to a plate `base_plate_mm` behind the deepest point: the region between the plate and the
//    surface's upper envelope seen from +z. It is built from the envelope as a height map (one column
//    per voxel), so it needs no watertight input and is robust to holes and triangle soup; enclosed
//    holes of the footprint are closed by a membrane. Overhangs (seen from +z) are filled in.
// The OpenVDB headers are confined to printable_mesh.cpp.
#include <cstdint>
#include <functional>
#include <string_view>

#include "compute/print/surface_source.h"
#include "core/errors.h"
#include "core/types.h"

namespace skinbank::print {

enum class PrintMode { Shell, Solid };

struct PrintOptions {
  PrintMode mode = PrintMode::Shell;
  //! Shell: total wall thickness (mm), centred on the surface.
  double shell_mm = 1.5;
  //! Solid: thickness (mm) of the flat back plate behind the deepest point (smallest z) of the surface.
  double base_plate_mm = 3.0;
  //! Voxel edge (mm); 0 = default_voxel_mm(): the surface's mean edge length, within height / 600 and
  //! height / 300, and fine enough for the shell or plate.
  double voxel_mm = 0.0;
  //! volumeToMesh adaptivity in [0, 1]: 0 = uniform voxel-sized triangles; larger merges flat regions.
  double adaptivity = 0.0;
  //! Refuse (InvalidInput naming a voxel size that fits) when estimate_memory() exceeds this.
  std::uint64_t max_memory_bytes = 8ull << 30;
  //! Shell: the distance grid is computed from the surface simplified by edge collapse within this
  //! many voxels (borders kept), which moves the wall about as much; 0 = the surface as it is.
  double distance_tolerance_voxels = 1.0 / 16;
  //! Triangles voxelised at once (shell) or rasterised at once (solid); bounds the temporary memory.
  std::size_t chunk_triangles = 1 << 17;
  //! Solid: close enclosed holes of the footprint (eyes, scan gaps) instead of leaving through-holes.
  bool fill_holes = true;
  //! Solid: footprint islands smaller than this area (mm^2) are dropped: slivers of the outline,
  //! one column wide, that would print as hair-thin pillars.
  double min_island_mm2 = 1.0;
  //! Shells of the result (mesh_shells.h) whose |volume| is below this fraction of the largest
  //! shell's are removed: bubbles around stray scan fragments, cavities thinner than the wall.
  double min_shell_fraction = 0.01;
};

//! Stages reported while working: name, units done so far, total units (0 = unknown).
using ProgressFn = std::function<void(std::string_view stage, std::uint64_t done, std::uint64_t total)>;

struct MemoryEstimate {
  double voxel_mm = 0;
  double voxels = 0;  //!< active voxels of the distance grid (approximate)
  double bytes = 0;   //!< peak bytes of the conversion (grids, meshing, output), approximate
};

//! The voxel size used when options.voxel_mm is 0, for a mesh already in millimetres.
double default_voxel_mm(const Mesh& mesh_mm, const PrintOptions& options);
double default_voxel_mm(const SurfaceSource& mesh_mm, const PrintOptions& options);

//! The estimated peak memory for converting mesh_mm (in mm) with these options (voxel_mm 0 = default),
//! from the surface area, voxel size and band width; nothing is allocated.
MemoryEstimate estimate_memory(const Mesh& mesh_mm, const PrintOptions& options);
MemoryEstimate estimate_memory(const SurfaceSource& mesh_mm, const PrintOptions& options);

//! The smallest voxel size (mm, rounded up to 3 significant digits) whose estimate fits
//! options.max_memory_bytes.
double suggest_voxel_mm(const Mesh& mesh_mm, const PrintOptions& options);
double suggest_voxel_mm(const SurfaceSource& mesh_mm, const PrintOptions& options);

struct PrintResult {
  Mesh mesh;                        //!< closed, outward-oriented, in mm
  double voxel_mm = 0;              //!< the voxel size used
  MemoryEstimate estimate;          //!< what was estimated before starting
  std::uint64_t active_voxels = 0;  //!< of the final distance grid
  //! Shell: the triangles the distance grid was computed from (the surface simplified within
  //! distance_tolerance_voxels) and the simplifier's own bound of how far they moved it, mm.
  std::uint64_t distance_triangles = 0;
  double distance_bound_mm = 0;
  std::uint64_t holes_filled = 0;     //!< solid: footprint columns closed by the membrane
  std::uint64_t islands_removed = 0;  //!< solid: footprint columns dropped as small islands
  std::uint64_t shells_removed = 0;   //!< small shells dropped (min_shell_fraction)
  std::uint64_t shell_triangles_removed = 0;
  double shell_volume_removed = 0;  //!< their total |volume|, mm^3
};

//! The height (mm, along +y) the surface must be scaled to so that the printed part is
//! `part_height_mm` tall: a shell's wall reaches half its thickness beyond the surface's top and
//! bottom, so the surface is one wall thickness shorter; a solid relief's walls run along -z and add
//! no height. \throw InvalidInput when the part is not taller than the shell's wall.
double surface_height_mm(double part_height_mm, const PrintOptions& options);

//! Converts a surface in millimetres (see scaled_to_print()) into a closed printable mesh.
//! \pre every face index is < mesh_mm.vertices.size(); coordinates are finite.
//! Shells below options.min_shell_fraction are removed from the result (counted in PrintResult).
//! \throw InvalidInput for an empty mesh, a bad index, options out of range (shell or plate thinner
//!        than two voxels, adaptivity or min_shell_fraction outside [0, 1]) or a memory estimate above
//!        max_memory_bytes (the message suggests a voxel size that fits).
PrintResult make_printable(const Mesh& mesh_mm, const PrintOptions& options, const ProgressFn& progress = {});
//! The same for a streamed surface (surface_source.h): its vertices are held, its triangles are read
//! in three passes (statistics and index checks; voxelisation or rasterisation) chunk by chunk, so
//! the input never has to be in memory whole. The Mesh overloads above are this on surface_of(mesh).
//! \throw InvalidInput also for an index out of range, naming the face.
PrintResult make_printable(const SurfaceSource& mesh_mm, const PrintOptions& options,
                           const ProgressFn& progress = {});

}  // namespace skinbank::print
