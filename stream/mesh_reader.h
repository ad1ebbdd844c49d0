#pragma once
// Chunked mesh readers: the header first, then vertices and triangles in chunks of the caller's size,
// so no reader ever holds the whole file. Formats: PLY (ascii, binary little/big endian, any scalar
// types and property order, face lists `vertex_indices`/`vertex_index`, the `tristrips` element with
// -1 restarts), OBJ (v and f statements, all index forms, negative indices, polygons), STL (binary and
// ascii; vertices welded on read, which needs a hash map of the distinct positions).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "compute/core/errors.h"
#include "compute/core/types.h"

namespace skinbank::stream {

enum class MeshFormat { Ply, Obj, Stl };

//! The format chosen from a file name's extension (.ply, .obj, .stl, any case).
//! \throw InvalidInput for any other extension.
MeshFormat format_from_extension(const std::filesystem::path& path);

struct MeshInfo {
  std::filesystem::path path;
  MeshFormat format = MeshFormat::Ply;
  std::uint64_t vertex_count = 0;  //!< exact, known from the header (or a counting pass)
  std::uint64_t face_records = 0;  //!< polygons, strips, `f` lines or STL facets as stored
  std::uint64_t file_size = 0;     //!< bytes
  //! What the file carries besides positions and triangles that the reader does not keep, one entry
  //! per kind ("vertex properties nx, ny, nz, red, green, blue", "468 texture coordinates (vt)"), for
  //! a warning; empty when nothing is dropped.
  std::vector<std::string> ignored;
};

//! "<file>: not kept: <ignored entries>", or empty when nothing is ignored.
std::string ignored_attributes_message(const MeshInfo& info);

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
  //! Restarts the vertex pass at vertex 0.
  virtual void rewind_vertices() = 0;

  //! Appends triangles to out until at least max_triangles were appended in this call or the faces end
  //! (one polygon or strip may overshoot). Polygons are fan-triangulated; strips are decoded with
  //! alternating orientation, -1 restarts and degenerate triangles skipped. Returns how many were
  //! appended (0 at the end).
  //! \throw FormatError on truncation, an index outside [0, vertex_count) or a malformed list.
  virtual std::size_t read_triangles(std::vector<Tri>& out, std::size_t max_triangles) = 0;
  //! Restarts the face pass.
  virtual void rewind_triangles() = 0;

 protected:
  MeshInfo info_;
};

//! Convenience for small meshes (templates, tests): reads the whole file.
Mesh read_mesh(const std::filesystem::path& path, const ReaderOptions& options = {});

}  // namespace skinbank::stream
