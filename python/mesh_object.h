#pragma once
// Meshes with their attributes in the Python module: `skinbank.Mesh` (numpy arrays of positions,
// triangles, colours, normals and texture coordinates, the texture image and what made the mesh), read
// from files, collected from a reconstitution and written with its provenance.
#include <pybind11/pybind11.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/mesh_attributes.h"
#include "core/types.h"
#include "stream/mesh_writer.h"

namespace skinbank::python {

namespace py = pybind11;

//! A mesh as the library has it: positions, triangles and the attributes of `layout` (vertex rows in
//! `vertex`, per-corner texture coordinates in `corners`, one entry per triangle).
struct MeshData {
  Mesh mesh;
  AttributeLayout layout;
  VertexAttributes vertex;
  std::vector<CornerTexCoords> corners;
  //! The texture image: its path when it is known, else its name as the mesh names it; empty: none.
  std::filesystem::path texture;
  std::vector<std::string> provenance;  //!< what made the mesh, one line each
};

//! A writer that keeps what it is given in `out` (the sink of a reconstitution in memory).
std::unique_ptr<stream::MeshWriter> memory_writer(MeshData& out, std::uint64_t vertices,
                                                  std::uint64_t triangles, const AttributeLayout& layout);

//! Reads a .ply, .obj or .stl file whole, with the attributes its reader reads; the texture is the
//! image the file names, beside it. \throw FormatError naming the file.
MeshData read_mesh_data(const std::filesystem::path& path);

//! Writes `m` (format from the extension) with its provenance and a line naming this writer in the
//! header, and its texture image copied beside it under its file name (formats that name a texture).
//! \throw InvalidInput for an unknown extension; FormatError when the texture image is missing or a
//! file cannot be written.
void write_mesh_data(const std::filesystem::path& path, const MeshData& m);

//! `skinbank.Mesh`: the arrays a Python user sees.
struct PyMesh {
  py::object vertices, faces, colors, normals, uvs;
  std::optional<std::filesystem::path> texture;
  std::vector<std::string> provenance;
};

//! The Python mesh of `m` (arrays copied; needs the GIL).
PyMesh to_python(const MeshData& m);
//! The library's mesh of a Python one, every array checked (shape, dtype, indices, finite values).
//! \throw InvalidInput naming the array.
MeshData from_python(const PyMesh& m);

//! Defines `skinbank.Mesh` in the module.
void bind_mesh(py::module_& module);

}  // namespace skinbank::python
