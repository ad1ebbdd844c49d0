// Point-to-surface mapping: known tuples are recovered, the round trip is exact, the heuristics pick
// an inside triangle (method.md "point-to-surface mapping" and "choosing the triangle").
#include "compute/point_to_surface.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

#include "compute/embree_scene.h"
#include "compute/vertex_normals.h"
#include "core/errors.h"

namespace skinbank {
namespace {

// A wavy height field z = 0.1 sin(2x) cos(3y) over [-1, 1]^2, n x n quads split in two.
NormalMesh wavy_grid(int n) {
  NormalMesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float x = -1.f + 2.f * i / n, y = -1.f + 2.f * j / n;
      m.vertices.push_back({x, y, 0.1f * std::sin(2 * x) * std::cos(3 * y)});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, c});
    }
  m.normals = area_weighted_normals(m.vertices, m.faces);
  return m;
}

TEST(PointToSurface, RecoversKnownTuplesExactly) {
  const NormalMesh m = wavy_grid(12);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0.05, 0.9), off(-0.03, 0.03);
  std::uniform_int_distribution<std::uint32_t> tri(0, std::uint32_t(m.faces.size() - 1));
  for (int k = 0; k < 2000; ++k) {
    const std::uint32_t t = tri(rng);
    double u = uni(rng), v = uni(rng);
    if (u + v > 0.95) {
      u *= 0.5;
      v *= 0.5;
    }
    const double d = off(rng);
    const Vec3d p = evaluate_tuple(m, t, u, v, d);
    SkinTupleD got;
    ASSERT_TRUE(compute_tuple(m, t, p, {}, got));
    EXPECT_NEAR(got.u, u, 1e-9);
    EXPECT_NEAR(got.v, v, 1e-9);
    EXPECT_NEAR(got.d, d, 1e-9);
    EXPECT_LT(got.error, 1e-12);
  }
}

TEST(PointToSurface, ParallelPlaneAloneIsNotExactWithUnequalNormals) {
  // One triangle whose vertex normals lean differently: the papers' construction leaves an error that
  // Newton removes (the reason for method.md's decision).
  NormalMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.normals = {normalized(Vec3f{0.3f, 0, 1}), normalized(Vec3f{0, 0.4f, 1}),
               normalized(Vec3f{-0.2f, -0.1f, 1})};
  m.faces = {{0, 1, 2}};
  const Vec3d p = evaluate_tuple(m, 0, 0.3, 0.4, 0.2);
  SkinTupleD papers, refined;
  ASSERT_TRUE(parallel_plane_tuple(m, 0, p, papers));
  ASSERT_TRUE(compute_tuple(m, 0, p, {}, refined));
  EXPECT_GT(papers.error, 1e-4);
  EXPECT_LT(refined.error, 1e-12);
  EXPECT_NEAR(refined.u, 0.3, 1e-10);
  EXPECT_NEAR(refined.v, 0.4, 1e-10);
  EXPECT_NEAR(refined.d, 0.2, 1e-10);
}

TEST(PointToSurface, ParallelPlaneIsExactWithEqualNormals) {
  NormalMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const Vec3f n = normalized(Vec3f{0.2f, 0.1f, 1});
  m.normals = {n, n, n};
  m.faces = {{0, 1, 2}};
  const Vec3d p = evaluate_tuple(m, 0, 0.25, 0.5, -0.1);
  SkinTupleD papers;
  ASSERT_TRUE(parallel_plane_tuple(m, 0, p, papers));
  EXPECT_NEAR(papers.u, 0.25, 1e-7);
  EXPECT_NEAR(papers.v, 0.5, 1e-7);
  EXPECT_NEAR(papers.d, -0.1, 1e-7);
}

