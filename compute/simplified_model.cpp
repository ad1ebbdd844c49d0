#include "compute/simplified_model.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <string>

#include "compute/vertex_normals.h"
#include "core/errors.h"

namespace skinbank {

namespace {

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
}

}  // namespace

Mesh make_manifold(const Mesh& mesh) {
  const std::uint32_t nv = std::uint32_t(mesh.vertices.size());
  // 1. Degenerate and duplicate faces out; at most two faces per edge (first come, first kept).
  std::vector<Tri> faces;
  {
    std::map<std::array<std::uint32_t, 3>, bool> seen;
    std::map<std::uint64_t, int> edge_faces;
    for (const Tri& t : mesh.faces) {
      for (std::uint32_t i : t)
        if (i >= nv) throw InvalidInput("simplified model: a face index is out of range");
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
      std::array<std::uint32_t, 3> key = t;
      std::sort(key.begin(), key.end());
      if (!seen.emplace(key, true).second) continue;
      bool full = false;
      for (int k = 0; k < 3; ++k) full = full || edge_faces[edge_key(t[k], t[(k + 1) % 3])] >= 2;
      if (full) continue;
      for (int k = 0; k < 3; ++k) ++edge_faces[edge_key(t[k], t[(k + 1) % 3])];
      faces.push_back(t);
    }
  }
  // 2. Split vertices where several fans meet: the faces around a vertex, joined when they share an
  //    edge through it; each fan beyond the first gets its own copy of the vertex.
  std::vector<Vec3f> vertices(mesh.vertices.begin(), mesh.vertices.end());
  {
    std::vector<std::vector<std::uint32_t>> around(nv);
    for (std::uint32_t f = 0; f < faces.size(); ++f)
      for (std::uint32_t i : faces[f]) around[i].push_back(f);
    for (std::uint32_t v = 0; v < nv; ++v) {
      std::vector<std::uint32_t>& fs = around[v];
      if (fs.size() < 2) continue;
      std::vector<std::uint32_t> fan(fs.size());
      std::iota(fan.begin(), fan.end(), 0u);
      const auto find = [&](std::uint32_t i) {
        while (fan[i] != i) i = fan[i] = fan[fan[i]];
        return i;
      };
      for (std::size_t a = 0; a < fs.size(); ++a)
        for (std::size_t b = a + 1; b < fs.size(); ++b) {
          int shared = 0;
          for (std::uint32_t x : faces[fs[a]])
            for (std::uint32_t y : faces[fs[b]]) shared += x == y;
          if (shared >= 2) fan[find(std::uint32_t(a))] = find(std::uint32_t(b));
        }
      std::map<std::uint32_t, std::uint32_t> copy_of_fan;
      for (std::size_t a = 0; a < fs.size(); ++a) {
        const std::uint32_t root = find(std::uint32_t(a));
        auto [it, fresh] = copy_of_fan.emplace(root, 0);
        if (fresh) {
          if (copy_of_fan.size() == 1) {
            it->second = v;
          } else {
            it->second = std::uint32_t(vertices.size());
            vertices.push_back(mesh.vertices[v]);
          }
        }
        for (std::uint32_t& i : faces[fs[a]])
          if (i == v) i = it->second;
      }
    }
  }
  // 3. Unused vertices out.
  std::vector<std::uint32_t> remap(vertices.size(), 0xffffffffu);
  Mesh out;
  for (Tri& t : faces)
    for (std::uint32_t& i : t) {
      if (remap[i] == 0xffffffffu) {
        remap[i] = std::uint32_t(out.vertices.size());
        out.vertices.push_back(vertices[i]);
      }
      i = remap[i];
    }
  out.faces = std::move(faces);
  return out;
}

