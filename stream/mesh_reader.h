#pragma once
// Chunked mesh readers: the header first, then vertices and triangles in chunks of the caller's size,
// so no reader ever holds the whole file. Formats: PLY (ascii, binary little/big endian, any scalar
// types and property order, face lists `vertex_indices`/`vertex_index`, the `tristrips` element with
// -1 restarts), OBJ (v and f statements, all index forms, negative indices, polygons), STL (binary and
// ascii; vertices welded on read, which needs a hash map of the distinct positions).
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/mesh_attributes.h"
#include "core/types.h"

namespace skinbank::stream {

enum class MeshFormat { Ply, Obj, Stl };

using skinbank::AttributeLayout;
using skinbank::ColourType;
using skinbank::CornerTexCoords;
using skinbank::TexCoord;
using skinbank::TexCoordKind;
using skinbank::VertexAttributes;

//! Short description of what a layout holds ("vertex colours (8-bit RGB), normals, texture
//! coordinates per corner (texture face.png)"), or "none".
std::string describe(const AttributeLayout& layout);

//! The format chosen from a file name's extension (.ply, .obj, .stl, any case).
//! \throw InvalidInput for any other extension.
MeshFormat format_from_extension(const std::filesystem::path& path);

struct MeshInfo {
  std::filesystem::path path;
  MeshFormat format = MeshFormat::Ply;
  std::uint64_t vertex_count = 0;  //!< exact, known from the header (or a counting pass)
  std::uint64_t face_records = 0;  //!< polygons, strips, `f` lines or STL facets as stored
  std::uint64_t file_size = 0;     //!< bytes
  //! What the file carries besides positions and triangles, one entry per kind ("vertex properties
  //! nx, ny, nz, red, green, blue", "468 texture coordinates (vt)"), for the warning of a caller that
  //! keeps geometry only; empty when there is nothing else.
  std::vector<std::string> ignored;
  //! The part of it the reader cannot read at all (what a caller that keeps `attributes` still drops),
  //! in the same form.
  std::vector<std::string> unreadable;
  //! The attributes read_vertices_and_attributes / read_triangles_and_texcoords deliver.
  AttributeLayout attributes;
};

//! Whether the caller of ignored_attributes_message keeps the attributes the reader reads.
enum class AttributeUse { Dropped, Kept };

//! "<file>: not kept: <entries>", or empty when nothing is dropped: the ignored entries when the caller
//! drops the attributes, the unreadable ones when it keeps them.
std::string ignored_attributes_message(const MeshInfo& info, AttributeUse use = AttributeUse::Dropped);

struct ReaderOptions {
  //! Upper bound on what a header may declare, relative to the file: a count that the bytes left in
  //! the file cannot hold is a FormatError before anything is allocated. This is an absolute cap on
  //! top of that (vertices or face records).
  std::uint64_t max_elements = 1ull << 32;
};

//! One open mesh file. Vertices and triangles are two independent passes (each restartable), so any
//! element order in the file is supported and a caller may stream the faces several times.
//! Not thread-safe; use one reader per thread.
class MeshReader {
 public:
  //! Opens the file and parses its header (and, for OBJ, counts statements in one pass).
  //! \throw FormatError naming the file (and byte offset or line) when the header is malformed.
  static std::unique_ptr<MeshReader> open(const std::filesystem::path& path,
                                          const ReaderOptions& options = {});
  virtual ~MeshReader() = default;

  const MeshInfo& info() const { return info_; }

  //! Reads up to out.size() vertices in file order into out; returns how many (0 at the end).
  //! \throw FormatError on truncation, NaN/inf coordinates or malformed values.
  virtual std::size_t read_vertices(std::span<Vec3f> out) = 0;
  //! As read_vertices, and the attributes of the same vertices (info().attributes' per-vertex ones)
  //! into `attributes` (cleared first). A reader of a format without attributes only clears it.
  virtual std::size_t read_vertices_and_attributes(std::span<Vec3f> out, VertexAttributes& attributes) {
    attributes.clear();
    return read_vertices(out);
  }
  //! Restarts the vertex pass at vertex 0.
  virtual void rewind_vertices() = 0;

  //! Appends triangles to out until at least max_triangles were appended in this call or the faces end
  //! (one polygon or strip may overshoot). Polygons are fan-triangulated; strips are decoded with
  //! alternating orientation, -1 restarts and degenerate triangles skipped. Returns how many were
  //! appended (0 at the end).
  //! \throw FormatError on truncation, an index outside [0, vertex_count) or a malformed list.
  virtual std::size_t read_triangles(std::vector<Tri>& out, std::size_t max_triangles) = 0;
  //! As read_triangles, and with info().attributes.texcoords == PerCorner the corners' texture
  //! coordinates of each appended triangle appended to `texcoords` (in the same order; a fan-split
  //! polygon's triangles take their corners' values). Without per-corner texture coordinates it
  //! appends nothing to texcoords.
  //! \throw FormatError as read_triangles, or on a malformed or missing corner texture coordinate.
  virtual std::size_t read_triangles_and_texcoords(std::vector<Tri>& out,
                                                   std::vector<CornerTexCoords>& texcoords,
                                                   std::size_t max_triangles) {
    (void)texcoords;
    return read_triangles(out, max_triangles);
  }
  //! Restarts the face pass.
  virtual void rewind_triangles() = 0;

 protected:
  MeshInfo info_;
};

//! Convenience for small meshes (templates, tests): reads the whole file.
Mesh read_mesh(const std::filesystem::path& path, const ReaderOptions& options = {});

}  // namespace skinbank::stream
