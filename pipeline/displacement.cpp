#include "pipeline/displacement.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>

#include "compute/domain.h"
#include "compute/reconstitution.h"
#include "compute/template_fairing.h"
#include "compute/vertex_normals.h"
#include "stream/mesh_reader.h"
#include "stream/obj_texcoords.h"

namespace skinbank::pipeline {

std::vector<TexCoord> bank_template_texcoords(const store::TemplateRecord& tmpl,
                                              const std::filesystem::path& obj) {
  Mesh mesh = stream::read_mesh(obj);
  // Banks store the template as fitted: with its folds faired (as add prepares it), or as read when
  // they were made before that preparation.
  auto same = [&](const Mesh& m) { return m.vertices == tmpl.mesh.vertices && m.faces == tmpl.mesh.faces; };
  if (!same(mesh)) fair_template_folds(mesh);
  if (!same(mesh))
    throw InvalidInput(obj.string() + ": not the bank's template (" + std::to_string(mesh.vertices.size()) +
                       " vertices, " + std::to_string(mesh.faces.size()) + " faces; the bank's has " +
                       std::to_string(tmpl.mesh.vertices.size()) + " and " +
                       std::to_string(tmpl.mesh.faces.size()) +
                       ", or other positions); give the template it was made with (`template`)");
  std::vector<TexCoord> uv = stream::read_obj_vertex_texcoords(obj);
  if (uv.size() != tmpl.mesh.vertices.size())
    throw InvalidInput(obj.string() + ": texture coordinates for " + std::to_string(uv.size()) + " of " +
                       std::to_string(tmpl.mesh.vertices.size()) + " vertices");
  return uv;
}

SkinTexture read_skin_texture(const store::Bank& bank, const std::string& id,
                              std::span<const TexCoord> template_uv) {
  store::SubjectReader reader = bank.open_subject(id);
  if (reader.read_two_stage())
    throw InvalidInput(bank.path().string() + ": subject '" + id +
                       "' has a two-stage skin (on its simplified model); displacement maps need a one-stage "
                       "subject (add `stages` 1)");
  const store::SubjectInfo& info = reader.info();
  const store::TemplateRecord tmpl = bank.read_template();
  const SubdivisionHierarchy hierarchy(tmpl.mesh, int(info.base_loop_levels), int(info.domain_levels));
  SkinTexture s;
  s.domain = hierarchy.domain(reader.base_vertices());
  s.domain_uv =
      subdivide_texcoords(tmpl.mesh.faces, template_uv, int(info.base_loop_levels + info.domain_levels));
  if (s.domain_uv.size() != s.domain.vertices.size())
    throw InvalidInput("the template's texture coordinates do not match the domain");
  const std::uint64_t n = info.vertex_count;
  s.tuples.resize(n);
  constexpr std::uint64_t kChunk = 1 << 16;
  for (std::uint64_t first = 0; first < n; first += kChunk)
    reader.read_skin(first, std::span<SkinTuple>(s.tuples).subspan(first, std::min(kChunk, n - first)));
  s.uv.resize(n);
  s.d.resize(n);
  const std::size_t faces = s.domain.faces.size();
  tbb::parallel_for(std::uint64_t(0), n, [&](std::uint64_t i) {
    const SkinTuple& t = s.tuples[i];
    if (!t.mapped()) {
      s.uv[i] = {0, 0};
      s.d[i] = std::numeric_limits<float>::quiet_NaN();
      return;
    }
    if (t.triangle >= faces)
      throw StoreError(bank.path().string() + ": subject '" + id +
                       "' has a skin tuple on a missing triangle");
    s.uv[i] = tuple_texcoord(s.domain.faces, s.domain_uv, t);
    s.d[i] = t.d;
  });
  return s;
}

DisplacementMap bake_displacement(const store::Bank& bank, const std::string& id, const SkinTexture& skin,
                                  std::uint32_t size, std::uint32_t padding, bool normals) {
  store::SubjectReader reader = bank.open_subject(id);
  const std::uint64_t nf = reader.info().triangle_count;
  DisplacementBaker baker(size, normals);
  constexpr std::uint64_t kChunk = 1 << 16;
  if (!normals) {
    std::vector<Tri> faces;
    for (std::uint64_t first = 0; first < nf; first += kChunk) {
      faces.resize(std::min(kChunk, nf - first));
      reader.read_faces(first, faces);
      baker.add(faces, skin.uv, skin.d);
    }
    return std::move(baker).finish(padding);
  }
  const std::size_t nv = skin.tuples.size();
  std::vector<Vec3f> positions(nv);
  Reconstitutor(skin.domain, 1.0, SimilarityTransform{}).evaluate(skin.tuples, positions);
  const std::uint64_t nu = reader.unmapped_count();
  for (std::uint64_t first = 0; first < nu; first += kChunk) {
    const std::size_t here = std::min(kChunk, nu - first);
    std::vector<std::uint32_t> index(here);
    std::vector<Vec3f> position(here);
    reader.read_unmapped(first, index, position);
    for (std::size_t k = 0; k < here; ++k) {
      if (index[k] >= nv)
        throw StoreError(bank.path().string() + ": subject '" + id + "' has an unmapped vertex out of range");
      positions[index[k]] = position[k];
    }
  }
  std::vector<Tri> faces(nf);
  for (std::uint64_t first = 0; first < nf; first += kChunk)
    reader.read_faces(first, std::span<Tri>(faces).subspan(first, std::min(kChunk, nf - first)));
  for (const Tri& t : faces)
    for (std::uint32_t v : t)
      if (v >= nv)
        throw StoreError(bank.path().string() + ": subject '" + id + "' has a face index out of range");
  const std::vector<Vec3f> scan_normals = area_weighted_normals(positions, faces);
  std::vector<Vec3f>().swap(positions);
  const std::vector<std::array<float, 3>> tangent =
      tangent_space_normals(skin.domain, skin.domain_uv, skin.tuples, scan_normals);
  baker.add(faces, skin.uv, skin.d, tangent);
  return std::move(baker).finish(padding);
}

}  // namespace skinbank::pipeline