TEST(PointMapper, MapsPointsAboveTheSurfaceAndRoundTripsThem) {
  const NormalMesh m = wavy_grid(16);
  const PointMapper mapper(m);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(0.0, 1.0), off(-0.01, 0.01);
  std::uniform_int_distribution<std::uint32_t> tri(0, std::uint32_t(m.faces.size() - 1));
  std::vector<std::uint32_t> scratch;
  int same_triangle = 0;
  const int n = 3000;
  for (int k = 0; k < n; ++k) {
    const std::uint32_t t = tri(rng);
    double u = uni(rng), v = uni(rng);
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Vec3d p = evaluate_tuple(m, t, u, v, off(rng));
    SkinTupleD got;
    ASSERT_TRUE(mapper.map(Vec3f(p), got, scratch)) << "point " << k << " unmapped";
    // The incumbent reconstructs the (float) point to float precision.
    const Vec3d back = evaluate_tuple(m, got.triangle, got.u, got.v, got.d);
    EXPECT_LT(norm(back - Vec3d(Vec3f(p))), 1e-6 * mapper.diagonal());
    // Heuristic 2: barycentrics within [alpha, beta]. (Heuristic 1 keeps an inside incumbent inside, but
    // by the papers' order an outside incumbent is only replaced when |d| does not grow, so a point next
    // to an edge may keep a slightly-outside tuple on the neighbour; it still reconstructs exactly.)
    const MappingOptions defaults;
    EXPECT_GE(got.u, defaults.alpha);
    EXPECT_GE(got.v, defaults.alpha);
    EXPECT_LE(got.u + got.v, defaults.beta);
    same_triangle += got.triangle == t;
  }
  // Points near shared edges may legitimately land on the neighbour; most keep their triangle.
  EXPECT_GT(same_triangle, n * 9 / 10);
}

TEST(PointMapper, PreTestNeverRejectsAStartThatIsKept) {
  // Strongly curved (normals tilt up to ~50 degrees across a triangle) so that the parallel-plane
  // start differs much from the flat barycentrics; points at heights up to a few triangle sizes.
  NormalMesh m = wavy_grid(12);
  for (Vec3f& v : m.vertices) v.z *= 8;
  m.normals = area_weighted_normals(m.vertices, m.faces);
  const MappingOptions o;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> xy(-1.2f, 1.2f), z(-0.8f, 1.6f);
  std::vector<detail::StartBound> bounds;
  for (std::uint32_t t = 0; t < m.faces.size(); ++t)
    bounds.push_back(detail::start_bound(m, t, o.alpha, o.beta));
  int kept = 0, rejected = 0;
  for (int k = 0; k < 4000; ++k) {
    const Vec3f p{xy(rng), xy(rng), z(rng)};
    for (std::uint32_t t = 0; t < m.faces.size(); ++t) {
      SkinTupleD start;
      const bool is_kept = parallel_plane_tuple(m, t, Vec3d(p), start) &&
                           detail::start_is_kept(start.u, start.v, o.alpha, o.beta);
      const bool may = detail::start_may_be_kept(m, t, bounds[t], p, o.alpha, o.beta);
      if (is_kept) {
        ++kept;
        ASSERT_TRUE(may) << "point " << k << " triangle " << t << ": start (" << start.u << ", " << start.v
                         << ") is kept but the pre-test rejected it";
      }
      rejected += !may;
    }
  }
  EXPECT_GT(kept, 1000);
  // It must also do its job: most far triangles are rejected without the construction.
  EXPECT_GT(rejected, 4000 * int(m.faces.size()) / 2);
}

TEST(PointMapper, TheReachGridNeverRulesOutAPointAQueryCouldReach) {
  // A curved, tilted domain and points all around it, from on it to far off: a point the grid rules
  // out must lie outside every triangle's box grown by the reach (so no candidate or closest point
  // could be found), checked against every triangle.
  NormalMesh m = wavy_grid(10);
  for (Vec3f& v : m.vertices) v = {v.x + 0.3f * v.z, 0.8f * v.y + 0.4f * v.x, 4 * v.z + 0.2f * v.y};
  m.normals = area_weighted_normals(m.vertices, m.faces);
  const float near = 0.07f, within = 0.35f;
  const detail::ReachGrid grid(m, near, within);
  std::vector<Box3f> boxes;
  for (const Tri& t : m.faces) {
    Box3f b;
    for (std::uint32_t v : t) b.add(m.vertices[v]);
    boxes.push_back(b);
  }
  auto inside_grown = [&](const Vec3f& p, float r) {
    for (const Box3f& b : boxes)
      if (p.x >= b.lo.x - r && p.x <= b.hi.x + r && p.y >= b.lo.y - r && p.y <= b.hi.y + r &&
          p.z >= b.lo.z - r && p.z <= b.hi.z + r)
        return true;
    return false;
  };
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> any(-2.5f, 2.5f), close(-0.02f, 0.02f);
  std::uniform_int_distribution<std::size_t> vertex(0, m.vertices.size() - 1);
  int ruled_out_near = 0, ruled_out_within = 0;
  for (int k = 0; k < 20000; ++k) {
    // Half anywhere around the domain, half near its surface (where the boxes' edges are).
    const Vec3f p = k % 2 ? Vec3f{any(rng), any(rng), any(rng)}
                          : m.vertices[vertex(rng)] + Vec3f{close(rng), close(rng), close(rng)} * 6.f;
    const std::uint8_t r = grid.reach(p);
    if (!(r & detail::ReachGrid::kNear)) {
      ++ruled_out_near;
      ASSERT_FALSE(inside_grown(p, near)) << "point " << k << " is within reach of a triangle's box";
    }
    if (!(r & detail::ReachGrid::kWithin)) {
      ++ruled_out_within;
      ASSERT_FALSE(inside_grown(p, within)) << "point " << k << " is within the coverage radius";
    }
  }
  // And it does its job: most of the far points are ruled out without a query.
  EXPECT_GT(ruled_out_near, 8000);
  EXPECT_GT(ruled_out_within, 5000);
}

