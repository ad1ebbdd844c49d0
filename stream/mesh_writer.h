#pragma once
// Streaming mesh writers: binary PLY (counts in the header, written first), OBJ, binary STL.
// Output goes to `<path>.partial` and is renamed onto `path` by finish(), so a failed or interrupted
// write never leaves a truncated file under the requested name.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>

#include "compute/core/errors.h"
#include "compute/core/types.h"
#include "stream/mesh_reader.h"

namespace skinbank::stream {

class MeshWriter {
 public:
  //! Format from the extension. vertex_count and triangle_count must be exactly what will be written
  //! (PLY puts them in its header; finish() checks them for every format).
  //! \throw InvalidInput for an unknown extension; FormatError when the file cannot be created.
  static std::unique_ptr<MeshWriter> open(const std::filesystem::path& path, std::uint64_t vertex_count,
                                          std::uint64_t triangle_count);
  virtual ~MeshWriter() = default;  //!< without finish(): the partial file is removed

  //! All vertices are written before any triangle.
  virtual void write_vertices(std::span<const Vec3f> vertices) = 0;
  virtual void write_triangles(std::span<const Tri> triangles) = 0;
  //! Flushes, checks counts, renames into place. \throw InvalidInput on a count mismatch.
  virtual void finish() = 0;
};

//! Convenience for small meshes: writes the whole mesh (format from the extension).
void write_mesh(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace skinbank::stream
