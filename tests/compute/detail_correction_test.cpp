#include "compute/detail_correction.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "compute/vertex_rank.h"
#include "core/errors.h"

namespace skinbank {
namespace {

std::vector<Vec3f> random_points(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<Vec3f> p(n);
  for (Vec3f& x : p) x = {u(rng), u(rng), u(rng)};
  return p;
}

// A wavy sheet z = 0.1 sin(3x) cos(2y) sampled on a grid: a scan-like surface patch.
std::vector<Vec3f> sheet(int n) {
  std::vector<Vec3f> p;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const float x = -1 + 2.f * i / (n - 1), y = -1 + 2.f * j / (n - 1);
      p.push_back({x, y, 0.1f * std::sin(3 * x) * std::cos(2 * y)});
    }
  return p;
}

Vec3f smooth_move(const Vec3f& p) {
  return p + Vec3f{0.05f * p.y * p.y, 0.02f + 0.03f * p.x, 0.1f * std::sin(p.x + p.y)};
}

TEST(NearestMapped, FindsExactlyTheKNearestWithinTheRadius) {
  const std::vector<Vec3f> queries = random_points(300, 1), data = random_points(5000, 2);
  const int k = 7;
  const float radius = 0.3f;
  NearestMapped search(queries, k, radius);
  for (std::uint32_t i = 0; i < data.size(); ++i)
    search.offer(i * 3 + 1, data[i]);  // ids need not be indices
  for (std::size_t q = 0; q < queries.size(); ++q) {
    std::vector<std::pair<float, std::uint32_t>> brute;
    for (std::uint32_t i = 0; i < data.size(); ++i) {
      const float d2 = squared_norm(data[i] - queries[q]);
      if (d2 < radius * radius) brute.emplace_back(d2, i * 3 + 1);
    }
    std::sort(brute.begin(), brute.end());
    if (brute.size() > std::size_t(k)) brute.resize(k);
    const std::vector<std::uint32_t> got = search.neighbours(q);
    ASSERT_EQ(got.size(), brute.size()) << "query " << q;
    for (std::size_t j = 0; j < got.size(); ++j)
      EXPECT_EQ(got[j], brute[j].second) << "query " << q << " rank " << j;
  }
}

TEST(NearestMapped, NothingBeyondTheRadiusAndNoQueriesIsFine) {
  const std::vector<Vec3f> q = {{0, 0, 0}};
  NearestMapped search(q, 4, 0.5f);
  search.offer(1, {0.6f, 0, 0});
  search.offer(2, {0.4f, 0, 0});
  EXPECT_EQ(search.neighbours(0), std::vector<std::uint32_t>{2});
  NearestMapped empty(std::span<const Vec3f>{}, 4, 1.f);
  empty.offer(0, {0, 0, 0});
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_THROW(NearestMapped(q, 0, 1.f), InvalidInput);
  EXPECT_THROW(NearestMapped(q, 4, -1.f), InvalidInput);
}

TEST(Displace, IdentityOfTheCentersLeavesPointsWhereTheyAre) {
  const std::vector<Vec3f> centers = sheet(6);
  const std::vector<Vec3f> points = {{0.1f, 0.2f, 0.3f}, {-0.5f, 0.4f, -0.2f}};
  for (CorrectionKernel kernel : {CorrectionKernel::Multiquadric, CorrectionKernel::Thin_plate}) {
    CorrectionOptions o;
    o.kernel = kernel;
    bool fallback = true;
    const std::vector<Vec3f> out = displace(centers, centers, points, o, &fallback);
    EXPECT_FALSE(fallback);
    for (std::size_t i = 0; i < points.size(); ++i) EXPECT_LT(norm(out[i] - points[i]), 1e-6f);
  }
}

TEST(Displace, FillsAHoleInASmoothlyDeformedSurface) {
  // Paper 000 Fig. 23: a hole in the middle of a patch; the network on the ring around it moves the
  // statically captured points onto the deformed surface.
  std::vector<Vec3f> ring, hole;
  for (const Vec3f& p : sheet(21)) (std::hypot(p.x, p.y) < 0.3f ? hole : ring).push_back(p);
  std::vector<Vec3f> ring_moved;
  for (const Vec3f& p : ring) ring_moved.push_back(smooth_move(p));
  for (CorrectionKernel kernel : {CorrectionKernel::Multiquadric, CorrectionKernel::Thin_plate}) {
    CorrectionOptions o;
    o.kernel = kernel;
    const std::vector<Vec3f> out = displace(ring, ring_moved, hole, o);
    float worst = 0, moved = 0;
    for (std::size_t i = 0; i < hole.size(); ++i) {
      worst = std::max(worst, norm(out[i] - smooth_move(hole[i])));
      moved = std::max(moved, norm(smooth_move(hole[i]) - hole[i]));
    }
    EXPECT_GT(moved, 0.03f);
    EXPECT_LT(worst, 0.02f * moved) << "kernel " << int(kernel);
  }
}

TEST(Displace, FewCentersOrDuplicatesFallBackToTheMeanMove) {
  const std::vector<Vec3f> from = {{0, 0, 0}, {1, 0, 0}, {0, 0, 0}}, to = {{0, 1, 0}, {1, 1, 0}, {0, 1, 0}};
  bool fallback = false;
  const std::vector<Vec3f> out = displace(from, to, std::vector<Vec3f>{{5, 5, 5}}, {}, &fallback);
  EXPECT_TRUE(fallback);
  EXPECT_LT(norm(out[0] - Vec3f{5, 6, 5}), 1e-6f);
  EXPECT_THROW(displace(from, std::vector<Vec3f>(2), {}, {}), InvalidInput);
}

TEST(CorrectUnmapped, HolesByTheirClustersOutsideByTheBaseChange) {
  // Two hole clusters on a sheet with different local moves, and outside points driven by a base that
  // is translated: the holes follow their own rings, the outside points the translation.
  std::vector<Vec3f> centers_from, centers_to;
  std::vector<std::uint32_t> rows0, rows1;
  for (const Vec3f& p : sheet(15)) {
    const bool left = p.x < 0;
    const Vec3f q = left ? p + Vec3f{0, 0, 0.1f} : p - Vec3f{0, 0, 0.1f};
    (left ? rows0 : rows1).push_back(std::uint32_t(centers_from.size()));
    centers_from.push_back(p);
    centers_to.push_back(q);
  }
  std::vector<std::uint32_t> cluster_centers = rows0;
  cluster_centers.insert(cluster_centers.end(), rows1.begin(), rows1.end());
  const std::vector<std::uint64_t> start = {0, rows0.size(), rows0.size() + rows1.size()};
  const std::vector<Vec3f> unmapped = {{-0.5f, 0, 0}, {0.5f, 0, 0}, {0, 0, 5}};
  const std::vector<std::uint32_t> cluster = {0, 1, CorrectionProblem::kOutside};
  const std::vector<Vec3f> base = sheet(5);
  std::vector<Vec3f> base_to;
  for (const Vec3f& p : base) base_to.push_back(p + Vec3f{0, 2, 0});
  CorrectionProblem pr;
  pr.unmapped = unmapped;
  pr.cluster = cluster;
  pr.cluster_start = start;
  pr.cluster_centers = cluster_centers;
  pr.center_from = centers_from;
  pr.center_to = centers_to;
  pr.base_from = base;
  pr.base_to = base_to;
  const CorrectionResult follow = correct_unmapped(pr, true, {});
  EXPECT_EQ(follow.clusters, 2u);
  EXPECT_EQ(follow.outside, 1u);
  EXPECT_NEAR(follow.positions[0].z, 0.1f, 1e-4f);
  EXPECT_NEAR(follow.positions[1].z, -0.1f, 1e-4f);
  EXPECT_LT(norm(follow.positions[2] - Vec3f{0, 2, 5}), 1e-3f);
  const CorrectionResult crop = correct_unmapped(pr, false, {});
  EXPECT_EQ(crop.positions[2], unmapped[2]);  // not moved: reconstitution drops it
  std::vector<std::uint32_t> bad = cluster;
  bad[0] = 7;
  pr.cluster = bad;
  EXPECT_THROW(correct_unmapped(pr, true, {}), InvalidInput);
}

// An outside-field problem: a seam ring (mapped vertices around a face) moved by smooth_move, and a
// base sheet inside it moved the same way; the outside points lie on a patch of the half sphere
// behind them, as densely as a scan's.
struct OutsideCase {
  std::vector<Vec3f> from, to, base_from, base_to, points;
  std::vector<std::uint32_t> seam;
  CorrectionProblem problem(bool moved) const {
    CorrectionProblem pr;
    pr.center_from = from;
    pr.center_to = moved ? std::span<const Vec3f>(to) : std::span<const Vec3f>(from);
    pr.outside_centers = seam;
    pr.base_from = base_from;
    pr.base_to = moved ? std::span<const Vec3f>(base_to) : std::span<const Vec3f>(base_from);
    return pr;
  }
};

OutsideCase outside_case(std::size_t points) {
  OutsideCase c;
  for (int i = 0; i < 200; ++i) {
    const float a = 6.2831853f * float(i) / 200;
    c.from.push_back({std::cos(a), std::sin(a), 0.f});
    c.to.push_back(smooth_move(c.from.back()));
    c.seam.push_back(std::uint32_t(i));
  }
  for (const Vec3f& p : sheet(12)) {
    c.base_from.push_back(p * 0.6f);
    c.base_to.push_back(smooth_move(p * 0.6f));
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (std::size_t i = 0; i < points; ++i) {
    const float a = 0.6f * u(rng), b = 0.3f + 0.3f * u(rng);  // a patch of the back, densely sampled
    c.points.push_back({std::cos(a) * std::cos(b), std::sin(a) * std::cos(b), -std::sin(b)});
  }
  return c;
}

TEST(OutsideField, LatticeMatchesTheExactFieldAndFollowsTheSeam) {
  const OutsideCase c = outside_case(20000);
  const OutsideField exact(c.problem(true), {}, false), lattice(c.problem(true), {}, true);
  double worst = 0, largest = 0;
  for (const Vec3f& p : c.points) {
    const Vec3f e = exact.move(p), l = lattice.move(p);
    worst = std::max(worst, double(norm(e - l)));
    largest = std::max(largest, double(norm(e - p)));
  }
  EXPECT_GT(largest, 0.05);          // the field does move the points
  EXPECT_LT(worst, 1e-3 * largest);  // and the lattice follows it closely
  EXPECT_GT(lattice.corners_evaluated(), 0u);
  EXPECT_LT(lattice.corners_evaluated(), c.points.size());  // fewer evaluations than points
  EXPECT_EQ(exact.corners_evaluated(), 0u);
  // At the seam the points go where the mapped vertices went.
  for (std::size_t i = 0; i < c.from.size(); i += 17)
    EXPECT_LT(norm(lattice.move(c.from[i]) - c.to[i]), 2e-3f);
}

TEST(OutsideField, NoChangeMovesNothingAndTheResultDoesNotDependOnTheOrder) {
  const OutsideCase c = outside_case(5000);
  const OutsideField still(c.problem(false), {}, true);
  for (const Vec3f& p : c.points) ASSERT_EQ(still.move(p), p);
  // The parallel move (corners filled by whichever thread comes first) equals a serial move in reverse.
  const OutsideField a(c.problem(true), {}, true), b(c.problem(true), {}, true);
  std::vector<Vec3f> parallel = c.points;
  a.move(parallel);
  for (std::size_t i = c.points.size(); i-- > 0;) ASSERT_EQ(b.move(c.points[i]), parallel[i]) << i;
}

TEST(OutsideField, RejectsCenterRowsOutOfRange) {
  OutsideCase c = outside_case(0);
  c.seam.push_back(std::uint32_t(c.from.size()));
  EXPECT_THROW(OutsideField(c.problem(true), {}, true), InvalidInput);
}

TEST(VertexRank, MatchesAPrefixCount) {
  for (std::uint64_t n : {1u, 63u, 64u, 65u, 511u, 512u, 513u, 5000u}) {
    VertexRank rank(n);
    std::mt19937 rng{unsigned(n)};
    std::vector<bool> keep(n, true);
    for (std::uint64_t i = 0; i < n; ++i)
      if (rng() % 3 == 0) {
        rank.drop(i);
        keep[i] = false;
      }
    rank.finalize();
    std::uint64_t count = 0;
    for (std::uint64_t i = 0; i < n; ++i) {
      ASSERT_EQ(rank.kept(i), keep[i]);
      ASSERT_EQ(rank.rank(i), count) << "n " << n << " i " << i;
      count += keep[i];
    }
    EXPECT_EQ(rank.kept_count(), count);
  }
}

}  // namespace
}  // namespace skinbank
