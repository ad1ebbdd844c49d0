#include "compute/rbf_deformation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "compute/similarity.h"
#include "core/errors.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

struct Template {
  std::vector<Vec3d> vertices;
  std::vector<std::uint32_t> landmarks;  // the 40 feature vertices
};

// Minimal reader for the template's vertices and landmark indices; stands in for stream/ so that
// these tests depend on compute only.
Template read_template() {
  Template t;
  std::ifstream obj(testing::data_path("canonical_face_model.obj"));
  std::string line;
  while (std::getline(obj, line))
    if (line.rfind("v ", 0) == 0) {
      std::istringstream s(line.substr(2));
      Vec3d p;
      s >> p.x >> p.y >> p.z;
      t.vertices.push_back(p);
    }
  std::ifstream csv(testing::data_path("canonical_face_landmarks.csv"));
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("name,", 0) == 0) continue;
    t.landmarks.push_back(static_cast<std::uint32_t>(std::stoul(line.substr(line.find(',') + 1))));
  }
  return t;
}

std::vector<Vec3d> random_points(std::mt19937_64& rng, int n, Vec3d lo, Vec3d hi) {
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3d> p(n);
  for (Vec3d& v : p)
    v = {lo.x + u(rng) * (hi.x - lo.x), lo.y + u(rng) * (hi.y - lo.y), lo.z + u(rng) * (hi.z - lo.z)};
  return p;
}

SimilarityTransform some_similarity(double scale) {
  SimilarityTransform s;
  s.scale = scale;
  const double c = std::cos(0.7), si = std::sin(0.7);  // rotation about (0, 0.6, 0.8) by 0.7 rad
  const double x = 0, y = 0.6, z = 0.8, t = 1 - c;
  s.rotation = {t * x * x + c,      t * x * y - si * z, t * x * z + si * y, t * x * y + si * z, t * y * y + c,
                t * y * z - si * x, t * x * z - si * y, t * y * z + si * x, t * z * z + c};
  s.translation = {250, -80, 1000};
  return s;
}

double max_norm(const std::vector<Vec3d>& v) {
  double m = 0;
  for (const Vec3d& p : v) m = std::max(m, norm(p));
  return m;
}

TEST(RbfDeformation, InterpolatesExactlyAtCenters) {
  std::mt19937_64 rng(1);
  const std::vector<Vec3d> centers = random_points(rng, 60, {-1, -1, -1}, {1, 1, 1});
  const std::vector<Vec3d> targets = random_points(rng, 60, {-5, -5, -5}, {5, 5, 5});
  for (RbfKernel k : {RbfKernel::Multiquadric, RbfKernel::Thin_plate}) {
    const RbfInterpolator rbf(centers, targets, {.kernel = k});
    EXPECT_EQ(rbf.center_count(), 60u);
    for (std::size_t i = 0; i < centers.size(); ++i)
      EXPECT_LT(norm(rbf.evaluate(centers[i]) - targets[i]), 1e-9 * max_norm(targets)) << i;
  }
}

TEST(RbfDeformation, ReproducesASimilarityEverywhere) {
  std::mt19937_64 rng(2);
  const SimilarityTransform s = some_similarity(37.0);
  const std::vector<Vec3d> centers = random_points(rng, 40, {-3, -4, -2}, {3, 4, 2});
  std::vector<Vec3d> targets;
  for (const Vec3d& c : centers) targets.push_back(s.apply(c));
  // Inside and well outside the centers' box: the affine term carries the whole map.
  const std::vector<Vec3d> probes = random_points(rng, 2000, {-10, -10, -10}, {10, 10, 10});
  for (RbfOptions o : {RbfOptions{}, RbfOptions{.kernel = RbfKernel::Thin_plate},
                       RbfOptions{.stiffness_scale = 3.0, .regularization = 1e-2}}) {
    const RbfInterpolator rbf(centers, targets, o);
    double worst = 0;
    for (const Vec3d& p : probes)
      worst = std::max(worst, norm(rbf.evaluate(p) - s.apply(p)) / norm(s.apply(p)));
    EXPECT_LT(worst, 1e-9);
  }
}

