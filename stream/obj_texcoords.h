#pragma once
// Per-vertex texture coordinates of a small OBJ (a template): the `vt` each face corner names,
// gathered per `v`. Held whole; for template-sized files, not for scans.
#include <array>
#include <filesystem>
#include <vector>

#include "core/errors.h"
#include "stream/mesh_reader.h"

namespace skinbank::stream {

//! The texture coordinate of every vertex of an OBJ whose corners each name a `vt` and whose vertex
//! is given the same `vt` (or equal coordinates) at every corner: one chart without seams.
//! \throw FormatError naming the file (and line) when it has no `vt`, a corner without one, an index
//!        out of range, a malformed number, or a vertex given two different texture coordinates; or
//!        when a vertex is on no face.
std::vector<TexCoord> read_obj_vertex_texcoords(const std::filesystem::path& path);

}  // namespace skinbank::stream
