#include "compute/similarity.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/errors.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

// A uniformly random rotation from a normalized Gaussian quaternion.
std::array<double, 9> random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  double w = g(rng), x = g(rng), y = g(rng), z = g(rng);
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  w /= n, x /= n, y /= n, z /= n;
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

double det(const std::array<double, 9>& r) {
  return r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
         r[2] * (r[3] * r[7] - r[4] * r[6]);
}

double max_abs_diff(const std::array<double, 9>& a, const std::array<double, 9>& b) {
  double m = 0;
  for (int i = 0; i < 9; ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

std::vector<Vec3d> random_points(std::mt19937_64& rng, int n, double extent) {
  std::uniform_real_distribution<double> u(-extent, extent);
  std::vector<Vec3d> p(n);
  for (Vec3d& v : p) v = {u(rng), u(rng), u(rng)};
  return p;
}

// The 40 feature points of the template (canonical_face_model.obj + canonical_face_landmarks.csv).
std::vector<Vec3d> template_landmarks() {
  std::vector<Vec3d> vertices;
  {
    std::ifstream in(testing::data_path("canonical_face_model.obj"));
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("v ", 0) == 0) {
        std::istringstream s(line.substr(2));
        Vec3d p;
        s >> p.x >> p.y >> p.z;
        vertices.push_back(p);
      }
  }
  std::vector<Vec3d> out;
  std::ifstream in(testing::data_path("canonical_face_landmarks.csv"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("name,", 0) == 0) continue;
    out.push_back(vertices.at(std::stoul(line.substr(line.find(',') + 1))));
  }
  return out;
}

TEST(Similarity, RecoversKnownTransformOverSixDecadesOfScale) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> log_scale(-3, 3), shift(-500, 500);
  for (int trial = 0; trial < 60; ++trial) {
    SimilarityTransform truth;
    truth.scale = std::pow(10.0, log_scale(rng));
    truth.rotation = random_rotation(rng);
    truth.translation = {shift(rng), shift(rng), shift(rng)};
    const std::vector<Vec3d> from = random_points(rng, 3 + trial % 20, 10.0);
    std::vector<Vec3d> to;
    for (const Vec3d& p : from) to.push_back(truth.apply(p));
    const SimilarityTransform fit = fit_similarity(from, to);
    EXPECT_NEAR(fit.scale / truth.scale, 1.0, 1e-9) << trial;
    EXPECT_LT(max_abs_diff(fit.rotation, truth.rotation), 1e-9) << trial;
    const double t_scale = norm(truth.translation) + truth.scale * 10.0;
    EXPECT_LT(norm(fit.translation - truth.translation) / t_scale, 1e-9) << trial;
  }
}

TEST(Similarity, RecoversTransformOfTemplateLandmarks) {
  const std::vector<Vec3d> from = template_landmarks();
  ASSERT_EQ(from.size(), 40u);
  std::mt19937_64 rng(3);
  SimilarityTransform truth;
  truth.scale = 9.7;  // template cm -> scan mm, roughly
  truth.rotation = random_rotation(rng);
  truth.translation = {120, -40, 800};
  std::vector<Vec3d> to;
  for (const Vec3d& p : from) to.push_back(truth.apply(p));
  const SimilarityTransform fit = fit_similarity(from, to);
  EXPECT_NEAR(fit.scale, truth.scale, 1e-9 * truth.scale);
  EXPECT_LT(max_abs_diff(fit.rotation, truth.rotation), 1e-9);
  for (std::size_t i = 0; i < from.size(); ++i) EXPECT_LT(norm(fit.apply(from[i]) - to[i]), 1e-9 * 1000);
}

TEST(Similarity, RobustToNoise) {
  std::mt19937_64 rng(11);
  SimilarityTransform truth;
  truth.scale = 2.5;
  truth.rotation = random_rotation(rng);
  truth.translation = {1, 2, 3};
  const std::vector<Vec3d> from = random_points(rng, 400, 1.0);
  std::normal_distribution<double> noise(0.0, 0.01);  // 0.5% of the target extent
  std::vector<Vec3d> to;
  for (const Vec3d& p : from) to.push_back(truth.apply(p) + Vec3d{noise(rng), noise(rng), noise(rng)});
  const SimilarityTransform fit = fit_similarity(from, to);
  // Errors shrink like noise / sqrt(n): ~5e-4 here; allow a few times that.
  EXPECT_NEAR(fit.scale, truth.scale, 3e-3);
  EXPECT_LT(max_abs_diff(fit.rotation, truth.rotation), 3e-3);
  EXPECT_LT(norm(fit.translation - truth.translation), 3e-3);
  // And it is the least-squares optimum: the truth does not fit the noisy data better.
  double rss_fit = 0, rss_truth = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    rss_fit += squared_norm(fit.apply(from[i]) - to[i]);
    rss_truth += squared_norm(truth.apply(from[i]) - to[i]);
  }
  EXPECT_LE(rss_fit, rss_truth);
}

