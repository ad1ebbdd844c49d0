#pragma once
// The geometry a picture is rendered from: triangles in an Embree 3 BVH over vertices shared by every
// part of one mesh. A whole mesh is one RenderScene. A mesh too large to hold with all its faces and
// one BVH is rendered from its chunks: SceneVertices holds the positions, normals and referenced flags
// of the whole mesh (filled from faces streamed once), and each chunk of faces becomes a RenderScene
// over those shared vertices (Embree reads them in place, no copy), built, traced and dropped in turn
// (renderer.h render_chunked). Embree headers stay in render_scene.cpp.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "compute/vertex_normals.h"
#include "core/types.h"

namespace skinbank::render {

//! Where a ray met the surface.
struct SurfaceHit {
  float t = 0;  //!< distance along the (unit) ray direction
  std::uint32_t triangle = 0;
  float u = 0, v = 0;  //!< barycentrics: P = (1-u-v) A + u B + v C
};

//! One ray of a batch: origin + t * unit direction with t in [t_near, t_far].
struct Ray {
  Vec3f origin, direction;
  float t_near = 0, t_far = 0;
};

//! Per-vertex data of one mesh, shared by the RenderScenes of its chunks: positions, area-weighted
//! unit normals, referenced flags and the bounds of the referenced vertices. Filled in two steps so the
//! faces can be streamed: add_faces() for every face (any pieces, file order), then finish(). Costs 13
//! bytes per vertex kept, plus 24 bytes per vertex until finish().
class SceneVertices {
 public:
  //! \throw InvalidInput for a non-finite vertex or more than 2^32 - 1 vertices.
  explicit SceneVertices(std::vector<Vec3f> positions);
  //! \throw InvalidInput when an index is >= vertex_count() (the message numbers faces over all
  //! calls), or after finish().
  void add_faces(std::span<const Tri> faces);
  //! Normalises the accumulated normals. \throw InvalidInput when no face was added.
  void finish();

  std::size_t vertex_count() const { return count_; }
  std::uint64_t face_count() const { return faces_; }  //!< faces added
  std::span<const Vec3f> positions() const { return {positions_.data(), count_}; }
  std::span<const Vec3f> normals() const { return normals_; }  //!< empty before finish()
  std::span<const std::uint8_t> referenced() const { return referenced_; }
  const Box3f& bounds() const { return bounds_; }  //!< of the referenced vertices
  bool finished() const { return !normals_.empty() || count_ == 0; }
  //! Bytes held (positions with padding, normals, flags), for memory planning.
  std::uint64_t bytes() const;

 private:
  friend class RenderScene;
  std::vector<Vec3f> positions_;  //!< one padding element at the end (Embree reads 16 bytes)
  std::size_t count_ = 0;
  std::vector<Vec3f> normals_;
  std::vector<std::uint8_t> referenced_;
  Box3f bounds_;
  std::uint64_t faces_ = 0;
  std::unique_ptr<NormalAccumulator> accumulator_;
};

//! How a RenderScene's BVH is built.
struct SceneOptions {
  //! A compact BVH (Embree's RTC_SCENE_FLAG_COMPACT): less memory, somewhat slower rays. For a scene
  //! held beside other large data; the hits are those of the default BVH up to float rounding at
  //! triangle edges.
  bool compact = false;
};

//! Immutable after construction; queries are thread-safe. Movable (a moved-from scene may only be
//! destroyed or assigned to), not copyable.
class RenderScene {
 public:
  //! Takes the arrays over (shared with Embree). Vertex normals for smooth shading are computed here
  //! with compute/vertex_normals.h (area-weighted).
  //! \throw InvalidInput when there are no faces, an index is >= vertices.size(), or a vertex is not
  //! finite; Error when Embree fails (message from Embree).
  RenderScene(std::vector<Vec3f> vertices, std::vector<Tri> faces, const SceneOptions& options = {});
  //! One chunk of a mesh: a BVH over `faces` only, on the shared vertices (finished). Faces index the
  //! whole mesh's vertices. \throw InvalidInput when `vertices` is not finished, there are no faces or
  //! an index is out of range; Error when Embree fails.
  RenderScene(std::shared_ptr<const SceneVertices> vertices, std::vector<Tri> faces);
  ~RenderScene();
  RenderScene(RenderScene&&) noexcept;
  RenderScene& operator=(RenderScene&&) noexcept;
  RenderScene(const RenderScene&) = delete;
  RenderScene& operator=(const RenderScene&) = delete;

  std::size_t vertex_count() const;
  std::size_t face_count() const;
  //! Bounding box of the vertices referenced by faces (of the whole mesh, for a chunk).
  const Box3f& bounds() const;
  //! Per vertex, 1 when some face uses it. Framing looks only at these: a mesh may carry vertices no
  //! face draws (a reconstitution keeps its unmapped vertices without their faces).
  std::span<const std::uint8_t> referenced() const;

  std::span<const Vec3f> vertices() const;
  std::span<const Tri> faces() const;  //!< this scene's faces (a chunk's, for a chunk)
  const SceneVertices& shared_vertices() const;
  std::span<const Vec3f> normals() const;  //!< unit, (0,0,0) for vertices of no or degenerate faces
  //! Bytes Embree holds for this scene (its BVH), as its device's memory monitor counted them.
  std::uint64_t bvh_bytes() const;

  //! First hit of origin + t*unit_direction with t in [t_near, t_far], or false.
  bool intersect(const Vec3f& origin, const Vec3f& unit_direction, float t_near, float t_far,
                 SurfaceHit& hit) const;
  //! The first hits of a batch of rays: met[i] = 1 and hits[i] set where rays[i] meets the surface,
  //! met[i] = 0 (hits[i] untouched) where it does not or is not a valid ray. The same hits as
  //! intersect() one ray at a time, cheaper: neighbouring entries go into one Embree ray packet, so
  //! order the rays so that neighbours are close and nearly parallel (a picture's tile of pixels).
  //! `coherent` tells Embree they are. \pre hits.size() and met.size() are at least rays.size().
  void intersect(std::span<const Ray> rays, std::span<SurfaceHit> hits, std::span<std::uint8_t> met,
                 bool coherent = true) const;
  //! True when anything is hit with t in [t_near, t_far] (occlusion ray; cheaper than intersect).
  bool occluded(const Vec3f& origin, const Vec3f& unit_direction, float t_near, float t_far) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinbank::render
