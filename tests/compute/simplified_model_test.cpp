#include "compute/simplified_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "compute/loop_subdivision.h"
#include "compute/vertex_clustering.h"
#include "core/errors.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

// A wavy n x n grid of quads split into triangles.
Mesh grid(int n) {
  Mesh m;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j)
      m.vertices.push_back(
          {float(i) / n, float(j) / n, 0.05f * std::sin(6.f * i / n) * std::cos(5.f * j / n)});
  const auto at = [n](int i, int j) { return std::uint32_t(i * (n + 1) + j); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      m.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return m;
}

TEST(SimplifiedModel, ReachesTheTargetSizeAndCanBeSubdivided) {
  const Mesh dense = grid(100);  // 20,000 triangles
  const Mesh s = simplified_model(dense, {2000});
  EXPECT_LE(s.faces.size(), 2000u);
  EXPECT_GT(s.faces.size(), 1000u);
  EXPECT_NO_THROW(make_loop_steps(s.faces, std::uint32_t(s.vertices.size()), 2));
  // Shape-preserving: every simplified vertex is a vertex of the input.
  for (const Vec3f& p : s.vertices)
    EXPECT_LT(std::fabs(p.z - 0.05f * std::sin(6.f * p.x) * std::cos(5.f * p.y)), 1e-5f);
  const SimplifiedDomain domain(s.faces, std::uint32_t(s.vertices.size()), 1);
  const NormalMesh d = domain.domain(s.vertices);
  EXPECT_EQ(d.faces.size(), 4 * s.faces.size());
  EXPECT_EQ(domain.triangle_count(), d.faces.size());
  EXPECT_THROW(domain.domain(std::vector<Vec3f>(3)), InvalidInput);
}

TEST(SimplifiedModel, MakeManifoldRepairsBowtiesAndCrowdedEdges) {
  // Two triangles touching at one vertex (a bowtie), a third and fourth face on one edge, a
  // degenerate and a duplicate face.
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}, {1, 1, 1}, {1, 1, -1}};
  m.faces = {{0, 1, 2}, {0, 3, 4}, {0, 1, 5}, {0, 1, 6}, {1, 1, 2}, {0, 1, 2}};
  EXPECT_THROW(make_loop_step(m.faces, std::uint32_t(m.vertices.size())), InvalidInput);
  const Mesh fixed = make_manifold(m);
  EXPECT_EQ(fixed.faces.size(), 3u);  // {0,1,2}, {0,3,4}, {0,1,5}
  EXPECT_NO_THROW(make_loop_step(fixed.faces, std::uint32_t(fixed.vertices.size())));
  EXPECT_EQ(fixed.vertices.size(), 7u);  // vertex 0 split in two, vertex 6 gone
}

//! Edges whose two faces' normals make a cos below -0.5 (folds sharper than 120 degrees).
std::size_t fold_edges(const Mesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<Vec3d>> edges;
  for (const Tri& t : m.faces) {
    const Vec3d a(m.vertices[t[0]]);
    const Vec3d n = normalized(cross(Vec3d(m.vertices[t[1]]) - a, Vec3d(m.vertices[t[2]]) - a));
    for (int k = 0; k < 3; ++k) edges[std::minmax(t[k], t[(k + 1) % 3])].push_back(n);
  }
  std::size_t folds = 0;
  for (const auto& [e, n] : edges) folds += n.size() == 2 && dot(n[0], n[1]) < -0.5;
  return folds;
}

TEST(SimplifiedModel, DropFoldsRemovesBothFacesOfAFoldAndKeepsSharpCorners) {
  // A triangle with a neighbour folded back over it (normals opposite), and apart from them two faces
  // meeting at a right angle.
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.2f, 0.2f, 0.01f},
                {5, 0, 0}, {6, 0, 0}, {5, 1, 0}, {5, 0, 1}};
  m.faces = {{0, 1, 2}, {2, 1, 3}, {4, 5, 6}, {4, 7, 5}};
  ASSERT_EQ(fold_edges(m), 1u);
  const Mesh d = drop_folds(m, -0.5);
  ASSERT_EQ(d.faces.size(), 2u);
  for (const Tri& t : d.faces)
    for (std::uint32_t i : t) EXPECT_GE(d.vertices[i].x, 5.f);
  EXPECT_EQ(fold_edges(d), 0u);
}

TEST(SimplifiedModel, IgeasModelHasNoFold) {
  // igea's simplified model as `add --stages 2` makes it: from the clustering proxy of 100,000
  // triangles (cli::auto_proxy_triangles of its 268,686). Without dropping folds it has some.
  const Mesh scan = stream::read_mesh(testing::data_path("igea.ply"));
  Box3f box;
  for (const Vec3f& p : scan.vertices) box.add(p);
  VertexClustering clustering(box, scan.vertices.size(), scan.faces.size(), ClusteringOptions{100000});
  clustering.add_vertices(scan.vertices);
  clustering.add_triangles(scan.faces);
  const Mesh proxy = clustering.extract();
  SimplifyOptions keep_folds;
  keep_folds.min_dihedral_cos = -1;
  EXPECT_GE(fold_edges(simplified_model(proxy, keep_folds)), 5u);
  const Mesh s = simplified_model(proxy);
  EXPECT_EQ(fold_edges(s), 0u);
  EXPECT_GT(s.faces.size(), 1800u);  // the folds cost a few faces of 2,000
  EXPECT_NO_THROW(make_loop_steps(s.faces, std::uint32_t(s.vertices.size()), 1));
}

}  // namespace
}  // namespace skinbank
