// Self-intersection test (Embree broad phase, exact narrow phase) and the bisection for the largest
// factor that keeps a shape free of them.
#include "compute/self_intersection.h"

#include <gtest/gtest.h>

#include "compute/domain.h"
#include "compute/reconstitution.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

// k x k quads of a unit square at height z, vertex index offset `first`.
void add_sheet(Mesh& m, int k, float z, float shift = 0) {
  const std::uint32_t first = std::uint32_t(m.vertices.size());
  for (int j = 0; j <= k; ++j)
    for (int i = 0; i <= k; ++i) m.vertices.push_back({float(i) / k + shift, float(j) / k + shift, z});
  auto id = [&](int i, int j) { return first + std::uint32_t(j * (k + 1) + i); };
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < k; ++i) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
}

TEST(SelfIntersection, FlatSheetIsCleanAFoldIsNot) {
  Mesh m;
  add_sheet(m, 10, 0);
  EXPECT_EQ(find_self_intersections(m.vertices, m.faces).pairs, 0u);
  // A second sheet crossing the first at a slant.
  Mesh crossing = m;
  const std::size_t first = crossing.vertices.size();
  add_sheet(crossing, 4, 0, 0.1f);
  for (std::size_t v = first; v < crossing.vertices.size(); ++v)
    crossing.vertices[v].z = crossing.vertices[v].x - 0.5f;
  const SelfIntersections s = find_self_intersections(crossing.vertices, crossing.faces);
  EXPECT_GT(s.pairs, 0u);
  ASSERT_FALSE(s.examples.empty());
  for (const auto& [a, b] : s.examples) {
    EXPECT_LT(a, b);
    EXPECT_LT(a, m.faces.size());  // one triangle of each sheet
    EXPECT_GE(b, m.faces.size());
  }
  Mesh bad = m;
  bad.faces.push_back({0, 1, 99999});
  EXPECT_THROW(find_self_intersections(bad.vertices, bad.faces), InvalidInput);
}

TEST(SelfIntersection, BisectionFindsWhereTwoSheetsMeet) {
  // Sheet B, steeply tilted (z = 1 - f + 10 x), comes down by f; its edge x = 0 touches sheet A
  // (z = 0) at f = 1, and B cuts through A for every f in [1, 11].
  Mesh m;
  add_sheet(m, 6, 0);
  const std::size_t first = m.vertices.size();
  add_sheet(m, 6, 1);
  auto shape = [&](double f) {
    std::vector<Vec3f> v = m.vertices;
    for (std::size_t i = first; i < v.size(); ++i) v[i].z = float(1 - f + 10 * v[i].x);
    return v;
  };
  const SafeFactor s = largest_safe_factor(shape, m.faces, 3.0);
  EXPECT_FALSE(s.requested_ok);
  EXPECT_GT(s.pairs, 0u);
  EXPECT_EQ(s.base_pairs, 0u);
  EXPECT_NEAR(s.largest_safe, 1.0, 3.0 * 2e-3);
  EXPECT_LT(s.largest_safe, 1.0);
  // Intersections the shape has at factor 0 already (two static crossing triangles) do not count.
  Mesh with = m;
  const std::uint32_t n = std::uint32_t(with.vertices.size());
  with.vertices.insert(with.vertices.end(),
                       {{5, 5, 0}, {6, 5, 0}, {5, 6, 0}, {5.2f, 5.2f, -1}, {5.2f, 5.2f, 1}, {5.3f, 4, 0}});
  with.faces.push_back({n, n + 1, n + 2});
  with.faces.push_back({n + 3, n + 4, n + 5});
  auto shape_with = [&](double f) {
    std::vector<Vec3f> v = shape(f);
    v.insert(v.end(), with.vertices.begin() + n, with.vertices.end());
    return v;
  };
  const SafeFactor relative = largest_safe_factor(shape_with, with.faces, 3.0);
  EXPECT_EQ(relative.base_pairs, 1u);
  EXPECT_NEAR(relative.largest_safe, s.largest_safe, 1e-12);
  const SafeFactor fine = largest_safe_factor(shape, m.faces, 0.5);
  EXPECT_TRUE(fine.requested_ok);
  EXPECT_EQ(fine.largest_safe, 0.5);
}

TEST(SelfIntersection, TemplateBaseIsCleanAndAWildCaricatureIsNot) {
  const Mesh tmpl = stream::read_mesh(testing::data_path("canonical_face_model.obj"));
  const SubdivisionHierarchy h(tmpl, 1, 0);
  FramedBase subject{h.to_base(tmpl.vertices), {}};
  EXPECT_EQ(find_self_intersections(subject.base, h.base_faces()).pairs, 0u);
  // A center face that differs by a random-looking wobble: exaggerating it far folds the surface.
  std::vector<Vec3d> center(subject.base.size());
  for (std::size_t i = 0; i < center.size(); ++i)
    center[i] = Vec3d(subject.base[i]) + Vec3d{0, 0, 0.3 * std::sin(double(i) * 1.7)};
  const SafeFactor s =
      largest_safe_factor([&](double f) { return exaggerate(subject, center, f); }, h.base_faces(), 50);
  EXPECT_FALSE(s.requested_ok);
  EXPECT_GT(s.largest_safe, 0.0);
  EXPECT_LT(s.largest_safe, 50.0);
  EXPECT_EQ(find_self_intersections(exaggerate(subject, center, s.largest_safe), h.base_faces()).pairs, 0u);
}

}  // namespace
}  // namespace skinbank
