#include "compute/vertex_normals.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "compute/loop_subdivision.h"
#include "core/errors.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

// The default template, read with the project's own OBJ reader.
Mesh read_template() { return stream::read_mesh(testing::data_path("canonical_face_model.obj")); }

// Icosahedron subdivided `levels` times and projected onto the sphere of radius r around c.
Mesh icosphere(int levels, float r, Vec3f c) {
  const float p = (1.f + std::sqrt(5.f)) / 2.f;
  Mesh m;
  m.vertices = {{-1, p, 0},  {1, p, 0},  {-1, -p, 0}, {1, -p, 0}, {0, -1, p},  {0, 1, p},
                {0, -1, -p}, {0, 1, -p}, {p, 0, -1},  {p, 0, 1},  {-p, 0, -1}, {-p, 0, 1}};
  m.faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  m = loop_subdivide(m, levels);
  for (Vec3f& v : m.vertices) v = c + normalized(v) * r;
  return m;
}

TEST(VertexNormals, SphereNormalsAreRadial) {
  const Vec3f c{3, -2, 1};
  const Mesh m = icosphere(3, 5.f, c);
  const std::vector<Vec3f> n = area_weighted_normals(m.vertices, m.faces);
  ASSERT_EQ(n.size(), m.vertices.size());
  float worst = 1;
  for (std::size_t i = 0; i < n.size(); ++i) {
    EXPECT_NEAR(norm(n[i]), 1.f, 1e-6f);
    worst = std::min(worst, dot(n[i], normalized(m.vertices[i] - c)));
  }
  EXPECT_GT(worst, 0.9999f);  // within ~0.8 degrees of radial
}

TEST(VertexNormals, FlippingOrientationNegatesNormalsExactly) {
  const Mesh m = read_template();
  std::vector<Tri> flipped = m.faces;
  for (Tri& t : flipped) std::swap(t[1], t[2]);
  const std::vector<Vec3f> a = area_weighted_normals(m.vertices, m.faces);
  const std::vector<Vec3f> b = area_weighted_normals(m.vertices, flipped);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], -b[i]) << i;
}

TEST(VertexNormals, TemplateNoseTipPointsOutOfTheFace) {
  const Mesh m = read_template();
  const std::vector<Vec3f> n = area_weighted_normals(m.vertices, m.faces);
  ASSERT_EQ(n.size(), 468u);
  EXPECT_GT(n[4].z, 0.95f);  // nose_tip (canonical_face_landmarks.csv); +z is out of the face
  // The template is an open face: most of its normals point forward, and none is degenerate.
  int forward = 0;
  for (const Vec3f& v : n) {
    EXPECT_NEAR(norm(v), 1.f, 1e-6f);
    forward += v.z > 0;
  }
  EXPECT_GT(forward, 400);
}

TEST(VertexNormals, FacesWeightedByArea) {
  // Vertex 0 is shared by a triangle of area 2 in the plane z = 0 (normal +z) and one of area 0.5
  // in the plane x = 0 (normal +x): the normal is (0.5, 0, 2) normalized, not the angle or uniform mean.
  const std::vector<Vec3f> v = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::vector<Tri> f = {{0, 1, 2}, {0, 3, 4}};
  const std::vector<Vec3f> n = area_weighted_normals(v, f);
  const Vec3f expected = normalized(Vec3f{0.5f, 0, 2});
  EXPECT_NEAR(n[0].x, expected.x, 1e-7f);
  EXPECT_NEAR(n[0].y, 0.f, 1e-7f);
  EXPECT_NEAR(n[0].z, expected.z, 1e-7f);
  EXPECT_EQ(n[1], (Vec3f{0, 0, 1}));
  EXPECT_EQ(n[4], (Vec3f{1, 0, 0}));
}

TEST(VertexNormals, IsolatedAndDegenerateVerticesGetZero) {
  const std::vector<Vec3f> v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  const std::vector<Tri> f = {{0, 1, 2}, {4, 5, 6}};  // the second face is collinear
  const std::vector<Vec3f> n = area_weighted_normals(v, f);
  EXPECT_EQ(n[0], (Vec3f{0, 0, 1}));
  EXPECT_EQ(n[3], (Vec3f{0, 0, 0}));
  EXPECT_EQ(n[4], (Vec3f{0, 0, 0}));
  EXPECT_EQ(n[6], (Vec3f{0, 0, 0}));
  EXPECT_TRUE(area_weighted_normals(v, {}).size() == v.size());
}

TEST(VertexNormals, RejectsOutOfRangeIndex) {
  const std::vector<Vec3f> v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const std::vector<Tri> f = {{0, 1, 3}};
  EXPECT_THROW(area_weighted_normals(v, f), InvalidInput);
}

}  // namespace
}  // namespace skinbank

namespace skinbank {
namespace {

TEST(NormalAccumulator, PiecesGiveExactlyTheWholeMeshNormals) {
  const Mesh m = read_template();
  const std::vector<Vec3f> whole = area_weighted_normals(m.vertices, m.faces);
  NormalAccumulator acc(m.vertices);
  const std::span<const Tri> faces(m.faces);
  for (std::size_t first = 0; first < faces.size(); first += 977)
    acc.add(faces.subspan(first, std::min<std::size_t>(977, faces.size() - first)));
  const std::vector<Vec3f> pieces = std::move(acc).normals();
  ASSERT_EQ(pieces.size(), whole.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(pieces[i].x, whole[i].x) << i;
    EXPECT_EQ(pieces[i].y, whole[i].y) << i;
    EXPECT_EQ(pieces[i].z, whole[i].z) << i;
  }
}

TEST(NormalAccumulator, NamesTheBadFaceByItsPositionInTheWholeMesh) {
  const Mesh m = read_template();
  NormalAccumulator acc(m.vertices);
  acc.add(std::span<const Tri>(m.faces).first(100));
  const std::vector<Tri> bad{{0, 1, std::uint32_t(m.vertices.size())}};
  try {
    acc.add(bad);
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("face 100 "), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace skinbank
