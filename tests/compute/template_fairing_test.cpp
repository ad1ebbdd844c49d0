#include "compute/template_fairing.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

//! A flat (n+1) x (n+1) grid in the z = 0 plane, unit spacing, two triangles per cell.
Mesh grid(int n) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.vertices.push_back({float(i), float(j), 0});
  const auto at = [n](int i, int j) { return std::uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return m;
}

TEST(TemplateFairing, ASheetWithoutFoldsIsLeftAsItIs) {
  Mesh m = grid(6);
  for (Vec3f& p : m.vertices) p.z = 0.1f * std::sin(p.x) * std::cos(p.y);  // curved, nowhere folded
  const Mesh before = m;
  const TemplateFairing r = fair_template_folds(m);
  EXPECT_EQ(r.fold_edges, 0u);
  EXPECT_EQ(r.moved, 0u);
  EXPECT_EQ(m.vertices, before.vertices);
}

TEST(TemplateFairing, AFoldIsFairedIntoTheSurfaceAroundIt) {
  // One interior vertex pulled past its neighbours folds the faces around it over (180 degrees).
  Mesh m = grid(6);
  const std::uint32_t v = 3 * 7 + 3;
  m.vertices[v] = {5.5f, 3.2f, 0.3f};
  const TemplateFairing r = fair_template_folds(m);
  EXPECT_GT(r.fold_edges, 0u);
  EXPECT_GT(r.largest_turn_before, 90.0);
  EXPECT_EQ(r.remaining_folds, 0u);
  EXPECT_LT(r.largest_turn_after, 1.0);
  // The membrane over a flat outline is flat, and the fold's vertex lands inside its ring again.
  for (const Vec3f& p : m.vertices) EXPECT_NEAR(p.z, 0.0f, 1e-5f);
  EXPECT_GT(m.vertices[v].x, 2.0f);
  EXPECT_LT(m.vertices[v].x, 4.0f);
  // The outline does not move.
  const Mesh flat = grid(6);
  for (std::uint32_t i = 0; i < m.vertices.size(); ++i) {
    const int x = int(i % 7), y = int(i / 7);
    if (x == 0 || y == 0 || x == 6 || y == 6) EXPECT_EQ(m.vertices[i], flat.vertices[i]) << i;
  }
}

TEST(TemplateFairing, TheCanonicalFaceLosesItsCurledLipsAndNothingElse) {
  Mesh m = stream::read_mesh(testing::data_path("canonical_face_model.obj"));
  const Mesh before = m;
  const TemplateFairing r = fair_template_folds(m);
  // The folds are the inner lips rolled into the mouth and the mouth corners' pockets.
  EXPECT_GT(r.fold_edges, 0u);
  EXPECT_GT(r.largest_turn_before, 120.0);
  EXPECT_EQ(r.remaining_folds, 0u);
  EXPECT_LT(r.largest_turn_after, 90.0);
  EXPECT_GT(r.moved, 0u);
  EXPECT_LT(r.moved, 80u);
  // Only vertices of the mouth move (template frame: the lips lie between y = -4.9 and -3.3, |x| < 3.5).
  std::size_t moved = 0;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (m.vertices[i] == before.vertices[i]) continue;
    ++moved;
    EXPECT_GT(before.vertices[i].y, -4.9f) << i;
    EXPECT_LT(before.vertices[i].y, -3.3f) << i;
    EXPECT_LT(std::abs(before.vertices[i].x), 3.5f) << i;
  }
  EXPECT_GT(moved, 0u);
  // The eyes (upper and lower lid of each) and the lip's outer feature points stay where they were.
  for (const std::uint32_t v : {159u, 145u, 386u, 374u, 33u, 133u, 0u, 17u})
    EXPECT_EQ(m.vertices[v], before.vertices[v]) << v;
  // Idempotent: a faired template has no fold left to fair.
  const Mesh once = m;
  const TemplateFairing again = fair_template_folds(m);
  EXPECT_EQ(again.fold_edges, 0u);
  EXPECT_EQ(m.vertices, once.vertices);
}

TEST(TemplateFairing, BadMeshesAreRefused) {
  Mesh m = grid(2);
  m.faces.push_back({0, 1, 99});
  EXPECT_THROW(fair_template_folds(m), InvalidInput);
  Mesh r = grid(2);
  r.faces.push_back({0, 0, 1});
  EXPECT_THROW(fair_template_folds(r), InvalidInput);
  Mesh n = grid(2);
  n.vertices[4].x = NAN;
  EXPECT_THROW(fair_template_folds(n), InvalidInput);
}

}  // namespace
}  // namespace skinbank
