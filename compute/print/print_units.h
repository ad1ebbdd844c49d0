#pragma once
// Lengths and sizes as the user types them on the command line, and the scaling of a mesh into
// millimetres for printing. Print geometry (compute/print/) is always in millimetres.
#include <cstdint>
#include <span>
#include <string_view>

#include "compute/print/surface_source.h"
#include "core/errors.h"
#include "core/types.h"

namespace skinbank::print {

//! A length in millimetres from "60mm", "6cm", "1.5 mm" or a bare number (= mm).
//! \throw InvalidInput for anything else, a negative or a non-finite value.
double parse_length_mm(std::string_view text);

//! A byte count from "8GiB", "512MiB", "64KiB", "8GB"/"8G" (treated as GiB: memory sizes), or a
//! bare number of bytes. \throw InvalidInput for anything else.
std::uint64_t parse_byte_size(std::string_view text);

//! The factor that makes the bounding box of the referenced vertices `height_mm` tall along +y (our
//! up axis). \pre height_mm > 0. \throw InvalidInput when the box is empty or has no extent along y.
double scale_for_height(const Box3f& referenced, double height_mm);
double scale_for_height(const Mesh& mesh, double height_mm);

//! The mesh scaled by `factor` about the origin and then translated so that its bounding box starts
//! at (0, 0, 0): printable coordinates in millimetres. Faces are copied unchanged.
//! \pre factor > 0 and finite (\throw InvalidInput otherwise).
Mesh scaled_to_print(const Mesh& mesh, double factor);
//! The same in place on vertices whose referenced bounding box is `referenced` (a streamed surface).
//! \throw InvalidInput for a bad factor or an empty box.
void scale_to_print(std::span<Vec3f> vertices, const Box3f& referenced, double factor);

//! Scales the mesh uniformly about the low corner of its referenced bounding box so that its extent
//! along +y, measured on the mesh, is `height_mm`: the last step of a print, which makes the part
//! exactly as tall as asked whatever the meshing and decimation did to its extremes. Returns the
//! factor applied. \throw InvalidInput as scale_for_height.
double fit_to_height(Mesh& mesh, double height_mm);

//! Bounding box of the vertices that faces reference (unreferenced vertices are ignored).
Box3f referenced_bounds(const Mesh& mesh);
//! Drops the vertices no face references; the others keep their order and the faces follow them.
//! \pre every face index is a vertex of `mesh`.
void drop_unreferenced(Mesh& mesh);
//! The same in one pass over a streamed surface. \throw InvalidInput for an index out of range.
Box3f referenced_bounds(const SurfaceSource& surface);

}  // namespace skinbank::print
