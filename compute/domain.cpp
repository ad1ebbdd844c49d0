#include "compute/domain.h"

#include <string>

#include "compute/vertex_normals.h"
#include "core/errors.h"

namespace skinbank {

SubdivisionHierarchy::SubdivisionHierarchy(const Mesh& template_mesh, int base_levels, int domain_levels)
    : base_levels_(base_levels),
      domain_levels_(domain_levels),
      template_vertices_(template_mesh.vertices.size()) {
  if (base_levels < 0 || base_levels > 4 || domain_levels < 0 || domain_levels > 4)
    throw InvalidInput("subdivision levels must be in [0, 4] (base " + std::to_string(base_levels) +
                       ", domain " + std::to_string(domain_levels) + ")");
  std::vector<Tri> faces = template_mesh.faces;
  std::uint32_t count = std::uint32_t(template_mesh.vertices.size());
  for (int i = 0; i < base_levels + domain_levels; ++i) {
    LoopStep step = make_loop_step(faces, count);
    faces = step.faces;
    count = std::uint32_t(step.offsets.size() - 1);
    (i < base_levels ? base_steps_ : domain_steps_).push_back(std::move(step));
    if (i + 1 == base_levels) {
      base_faces_ = faces;
      base_vertices_ = count;
    }
  }
  if (base_levels == 0) {
    base_faces_ = template_mesh.faces;
    base_vertices_ = template_mesh.vertices.size();
  }
}

std::size_t SubdivisionHierarchy::domain_triangle_count() const {
  return domain_steps_.empty() ? base_faces_.size() : domain_steps_.back().faces.size();
}

std::vector<Vec3f> SubdivisionHierarchy::to_base(std::span<const Vec3f> template_positions) const {
  if (template_positions.size() != template_vertices_)
    throw InvalidInput("to_base: " + std::to_string(template_positions.size()) +
                       " positions for a template of " + std::to_string(template_vertices_) + " vertices");
  std::vector<Vec3f> p(template_positions.begin(), template_positions.end());
  for (const LoopStep& s : base_steps_) p = s.apply(p);
  return p;
}

NormalMesh SubdivisionHierarchy::domain(std::span<const Vec3f> base_vertices) const {
  if (base_vertices.size() != base_vertices_)
    throw InvalidInput("domain: " + std::to_string(base_vertices.size()) + " base vertices, expected " +
                       std::to_string(base_vertices_));
  NormalMesh m;
  m.vertices.assign(base_vertices.begin(), base_vertices.end());
  for (const LoopStep& s : domain_steps_) m.vertices = s.apply(m.vertices);
  m.faces = domain_steps_.empty() ? base_faces_ : domain_steps_.back().faces;
  m.normals = area_weighted_normals(m.vertices, m.faces);
  return m;
}

}  // namespace skinbank
