#pragma once
// The template's Loop hierarchy: template -> base model (base_levels steps, paper 001 section 3.2) ->
// domain (domain_levels further steps, paper 000 section 5.1). Connectivity is the same for every
// subject, so it is computed once; a domain for a given base model is then a few sparse linear maps
// plus area-weighted normals (method.md "domain").
#include <span>
#include <vector>

#include "compute/loop_subdivision.h"
#include "compute/point_to_surface.h"
#include "core/types.h"

namespace skinbank {

class SubdivisionHierarchy {
 public:
  //! \throw InvalidInput if the template is not a manifold triangle mesh or levels are out of [0, 4].
  SubdivisionHierarchy(const Mesh& template_mesh, int base_levels, int domain_levels);

  int base_levels() const { return base_levels_; }
  int domain_levels() const { return domain_levels_; }
  std::size_t template_vertex_count() const { return template_vertices_; }
  //! Vertex count and faces of the base model.
  std::size_t base_vertex_count() const { return base_vertices_; }
  const std::vector<Tri>& base_faces() const { return base_faces_; }
  std::size_t domain_triangle_count() const;

  //! The template (or a deformed template) subdivided to base level.
  std::vector<Vec3f> to_base(std::span<const Vec3f> template_positions) const;
  //! The domain of a base model: positions, faces, unit area-weighted normals.
  //! \pre base_vertices.size() == base_vertex_count()
  NormalMesh domain(std::span<const Vec3f> base_vertices) const;

 private:
  int base_levels_, domain_levels_;
  std::size_t template_vertices_, base_vertices_;
  std::vector<LoopStep> base_steps_, domain_steps_;
  std::vector<Tri> base_faces_;
};

}  // namespace skinbank
