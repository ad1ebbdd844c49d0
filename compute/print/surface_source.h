#pragma once
// A surface to print whose vertices are held and whose triangles are streamed (large inputs
// are voxelised chunk by chunk, never loaded whole). The vertices cost 12 bytes each; the triangles,
// twice as many on a closed scan and the larger part of a mesh in memory, come from the source in
// chunks, once per pass. A file reader rewinds for every pass; an in-memory mesh hands out slices.
#include <algorithm>
#include <cstdint>
#include <functional>
#include <span>

#include "core/types.h"

namespace skinbank::print {

using FaceChunkVisitor = std::function<void(std::span<const Tri>)>;

struct SurfaceSource {
  std::span<const Vec3f> vertices;
  //! One full pass over the triangles: calls visit on consecutive chunks of them, the same triangles
  //! in the same order on every call. Indices are checked by the consumers, not the source.
  std::function<void(const FaceChunkVisitor&)> for_each_chunk;
};

//! A source over a mesh in memory, in slices of `chunk` triangles. The mesh must outlive the source.
inline SurfaceSource surface_of(const Mesh& mesh, std::size_t chunk = 1 << 17) {
  chunk = std::max<std::size_t>(chunk, 1);
  return {mesh.vertices, [&mesh, chunk](const FaceChunkVisitor& visit) {
            const std::span<const Tri> faces(mesh.faces);
            for (std::size_t first = 0; first < faces.size(); first += chunk)
              visit(faces.subspan(first, std::min(chunk, faces.size() - first)));
          }};
}

}  // namespace skinbank::print
