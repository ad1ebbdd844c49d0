#pragma once
// The geometry a picture is rendered from: one triangle mesh in an Embree 3 BVH. The scene owns the
// vertex and index arrays and lends them to Embree as shared buffers (no copy), so a large scan costs
// its positions + indices + one normal per vertex and the BVH, nothing more; a caller streaming a file
// reads straight into the vectors it then moves in. Embree headers stay in render_scene.cpp.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "compute/core/types.h"

namespace skinbank::render {

//! Where a ray met the surface.
struct SurfaceHit {
  float t = 0;  //!< distance along the (unit) ray direction
  std::uint32_t triangle = 0;
  float u = 0, v = 0;  //!< barycentrics: P = (1-u-v) A + u B + v C
};

//! Immutable after construction; queries are thread-safe. Movable (a moved-from scene may only be
//! destroyed or assigned to), not copyable.
class RenderScene {
 public:
  //! Takes the arrays over (shared with Embree). Vertex normals for smooth shading are computed here
  //! with compute/vertex_normals.h (area-weighted).
  //! \throw InvalidInput when there are no faces, an index is >= vertices.size(), or a vertex is not
  //! finite; Error when Embree fails (message from Embree).
  RenderScene(std::vector<Vec3f> vertices, std::vector<Tri> faces);
  ~RenderScene();
  RenderScene(RenderScene&&) noexcept;
  RenderScene& operator=(RenderScene&&) noexcept;
  RenderScene(const RenderScene&) = delete;
  RenderScene& operator=(const RenderScene&) = delete;

  std::size_t vertex_count() const;
  std::size_t face_count() const;
  //! Bounding box of the vertices referenced by faces.
  const Box3f& bounds() const;
  //! Per vertex, 1 when some face uses it. Framing looks only at these: a mesh may carry vertices no
  //! face draws (a reconstitution keeps its unmapped vertices without their faces).
  std::span<const std::uint8_t> referenced() const;

  std::span<const Vec3f> vertices() const;
  std::span<const Tri> faces() const;
  std::span<const Vec3f> normals() const;  //!< unit, (0,0,0) for vertices of no or degenerate faces

  //! First hit of origin + t*unit_direction with t in [t_near, t_far], or false.
  bool intersect(const Vec3f& origin, const Vec3f& unit_direction, float t_near, float t_far,
                 SurfaceHit& hit) const;
  //! True when anything is hit with t in [t_near, t_far] (occlusion ray; cheaper than intersect).
  bool occluded(const Vec3f& origin, const Vec3f& unit_direction, float t_near, float t_far) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinbank::render