TEST(PointMapper, LeavesFarPointsUnmappedAndCoverageExcludesTheBorder) {
  const NormalMesh m = wavy_grid(8);
  const PointMapper mapper(m);
  std::vector<std::uint32_t> scratch;
  SkinTupleD got;
  EXPECT_FALSE(mapper.map({0, 0, 1.0f}, got, scratch));  // far above: |d| over the threshold
  EXPECT_FALSE(mapper.map({1.5f, 0, 0}, got, scratch));  // beyond the border
  EXPECT_TRUE(mapper.map({0.1f, 0.2f, 0.01f}, got, scratch));
  EXPECT_TRUE(mapper.covered({0.1f, 0.2f, 0.01f}));
  EXPECT_FALSE(mapper.covered({1.02f, 0.f, 0.f}));  // closest point on the boundary
  EXPECT_TRUE(mapper.covered({0.1f, 0.2f, 0.2f}));  // too far to map, but facing the interior
}

TEST(PointMapper, ACoverageHintNeverChangesTheAnswerNorTheTriangleFound) {
  // Points along a random walk (neighbours in order, as a scan's vertices come) and scattered ones,
  // over and beyond a wavy grid: with the previous query's triangle, a random triangle, an index
  // out of range or no hint, every coverage answer and closest triangle is the unhinted one.
  const NormalMesh m = wavy_grid(24);
  const PointMapper mapper(m);
  std::mt19937 rng(31);
  std::uniform_real_distribution<float> box(-1.5f, 1.5f), height(-0.3f, 0.3f), step(-0.02f, 0.02f);
  std::uniform_int_distribution<std::uint32_t> any_triangle(0, std::uint32_t(m.faces.size() - 1));
  std::vector<Vec3f> points;
  Vec3f walk{0, 0, 0.05f};
  for (int i = 0; i < 6000; ++i) {
    walk = {std::clamp(walk.x + step(rng), -1.5f, 1.5f), std::clamp(walk.y + step(rng), -1.5f, 1.5f),
            std::clamp(walk.z + step(rng), -0.3f, 0.3f)};
    points.push_back(walk);
  }
  for (int i = 0; i < 6000; ++i) points.push_back({box(rng), box(rng), height(rng)});
  std::uint32_t previous = PointMapper::kNoHint;
  std::size_t covered = 0, not_covered = 0, pruned = 0;
  for (const Vec3f& p : points) {
    std::uint32_t full = PointMapper::kNoHint;
    const bool expected = mapper.covered(p, &full);
    EXPECT_EQ(mapper.covered(p), expected);
    std::uint32_t random_hint = any_triangle(rng), out_of_range = std::uint32_t(m.faces.size());
    const std::uint32_t before = previous;
    EXPECT_EQ(mapper.covered(p, &previous), expected) << p.x << " " << p.y << " " << p.z;
    EXPECT_EQ(mapper.covered(p, &random_hint), expected) << p.x << " " << p.y << " " << p.z;
    EXPECT_EQ(mapper.covered(p, &out_of_range), expected);
    if (full != PointMapper::kNoHint) {  // a closest point was found: the same triangle with any hint
      EXPECT_EQ(previous, full);
      EXPECT_EQ(random_hint, full);
      EXPECT_EQ(out_of_range, full);
      pruned += before != PointMapper::kNoHint;
    }
    (expected ? covered : not_covered) += 1;
  }
  // Both answers occur, and most queries ran with a hint that bounds them.
  EXPECT_GT(covered, 3000u);
  EXPECT_GT(not_covered, 1000u);
  EXPECT_GT(pruned, 5000u);
}

