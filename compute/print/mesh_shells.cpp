#include "compute/print/mesh_shells.h"
#include "compute/print/print_units.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "compute/print/detail/disjoint_sets.h"
#include "core/errors.h"

namespace skinbank::print {

ShellLabels label_shells(const Mesh& mesh) {
  const std::size_t nv = mesh.vertices.size(), nf = mesh.faces.size();
  if (nf >= (std::size_t(1) << 30)) throw InvalidInput("label_shells: more than 2^30 triangles");
  const auto valid = [&](const Tri& t) {
    return t[0] < nv && t[1] < nv && t[2] < nv && t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
  };
  // Edges bucketed by their smaller vertex (CSR): faces meeting in a bucket with the same other
  // vertex share that edge.
  std::vector<std::uint32_t> offset(nv + 1, 0);
  for (const Tri& t : mesh.faces)
    if (valid(t))
      for (int e = 0; e < 3; ++e) ++offset[std::min(t[e], t[(e + 1) % 3]) + 1];
  std::partial_sum(offset.begin(), offset.end(), offset.begin());
  std::vector<std::array<std::uint32_t, 2>> edges(offset[nv]);  // {other vertex, face}
  {
    std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t f = 0; f < nf; ++f) {
      const Tri& t = mesh.faces[f];
      if (!valid(t)) continue;
      for (int e = 0; e < 3; ++e) {
        const std::uint32_t a = t[e], b = t[(e + 1) % 3];
        edges[fill[std::min(a, b)]++] = {std::max(a, b), std::uint32_t(f)};
      }
    }
  }
  DisjointSets sets(nf);
  for (std::size_t v = 0; v < nv; ++v)
    for (std::uint32_t i = offset[v]; i < offset[v + 1]; ++i)
      for (std::uint32_t j = i + 1; j < offset[v + 1]; ++j)
        if (edges[i][0] == edges[j][0]) sets.unite(edges[i][1], edges[j][1]);
  std::vector<std::array<std::uint32_t, 2>>().swap(edges);

  ShellLabels out;
  out.labels.assign(nf, ShellLabels::kNoShell);
  // Volume terms relative to the box centre keep them small.
  Box3f box;
  for (const Tri& t : mesh.faces)
    if (valid(t))
      for (std::uint32_t v : t) box.add(mesh.vertices[v]);
  const Vec3d ref = box.empty() ? Vec3d{} : static_cast<Vec3d>(box.center());
  for (std::size_t f = 0; f < nf; ++f) {
    const Tri& t = mesh.faces[f];
    if (!valid(t)) continue;
    const std::uint32_t root = sets.find(std::uint32_t(f));
    if (root == f) {
      out.labels[f] = std::uint32_t(out.shells.size());
      out.shells.emplace_back();
    } else {
      out.labels[f] = out.labels[root];  // the root is the set's smallest face, labelled already
    }
    Shell& s = out.shells[out.labels[f]];
    ++s.triangles;
    const Vec3d a = static_cast<Vec3d>(mesh.vertices[t[0]]) - ref;
    const Vec3d b = static_cast<Vec3d>(mesh.vertices[t[1]]) - ref;
    const Vec3d c = static_cast<Vec3d>(mesh.vertices[t[2]]) - ref;
    s.volume += dot(a, cross(b, c)) / 6.0;
  }
  return out;
}

ShellRemoval remove_small_shells(Mesh& mesh, double min_fraction) {
  if (!(min_fraction >= 0 && min_fraction <= 1))
    throw InvalidInput("the smallest shell kept must be a fraction in [0, 1] of the largest");
  const ShellLabels l = label_shells(mesh);
  ShellRemoval r;
  if (l.shells.empty()) return r;
  std::size_t largest = 0;
  for (std::size_t s = 1; s < l.shells.size(); ++s)
    if (std::fabs(l.shells[s].volume) > std::fabs(l.shells[largest].volume)) largest = s;
  const double limit = min_fraction * std::fabs(l.shells[largest].volume);
  std::vector<char> keep(l.shells.size(), 0);
  for (std::size_t s = 0; s < l.shells.size(); ++s) {
    keep[s] = s == largest || std::fabs(l.shells[s].volume) >= limit;
    if (keep[s]) {
      ++r.kept;
    } else {
      ++r.removed;
      r.triangles_removed += l.shells[s].triangles;
      r.volume_removed += std::fabs(l.shells[s].volume);
    }
  }
  if (r.removed == 0) return r;
  std::size_t kept_faces = 0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    if (l.labels[f] != ShellLabels::kNoShell && keep[l.labels[f]]) mesh.faces[kept_faces++] = mesh.faces[f];
  mesh.faces.resize(kept_faces);
  drop_unreferenced(mesh);
  return r;
}

}  // namespace skinbank::print
