#include "compute/template_fairing.h"

#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"

namespace skinbank {
namespace {

struct Edge {
  std::uint32_t a, b;  //!< a < b
  std::uint32_t face0, face1;
  bool interior;
};

//! The edges of the mesh with their faces (interior: exactly two faces).
std::vector<Edge> mesh_edges(const Mesh& mesh) {
  struct HalfEdge {
    std::uint32_t a, b, face;
  };
  std::vector<HalfEdge> half;
  half.reserve(mesh.faces.size() * 3);
  for (std::uint32_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t u = mesh.faces[f][k], v = mesh.faces[f][(k + 1) % 3];
      half.push_back({std::min(u, v), std::max(u, v), f});
    }
  std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.face < y.face;
  });
  std::vector<Edge> edges;
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    while (j < half.size() && half[j].a == half[i].a && half[j].b == half[i].b) ++j;
    edges.push_back(
        {half[i].a, half[i].b, half[i].face, j - i == 2 ? half[i + 1].face : half[i].face, j - i == 2});
    i = j;
  }
  return edges;
}

Vec3d face_normal(const Mesh& mesh, std::uint32_t f) {
  const Tri& t = mesh.faces[f];
  const Vec3d a(mesh.vertices[t[0]]);
  return cross(Vec3d(mesh.vertices[t[1]]) - a, Vec3d(mesh.vertices[t[2]]) - a);
}

//! Angle in degrees between the normals of an interior edge's two faces (0 when one is degenerate).
double turn(const Mesh& mesh, const Edge& e) {
  const Vec3d n0 = face_normal(mesh, e.face0), n1 = face_normal(mesh, e.face1);
  const double l = std::sqrt(squared_norm(n0) * squared_norm(n1));
  if (!(l > 0)) return 0;
  return std::acos(std::clamp(dot(n0, n1) / l, -1.0, 1.0)) * (180.0 / M_PI);
}

}  // namespace

TemplateFairing fair_template_folds(Mesh& mesh, const TemplateFairingOptions& options) {
  const std::size_t n = mesh.vertices.size();
  for (const Vec3f& p : mesh.vertices)
    if (!is_finite(p)) throw InvalidInput("template fairing: a vertex is not finite");
  for (const Tri& t : mesh.faces) {
    for (const std::uint32_t v : t)
      if (v >= n)
        throw InvalidInput("template fairing: a face indexes vertex " + std::to_string(v) + " of " +
                           std::to_string(n));
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
      throw InvalidInput("template fairing: a face repeats a vertex");
  }
  const std::vector<Edge> edges = mesh_edges(mesh);
  std::vector<std::vector<std::uint32_t>> ring(n);
  std::vector<char> boundary(n, 0);
  for (const Edge& e : edges) {
    ring[e.a].push_back(e.b);
    ring[e.b].push_back(e.a);
    if (!e.interior) boundary[e.a] = boundary[e.b] = 1;
  }

  TemplateFairing report;
  const auto folds = [&](const Mesh& m, double* largest) {
    std::vector<const Edge*> out;
    double worst = 0;
    for (const Edge& e : edges) {
      if (!e.interior) continue;
      const double t = turn(m, e);
      worst = std::max(worst, t);
      if (t >= options.fold_angle) out.push_back(&e);
    }
    if (largest) *largest = worst;
    return out;
  };
  std::vector<const Edge*> fold = folds(mesh, &report.largest_turn_before);
  report.fold_edges = fold.size();
  report.largest_turn_after = report.largest_turn_before;
  report.remaining_folds = fold.size();
  if (fold.empty()) return report;

  const std::vector<Vec3f> original = mesh.vertices;
  std::vector<char> free(n, 0);
  for (int round = 0; round < options.max_rounds && !fold.empty(); ++round) {
    // Free the folds' vertices and their rings (never the outline).
    std::vector<char> grow(n, 0);
    for (const Edge* e : fold) grow[e->a] = grow[e->b] = 1;
    for (int r = 0; r < options.rings; ++r) {
      std::vector<char> next = grow;
      for (std::size_t v = 0; v < n; ++v)
        if (grow[v])
          for (const std::uint32_t u : ring[v]) next[u] = 1;
      grow = std::move(next);
    }
    for (std::size_t v = 0; v < n; ++v)
      if (grow[v] && !boundary[v]) free[v] = 1;

    // The membrane: deg(v) x_v - sum of free neighbours = sum of fixed neighbours, per free vertex.
    std::vector<int> index(n, -1);
    int count = 0;
    for (std::size_t v = 0; v < n; ++v)
      if (free[v]) index[v] = count++;
    if (count == 0) break;
    std::vector<Eigen::Triplet<double>> entries;
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(count, 3);
    for (std::size_t v = 0; v < n; ++v) {
      if (index[v] < 0) continue;
      const int i = index[v];
      entries.emplace_back(i, i, double(ring[v].size()));
      for (const std::uint32_t u : ring[v]) {
        if (index[u] >= 0) {
          entries.emplace_back(i, index[u], -1.0);
        } else {
          rhs(i, 0) += original[u].x;
          rhs(i, 1) += original[u].y;
          rhs(i, 2) += original[u].z;
        }
      }
    }
    Eigen::SparseMatrix<double> a(count, count);
    a.setFromTriplets(entries.begin(), entries.end());
    // Every free vertex is joined to the outline through the mesh, so the system is definite; a mesh
    // whose folds leave no fixed vertex to lean on is left as it is.
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
    if (solver.info() != Eigen::Success) break;
    const Eigen::MatrixXd x = solver.solve(rhs);
    if (solver.info() != Eigen::Success || !x.allFinite()) break;
    mesh.vertices = original;
    for (std::size_t v = 0; v < n; ++v)
      if (index[v] >= 0) mesh.vertices[v] = Vec3f(Vec3d{x(index[v], 0), x(index[v], 1), x(index[v], 2)});
    report.moved = std::size_t(count);
    fold = folds(mesh, &report.largest_turn_after);
  }
  report.remaining_folds = fold.size();
  return report;
}

}  // namespace skinbank
