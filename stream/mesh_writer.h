#pragma once
// Streaming mesh writers: binary PLY (counts in the header, written first), OBJ, binary STL.
// Output goes to `<path>.partial` and is renamed onto `path` by finish(), so a failed or interrupted
// write never leaves a truncated file under the requested name.
//
// Attributes (stream/mesh_reader.h AttributeLayout) are written as stored: PLY keeps all of them
// (nx ny nz, red green blue [alpha] as uchar or float, s t per vertex or a float list `texcoord` per
// face, `comment TextureFile`); OBJ keeps colours (float RGB on the `v` lines: 8-bit values become
// value / 255 and alpha is dropped), normals (vn, one per vertex), texture coordinates (vt per vertex,
// or per corner with one vt per distinct coordinate of a vertex) and the texture (a material library
// `<name>.mtl` beside the file, written by finish(), whose map_Kd names it); STL keeps none.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/types.h"
#include "stream/mesh_reader.h"

namespace skinbank::stream {

class MeshWriter {
 public:
  //! Format from the extension. vertex_count and triangle_count must be exactly what will be written
  //! (PLY puts them in its header; finish() checks them for every format). `comments` (e.g. what made
  //! the file) go into the header, one line each: PLY `comment` lines, OBJ `#` lines; binary STL has
  //! only its fixed 80-byte header and keeps none. Line breaks and control characters in them are
  //! written as spaces.
  //! \throw InvalidInput for an unknown extension; FormatError when the file cannot be created.
  //! `attributes` is what the vertices and triangles will carry (written_attributes() of it is what
  //! the format keeps).
  static std::unique_ptr<MeshWriter> open(const std::filesystem::path& path, std::uint64_t vertex_count,
                                          std::uint64_t triangle_count,
                                          const std::vector<std::string>& comments = {},
                                          const AttributeLayout& attributes = {});
  virtual ~MeshWriter() = default;  //!< without finish(): the partial file is removed

  //! All vertices are written before any triangle.
  virtual void write_vertices(std::span<const Vec3f> vertices) = 0;
  virtual void write_triangles(std::span<const Tri> triangles) = 0;
  //! With the writer's attribute rows of the same vertices (layout given to open()). A writer that
  //! keeps no attributes drops them. \throw InvalidInput when the rows do not match the vertices.
  virtual void write_attributed_vertices(std::span<const Vec3f> vertices,
                                         const VertexAttributes& attributes) {
    (void)attributes;
    write_vertices(vertices);
  }
  //! With the corners' texture coordinates (one entry per triangle), for a per-corner layout.
  virtual void write_textured_triangles(std::span<const Tri> triangles,
                                        std::span<const CornerTexCoords> texcoords) {
    (void)texcoords;
    write_triangles(triangles);
  }
  //! Flushes, checks counts, renames into place. \throw InvalidInput on a count mismatch.
  virtual void finish() = 0;
};

//! What a file of `format` keeps of `attributes` (see above).
AttributeLayout written_attributes(MeshFormat format, const AttributeLayout& attributes);

//! The material library an OBJ written to `path` with a texture gets: `path` with extension .mtl.
std::filesystem::path material_library_path(const std::filesystem::path& path);

//! Convenience for small meshes: writes the whole mesh (format from the extension).
void write_mesh(const std::filesystem::path& path, const Mesh& mesh,
                const std::vector<std::string>& comments = {});

}  // namespace skinbank::stream