TEST(Similarity, ReflectedDataGivesProperRotation) {
  // Mirror images cannot be reached by a rotation; the det correction still returns one (det +1).
  // For planar points the mirror equals a half-turn about an in-plane axis, so the fit is exact.
  std::mt19937_64 rng(5);
  std::vector<Vec3d> planar = random_points(rng, 10, 1.0);
  for (Vec3d& p : planar) p.z = 0;
  std::vector<Vec3d> mirrored;
  for (const Vec3d& p : planar) mirrored.push_back({-p.x, p.y, p.z});
  const SimilarityTransform fit = fit_similarity(planar, mirrored);
  EXPECT_NEAR(det(fit.rotation), 1.0, 1e-12);
  EXPECT_NEAR(fit.scale, 1.0, 1e-12);
  for (std::size_t i = 0; i < planar.size(); ++i) EXPECT_LT(norm(fit.apply(planar[i]) - mirrored[i]), 1e-12);

  const std::vector<Vec3d> solid = random_points(rng, 10, 1.0);
  std::vector<Vec3d> solid_mirrored;
  for (const Vec3d& p : solid) solid_mirrored.push_back({-p.x, p.y, p.z});
  const SimilarityTransform f2 = fit_similarity(solid, solid_mirrored);
  EXPECT_NEAR(det(f2.rotation), 1.0, 1e-12);
  EXPECT_GT(f2.scale, 0.0);
}

TEST(Similarity, InverseComposeAndApply) {
  std::mt19937_64 rng(9);
  SimilarityTransform a, b;
  a.scale = 3.0, a.rotation = random_rotation(rng), a.translation = {1, -2, 5};
  b.scale = 0.25, b.rotation = random_rotation(rng), b.translation = {-7, 0.5, 2};
  const SimilarityTransform ab = a.compose(b), ia = a.inverse();
  for (const Vec3d& x : random_points(rng, 20, 4.0)) {
    EXPECT_LT(norm(ab.apply(x) - a.apply(b.apply(x))), 1e-12);
    EXPECT_LT(norm(ia.apply(a.apply(x)) - x), 1e-12);
    EXPECT_LT(norm(a.apply_linear(x) - (a.apply(x) - a.translation)), 1e-12);
  }
  const SimilarityTransform id = a.compose(ia);
  EXPECT_NEAR(id.scale, 1.0, 1e-15);
  EXPECT_LT(max_abs_diff(id.rotation, {1, 0, 0, 0, 1, 0, 0, 0, 1}), 1e-15);
  EXPECT_LT(norm(id.translation), 1e-14);
  const Vec3f xf{1.5f, -2.f, 0.25f};
  const Vec3d xd(xf);
  EXPECT_EQ(a.apply(xf), Vec3f(a.apply(xd)));
}

TEST(Similarity, DegenerateInputIsASolverError) {
  std::vector<Vec3d> collinear, coincident;
  for (int i = 0; i < 6; ++i) {
    collinear.push_back({1.0 + i, 2.0 + 2 * i, -1.0 + 0.5 * i});
    coincident.push_back({4, 5, 6});
  }
  std::vector<Vec3d> good = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {0, 1, 1}};
  EXPECT_THROW(fit_similarity(collinear, collinear), SolverError);
  EXPECT_THROW(fit_similarity(coincident, good), SolverError);
  EXPECT_THROW(fit_similarity(good, coincident), SolverError);
  EXPECT_THROW(fit_similarity(good, collinear), SolverError);
  EXPECT_NO_THROW(fit_similarity(good, good));
}

TEST(Similarity, InvalidInputIsRejected) {
  const std::vector<Vec3d> four = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::vector<Vec3d> three(four.begin(), four.begin() + 3), two(four.begin(), four.begin() + 2);
  EXPECT_THROW(fit_similarity(four, three), InvalidInput);
  EXPECT_THROW(fit_similarity(two, two), InvalidInput);
  std::vector<Vec3d> nan = four;
  nan[2].y = std::nan("");
  EXPECT_THROW(fit_similarity(four, nan), InvalidInput);
  try {
    fit_similarity(four, three);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("4 source points but 3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace skinbank