TEST(PointMapper, AMapperBuiltAgainFromItsTakenDomainMapsEveryPointTheSame) {
  // `add` frees the mapper while the faces stream and builds it again from the domain for detail
  // correction, which relies on getting the stored tuples back.
  const NormalMesh m = wavy_grid(16);
  std::optional<PointMapper> mapper(std::in_place, m);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> xy(-1.2f, 1.2f), z(-0.05f, 0.05f);
  std::vector<Vec3f> points(2000);
  for (Vec3f& p : points) p = {xy(rng), xy(rng), z(rng)};
  std::vector<std::uint32_t> scratch;
  std::vector<SkinTupleD> first(points.size());
  std::vector<char> mapped(points.size()), covered(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    mapped[i] = mapper->map(points[i], first[i], scratch);
    covered[i] = mapper->covered(points[i]);
  }
  ASSERT_GT(std::count(mapped.begin(), mapped.end(), 1), 600);
  ASSERT_GT(std::count(mapped.begin(), mapped.end(), 0), 100);  // beyond the border or too far

  NormalMesh domain = std::move(*mapper).take_domain();
  mapper.reset();
  EXPECT_TRUE(domain.vertices == m.vertices);
  EXPECT_TRUE(domain.normals == m.normals);
  EXPECT_TRUE(domain.faces == m.faces);
  mapper.emplace(std::move(domain));
  for (std::size_t i = 0; i < points.size(); ++i) {
    SkinTupleD again;
    ASSERT_EQ(mapper->map(points[i], again, scratch), bool(mapped[i])) << "point " << i;
    EXPECT_EQ(mapper->covered(points[i]), bool(covered[i])) << "point " << i;
    if (!mapped[i]) continue;
    EXPECT_EQ(again.triangle, first[i].triangle);
    EXPECT_EQ(again.u, first[i].u);
    EXPECT_EQ(again.v, first[i].v);
    EXPECT_EQ(again.d, first[i].d);
  }
}

TEST(TriangleScene, ABorrowedSceneAnswersAsACopyingOneAndNeedsRoomForThePadding) {
  const NormalMesh m = wavy_grid(10);
  std::vector<Vec3f> vertices = m.vertices;
  vertices.shrink_to_fit();
  if (vertices.capacity() == vertices.size()) {
    EXPECT_THROW(TriangleScene(TriangleScene::Borrow{}, vertices, m.faces), InvalidInput);
  }
  vertices.reserve(vertices.size() + 1);
  const TriangleScene borrowed(TriangleScene::Borrow{}, vertices, m.faces);
  const TriangleScene copied(m.vertices, m.faces);
  EXPECT_EQ(borrowed.triangle_count(), m.faces.size());
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> xy(-1.5f, 1.5f), z(-0.5f, 0.5f);
  for (int k = 0; k < 500; ++k) {
    const Vec3f p{xy(rng), xy(rng), z(rng)};
    const ClosestPoint a = borrowed.closest_point(p, 10.f), b = copied.closest_point(p, 10.f);
    ASSERT_TRUE(a.found && b.found);
    EXPECT_EQ(a.triangle, b.triangle);
    EXPECT_EQ(a.distance, b.distance);
    const RayHit ra = borrowed.cast(p, {0, 0, -1}, 0, 10), rb = copied.cast(p, {0, 0, -1}, 0, 10);
    EXPECT_EQ(ra.hit, rb.hit);
    if (ra.hit) {
      EXPECT_EQ(ra.triangle, rb.triangle);
    }
  }
  // Faces out of range are refused as by the copying constructor.
  std::vector<Tri> bad = m.faces;
  bad.back()[2] = std::uint32_t(vertices.size());
  EXPECT_THROW(TriangleScene(TriangleScene::Borrow{}, vertices, bad), InvalidInput);
}

}  // namespace
}  // namespace skinbank