TEST(RbfDeformation, EvaluationBetweenCentersIsBoundedByTheData) {
  // Random displacements of size <= 1 on a jittered 5x5x5 lattice: in between, the interpolated
  // displacement stays of the same size (no wild overshoot), and for a smooth field it is close.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3d> centers, rough, smooth;
  auto field = [](const Vec3d& p) {
    return Vec3d{std::sin(p.x), std::cos(0.8 * p.y), std::sin(0.5 * (p.x + p.z))};
  };
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j)
      for (int k = 0; k < 5; ++k) {
        const Vec3d c{i + 0.2 * u(rng), j + 0.2 * u(rng), k + 0.2 * u(rng)};
        centers.push_back(c);
        rough.push_back(c + Vec3d{u(rng), u(rng), u(rng)} / std::sqrt(3.0));
        smooth.push_back(c + field(c));
      }
  const RbfInterpolator r(centers, rough), s(centers, smooth);
  const std::vector<Vec3d> probes = random_points(rng, 3000, {0.5, 0.5, 0.5}, {3.5, 3.5, 3.5});
  double rough_max = 0, smooth_err = 0;
  for (const Vec3d& p : probes) {
    rough_max = std::max(rough_max, norm(r.evaluate(p) - p));
    smooth_err = std::max(smooth_err, norm(s.evaluate(p) - p - field(p)));
  }
  EXPECT_LT(rough_max, 1.5);   // data displacements are <= 1 (measured 0.87)
  EXPECT_LT(smooth_err, 0.1);  // field amplitude ~1.7 (measured 0.05; an affine fit alone misses by ~0.5)
}

TEST(RbfDeformation, TemplateLandmarksLandExactly) {
  const Template t = read_template();
  ASSERT_EQ(t.vertices.size(), 468u);
  ASSERT_EQ(t.landmarks.size(), 40u);
  // Template (cm) to a scan frame (mm): a similarity, plus a 4 mm forward push of the nose landmarks
  // (nose_tip 4, pronasale_low 1, subnasale 2; see canonical_face_landmarks.csv).
  const SimilarityTransform s = some_similarity(10.0);
  std::vector<Vec3d> centers, targets;
  for (std::uint32_t v : t.landmarks) {
    centers.push_back(t.vertices[v]);
    Vec3d y = s.apply(t.vertices[v]);
    if (v == 4 || v == 1 || v == 2) y += s.apply_linear(Vec3d{0, 0, 0.4});
    targets.push_back(y);
  }
  const RbfInterpolator rbf(centers, targets);

  std::vector<Vec3f> in, out(t.vertices.size());
  for (const Vec3d& v : t.vertices) in.push_back(Vec3f(v));
  rbf.evaluate(in, out);
  double worst_feature = 0, worst_elsewhere = 0;
  for (std::size_t i = 0; i < t.landmarks.size(); ++i) {
    worst_feature = std::max(worst_feature, norm(rbf.evaluate(centers[i]) - targets[i]));
    EXPECT_LT(norm(Vec3d(out[t.landmarks[i]]) - targets[i]), 1e-3);  // float output, coordinates ~1000 mm
  }
  EXPECT_LT(worst_feature, 1e-9 * 1000);
  for (std::size_t v = 0; v < t.vertices.size(); ++v) {
    EXPECT_EQ(out[v], Vec3f(rbf.evaluate(Vec3d(in[v])))) << v;  // parallel == serial, bitwise
    worst_elsewhere = std::max(worst_elsewhere, norm(Vec3d(out[v]) - s.apply(Vec3d(in[v]))));
  }
  // The 4 mm push moves the rest of the face smoothly, with little overshoot (measured 4.5 mm).
  EXPECT_GT(worst_elsewhere, 1.0);
  EXPECT_LT(worst_elsewhere, 6.0);
}

