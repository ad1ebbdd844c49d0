#include "benchmarks/scan_degradation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace skinbank::bench {
namespace {

// A curved open sheet, k x k quads split in two, about 1 wide: one boundary loop.
Mesh dome(int k) {
  Mesh m;
  for (int j = 0; j <= k; ++j)
    for (int i = 0; i <= k; ++i) {
      const double x = double(i) / k - 0.5, y = double(j) / k - 0.5;
      m.vertices.push_back({float(x), float(y), float(0.4 * std::cos(2 * x) * std::cos(2 * y))});
    }
  auto id = [&](int i, int j) { return std::uint32_t(j * (k + 1) + i); };
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < k; ++i) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

void expect_valid(const Mesh& m) {
  std::vector<char> used(m.vertices.size(), 0);
  for (const Tri& t : m.faces)
    for (std::uint32_t v : t) {
      ASSERT_LT(v, m.vertices.size());
      used[v] = 1;
    }
  EXPECT_EQ(std::count(used.begin(), used.end(), 0), 0) << "unreferenced vertices";
}

TEST(DegradeScan, DecimatesCutsSeparateHolesAndIsDeterministic) {
  const Mesh clean = dome(100);  // 20,000 triangles
  ASSERT_EQ(count_boundary_loops(clean), 1u);
  DegradeOptions o;
  o.target_triangles = 8000;
  o.holes = 3;
  const DegradedScan a = degrade_scan(clean, o);
  expect_valid(a.mesh);
  EXPECT_NEAR(double(a.report.decimated_triangles), 8000.0, 800.0);
  ASSERT_EQ(a.report.holes.size(), 3u);
  std::size_t removed = 0;
  for (const HoleReport& h : a.report.holes) {
    EXPECT_GT(h.faces_removed, 0u);
    EXPECT_GT(h.area, 0.0);
    // The removed area is about a disc of the radius (the dome is gently curved, the edge ragged).
    EXPECT_GT(h.area, 0.5 * std::numbers::pi * h.radius * h.radius);
    EXPECT_LT(h.area, 3.0 * std::numbers::pi * h.radius * h.radius);
    removed += h.faces_removed;
  }
  EXPECT_EQ(a.mesh.faces.size(), a.report.decimated_triangles - removed);
  EXPECT_EQ(count_boundary_loops(a.mesh), 1u + 3u);
  EXPECT_EQ(a.report.outlier_vertices.size(), std::size_t(o.outliers));

  const DegradedScan again = degrade_scan(clean, o);
  EXPECT_EQ(again.mesh.vertices, a.mesh.vertices);
  EXPECT_EQ(again.mesh.faces, a.mesh.faces);
  o.seed += 1;
  EXPECT_NE(degrade_scan(clean, o).mesh.vertices, a.mesh.vertices);
}

TEST(DegradeScan, RipplesAreASineOfHeightAlongZ) {
  const Mesh clean = dome(40);
  DegradeOptions o;
  o.target_triangles = 0;
  o.holes = 0;
  o.outliers = 0;
  o.ripple_amplitude = 0.01;
  o.ripple_period = 0.05;
  const DegradedScan r = degrade_scan(clean, o);
  ASSERT_EQ(r.mesh.vertices.size(), clean.vertices.size());
  const double size = r.report.face_size;
  EXPECT_DOUBLE_EQ(r.report.ripple_amplitude, 0.01 * size);
  double largest = 0;
  for (std::size_t v = 0; v < clean.vertices.size(); ++v) {
    const Vec3f p = clean.vertices[v], q = r.mesh.vertices[v];
    EXPECT_EQ(q.x, p.x);
    EXPECT_EQ(q.y, p.y);
    const double expected = 0.01 * size * std::sin(2 * std::numbers::pi * p.y / (0.05 * size));
    EXPECT_NEAR(q.z - p.z, expected, 1e-6);
    largest = std::max(largest, std::abs(double(q.z - p.z)));
  }
  EXPECT_GT(largest, 0.005 * size);
}

TEST(DegradeScan, OutliersMoveDistinctVerticesByTheDistance) {
  const Mesh clean = dome(40);
  DegradeOptions o;
  o.target_triangles = 0;
  o.holes = 0;
  o.ripple_amplitude = 0;
  o.outliers = 20;
  o.outlier_distance = 0.1;
  const DegradedScan r = degrade_scan(clean, o);
  ASSERT_EQ(r.report.outlier_vertices.size(), 20u);
  std::vector<std::uint32_t> sorted = r.report.outlier_vertices;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end());
  std::size_t moved = 0;
  for (std::size_t v = 0; v < clean.vertices.size(); ++v) {
    const double d = norm(Vec3d(r.mesh.vertices[v]) - Vec3d(clean.vertices[v]));
    if (std::binary_search(sorted.begin(), sorted.end(), std::uint32_t(v))) {
      EXPECT_NEAR(d, r.report.outlier_distance, 1e-5);
      ++moved;
    } else {
      EXPECT_EQ(d, 0.0);
    }
  }
  EXPECT_EQ(moved, 20u);
}

TEST(DegradeScan, HoleCentresStayInTheChosenRegion) {
  const Mesh clean = dome(100);  // x, y in [-0.5, 0.5]
  DegradeOptions o;
  o.target_triangles = 0;
  o.holes = 3;
  o.hole_radii = {0.02};
  o.hole_region = {0.6, 0.6, 0, 0.9, 0.9, 1};  // x, y in [0.1, 0.4]
  const DegradedScan r = degrade_scan(clean, o);
  ASSERT_EQ(r.report.holes.size(), 3u);
  for (const HoleReport& h : r.report.holes) {
    EXPECT_GE(h.centre.x, 0.1f - 1e-6f);
    EXPECT_LE(h.centre.x, 0.4f + 1e-6f);
    EXPECT_GE(h.centre.y, 0.1f - 1e-6f);
    EXPECT_LE(h.centre.y, 0.4f + 1e-6f);
  }
  o.hole_region = {0.5, 0, 0, 0.5, 1, 1};  // empty on x
  EXPECT_THROW(degrade_scan(clean, o), InvalidInput);
}

TEST(DegradeScan, RejectsInvalidInput) {
  DegradeOptions o;
  EXPECT_THROW(degrade_scan(Mesh{}, o), InvalidInput);
  Mesh bad = dome(2);
  bad.faces[0][1] = 99;
  EXPECT_THROW(degrade_scan(bad, o), InvalidInput);
  o.hole_radii.clear();
  EXPECT_THROW(degrade_scan(dome(2), o), InvalidInput);
  o = {};
  o.ripple_period = 0;
  EXPECT_THROW(degrade_scan(dome(2), o), InvalidInput);
}

TEST(BoundaryLoops, CountsComponentsOfBoundaryEdges) {
  Mesh two{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 0, 0}, {6, 0, 0}, {5, 1, 0}}, {{0, 1, 2}, {3, 4, 5}}};
  EXPECT_EQ(count_boundary_loops(two), 2u);
  const Mesh closed{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}},
                    {{0, 1, 2}, {0, 3, 1}, {1, 3, 2}, {2, 3, 0}}};
  EXPECT_EQ(count_boundary_loops(closed), 0u);
}

}  // namespace
}  // namespace skinbank::bench