Mesh drop_folds(Mesh mesh, double min_cos) {
  // Each pass drops every fold it sees; making the rest manifold can expose new folds only where a
  // dropped face leaves a fan split in two, so a few passes suffice (igea's and the 4M input's models:
  // two). Bounded all the same.
  for (int pass = 0; pass < 16; ++pass) {
    std::vector<Vec3d> normal(mesh.faces.size());
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      const Tri& t = mesh.faces[f];
      const Vec3d a(mesh.vertices[t[0]]);
      normal[f] = normalized(cross(Vec3d(mesh.vertices[t[1]]) - a, Vec3d(mesh.vertices[t[2]]) - a));
    }
    std::map<std::uint64_t, std::vector<std::uint32_t>> edge_faces;
    for (std::uint32_t f = 0; f < mesh.faces.size(); ++f)
      for (int k = 0; k < 3; ++k)
        edge_faces[edge_key(mesh.faces[f][k], mesh.faces[f][(k + 1) % 3])].push_back(f);
    std::vector<char> drop(mesh.faces.size(), 0);
    bool any = false;
    for (const auto& [key, fs] : edge_faces)
      if (fs.size() == 2 && dot(normal[fs[0]], normal[fs[1]]) < min_cos)
        drop[fs[0]] = drop[fs[1]] = any = true;
    if (!any) break;
    Mesh kept;
    kept.vertices = std::move(mesh.vertices);
    for (std::size_t f = 0; f < mesh.faces.size(); ++f)
      if (!drop[f]) kept.faces.push_back(mesh.faces[f]);
    mesh = make_manifold(kept);
  }
  return mesh;
}

Mesh simplified_model(const Mesh& mesh, const SimplifyOptions& options) {
  if (mesh.faces.empty()) throw InvalidInput("simplified model: the mesh has no faces");
  for (const Tri& t : mesh.faces)
    for (std::uint32_t i : t)
      if (i >= mesh.vertices.size()) throw InvalidInput("simplified model: a face index is out of range");
  std::vector<unsigned int> indices(mesh.faces.size() * 3), out(indices.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) indices[3 * f + k] = mesh.faces[f][k];
  const std::size_t target = std::min(indices.size(), 3 * options.target_triangles);
  // An error bound that never stops the collapse early: the target size decides.
  std::size_t n = meshopt_simplify(out.data(), indices.data(), indices.size(), &mesh.vertices[0].x,
                                   mesh.vertices.size(), sizeof(Vec3f), target, 1.f, 0, nullptr);
  if (n > 2 * target) {
    // Topology (many small pieces of a clustering proxy) keeps edge collapse from getting near the
    // target: the sloppy simplifier (vertex grid) reaches it.
    n = meshopt_simplifySloppy(out.data(), indices.data(), indices.size(), &mesh.vertices[0].x,
                               mesh.vertices.size(), sizeof(Vec3f), target, 1.f, nullptr);
  }
  Mesh soup;
  soup.vertices = mesh.vertices;
  for (std::size_t i = 0; i + 2 < n; i += 3) soup.faces.push_back({out[i], out[i + 1], out[i + 2]});
  Mesh result = make_manifold(soup);
  if (options.min_dihedral_cos > -1) result = drop_folds(std::move(result), options.min_dihedral_cos);
  if (result.faces.empty())
    throw SolverError("simplified model: nothing of the mesh survived simplification");
  return result;
}

SimplifiedDomain::SimplifiedDomain(std::span<const Tri> faces, std::uint32_t vertex_count, int levels)
    : faces_(faces.begin(), faces.end()), vertex_count_(vertex_count) {
  if (levels < 0 || levels > 3) throw InvalidInput("simplified model: levels must lie in [0, 3]");
  steps_ = make_loop_steps(faces, vertex_count, levels);
}

NormalMesh SimplifiedDomain::domain(std::span<const Vec3f> vertices) const {
  if (vertices.size() != vertex_count_)
    throw InvalidInput("simplified model: " + std::to_string(vertices.size()) + " vertices, expected " +
                       std::to_string(vertex_count_));
  NormalMesh m;
  m.vertices.assign(vertices.begin(), vertices.end());
  for (const LoopStep& s : steps_) m.vertices = s.apply(m.vertices);
  m.faces = steps_.empty() ? faces_ : steps_.back().faces;
  m.normals = area_weighted_normals(m.vertices, m.faces);
  return m;
}

std::size_t SimplifiedDomain::triangle_count() const {
  return steps_.empty() ? faces_.size() : steps_.back().faces.size();
}

}  // namespace skinbank