TEST(RbfDeformation, FarFromOriginStillExact) {
  // Millimetre coordinates a kilometre from the origin: the internal normalization keeps full accuracy.
  const Template t = read_template();
  std::vector<Vec3d> centers, targets;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-2, 2);
  for (std::uint32_t v : t.landmarks) {
    const Vec3d c = t.vertices[v] * 10.0 + Vec3d{1e6, -1e6, 5e5};
    centers.push_back(c);
    targets.push_back(c + Vec3d{u(rng), u(rng), u(rng)});
  }
  const RbfInterpolator rbf(centers, targets);
  for (std::size_t i = 0; i < centers.size(); ++i)
    EXPECT_LT(norm(rbf.evaluate(centers[i]) - targets[i]), 1e-6);
}

TEST(RbfDeformation, RegularizationTradesExactnessForSmoothness) {
  std::mt19937_64 rng(5);
  const std::vector<Vec3d> centers = random_points(rng, 50, {0, 0, 0}, {1, 1, 1});
  const std::vector<Vec3d> targets = random_points(rng, 50, {0, 0, 0}, {1, 1, 1});
  const RbfInterpolator exact(centers, targets), smooth(centers, targets, {.regularization = 0.1});
  double dev_exact = 0, dev_smooth = 0;
  for (std::size_t i = 0; i < centers.size(); ++i) {
    dev_exact = std::max(dev_exact, norm(exact.evaluate(centers[i]) - targets[i]));
    dev_smooth = std::max(dev_smooth, norm(smooth.evaluate(centers[i]) - targets[i]));
  }
  EXPECT_LT(dev_exact, 1e-9);
  EXPECT_GT(dev_smooth, 1e-3);
  EXPECT_LT(dev_smooth, 1.0);
}

TEST(RbfDeformation, RejectsInvalidInput) {
  const std::vector<Vec3d> c = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  std::vector<Vec3d> dup = c;
  dup[4] = dup[1];
  EXPECT_THROW(RbfInterpolator(dup, c), InvalidInput);
  try {
    RbfInterpolator bad(dup, c);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("centers 1 and 4 coincide"), std::string::npos) << e.what();
  }
  EXPECT_THROW(RbfInterpolator(c, std::span<const Vec3d>(c).first(4)), InvalidInput);
  EXPECT_THROW(RbfInterpolator(std::span<const Vec3d>(c).first(3), std::span<const Vec3d>(c).first(3)),
               InvalidInput);
  std::vector<Vec3d> nan = c;
  nan[0].x = std::nan("");
  EXPECT_THROW(RbfInterpolator(c, nan), InvalidInput);
  EXPECT_THROW(RbfInterpolator(c, c, {.stiffness_scale = -1}), InvalidInput);
  EXPECT_THROW(RbfInterpolator(c, c, {.regularization = -1}), InvalidInput);
  const RbfInterpolator ok(c, c);
  std::vector<Vec3f> pts(3), out(2);
  EXPECT_THROW(ok.evaluate(pts, out), InvalidInput);
}

TEST(RbfDeformation, CoplanarCentersAreSingular) {
  // All centers on one (tilted) plane leave the affine term undetermined along the normal.
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3d> flat, tilted;
  for (int i = 0; i < 12; ++i) {
    const double a = u(rng), b = u(rng);
    flat.push_back({a, b, 0});
    tilted.push_back(Vec3d{1, 0, 1} * a + Vec3d{0, 1, -2} * b + Vec3d{3, 3, 3});
  }
  EXPECT_THROW(RbfInterpolator(flat, flat), SolverError);
  EXPECT_THROW(RbfInterpolator(tilted, tilted), SolverError);
  EXPECT_THROW(RbfInterpolator(tilted, tilted, {.kernel = RbfKernel::Thin_plate}), SolverError);
}

}  // namespace
}  // namespace skinbank
