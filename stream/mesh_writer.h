#pragma once
// Streaming mesh writers: binary PLY (counts in the header, written first), OBJ, binary STL.
// Output goes to `<path>.partial` and is renamed onto `path` by finish(), so a failed or interrupted
// write never leaves a truncated file under the requested name.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "compute/core/errors.h"
#include "compute/core/types.h"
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
  static std::unique_ptr<MeshWriter> open(const std::filesystem::path& path, std::uint64_t vertex_count,
                                          std::uint64_t triangle_count,
                                          const std::vector<std::string>& comments = {});
  virtual ~MeshWriter() = default;  //!< without finish(): the partial file is removed

  //! All vertices are written before any triangle.
  virtual void write_vertices(std::span<const Vec3f> vertices) = 0;
  virtual void write_triangles(std::span<const Tri> triangles) = 0;
  //! Flushes, checks counts, renames into place. \throw InvalidInput on a count mismatch.
  virtual void finish() = 0;
};

//! Convenience for small meshes: writes the whole mesh (format from the extension).
void write_mesh(const std::filesystem::path& path, const Mesh& mesh,
                const std::vector<std::string>& comments = {});

}  // namespace skinbank::stream
