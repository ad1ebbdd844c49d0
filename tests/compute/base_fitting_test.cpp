// Base fitting on low-quality scans: a real facefuns face degraded by the benchmark
// degrader (benchmarks/scan_degradation.h) with one defect at a time, fitted with the clean face's
// landmarks, so any difference between the two bases is what the refinement let through.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "benchmarks/scan_degradation.h"
#include "compute/auto_landmarks.h"
#include "compute/base_fitting.h"
#include "compute/domain.h"
#include "compute/embree_scene.h"
#include "compute/self_intersection.h"
#include "compute/template_fairing.h"
#include "compute/vertex_normals.h"
#include "stream/landmarks.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

class BaseFitting : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmpl_ = new Mesh(stream::read_mesh(testing::data_path("canonical_face_model.obj")));
    fair_template_folds(*tmpl_);  // as `skinbank add` prepares the template
    std::vector<std::uint32_t> features;
    for (const stream::NamedVertex& v :
         stream::read_template_landmarks(testing::data_path("canonical_face_landmarks.csv")))
      features.push_back(v.vertex);
    hierarchy_ = new SubdivisionHierarchy(*tmpl_, 1, 0);
    clean_ = new Mesh(stream::read_mesh(testing::data_path("facefuns/f36.ply")));
    clean_scene_ = new TriangleScene(clean_->vertices, clean_->faces);
    matches_ = new FeatureMatch{
        features, estimate_landmarks(*tmpl_, features, clean_->vertices, *clean_scene_).points, {}};
  }
  static void TearDownTestSuite() {
    delete matches_;
    delete clean_scene_;
    delete clean_;
    delete hierarchy_;
    delete tmpl_;
  }
  static BaseFit fit(const TriangleScene& scan, double footprint) {
    FitOptions o;
    o.footprint = footprint;
    return fit_base_model(*tmpl_, *matches_, *hierarchy_, scan, o);
  }
  //! One defect only: no decimation, no holes, no ripples, no outliers unless set afterwards.
  static bench::DegradeOptions nothing() {
    bench::DegradeOptions o;
    o.target_triangles = 0;
    o.holes = 0;
    o.ripple_amplitude = 0;
    o.outliers = 0;
    return o;
  }
  //! |(b - a) . n_a| at every base vertex, sorted.
  static std::vector<double> normal_differences(const BaseFit& a, const BaseFit& b) {
    const std::vector<Vec3f> n = area_weighted_normals(a.base, hierarchy_->base_faces());
    std::vector<double> d(a.base.size());
    for (std::size_t i = 0; i < d.size(); ++i)
      d[i] = std::abs(dot(Vec3d(b.base[i]) - Vec3d(a.base[i]), Vec3d(n[i])));
    std::sort(d.begin(), d.end());
    return d;
  }
  static double percentile(const std::vector<double>& sorted, double q) {
    return sorted[std::min(sorted.size() - 1, std::size_t(q * double(sorted.size())))];
  }
  static Mesh* tmpl_;
  static SubdivisionHierarchy* hierarchy_;
  static Mesh* clean_;
  static TriangleScene* clean_scene_;
  static FeatureMatch* matches_;
};
Mesh* BaseFitting::tmpl_ = nullptr;
SubdivisionHierarchy* BaseFitting::hierarchy_ = nullptr;
Mesh* BaseFitting::clean_ = nullptr;
TriangleScene* BaseFitting::clean_scene_ = nullptr;
FeatureMatch* BaseFitting::matches_ = nullptr;

TEST_F(BaseFitting, ScanLineRipplesDoNotReachTheBase) {
  bench::DegradeOptions o = nothing();
  o.ripple_amplitude = 0.0008;  // degrade_scan's default: 0.24 mm, period 3 mm on f36
  const bench::DegradedScan rippled = bench::degrade_scan(*clean_, o);
  const TriangleScene scene(rippled.mesh.vertices, rippled.mesh.faces);
  const double amplitude = rippled.report.ripple_amplitude;

  const std::vector<double> d = normal_differences(fit(*clean_scene_, 2), fit(scene, 2));
  EXPECT_LE(percentile(d, 0.95), 0.4 * amplitude) << "ripples in the base, p95 (mm)";  // measured 0.32
  EXPECT_LE(percentile(d, 0.99), 0.7 * amplitude) << "ripples in the base, p99 (mm)";  // measured 0.57
  // The papers' single ray lets them through (measured p95 0.69): the measure above can tell.
  const std::vector<double> single = normal_differences(fit(*clean_scene_, 0), fit(scene, 0));
  EXPECT_GE(percentile(single, 0.95), 0.6 * amplitude);
}

TEST_F(BaseFitting, OutlierSpikesDoNotMoveTheBase) {
  bench::DegradeOptions o = nothing();
  o.outliers = 12;  // 9 mm spikes on f36
  const bench::DegradedScan spiky = bench::degrade_scan(*clean_, o);
  const TriangleScene scene(spiky.mesh.vertices, spiky.mesh.faces);
  const double height = spiky.report.outlier_distance;

  const BaseFit clean = fit(*clean_scene_, 2), spikes = fit(scene, 2);
  const std::vector<double> d = normal_differences(clean, spikes);
  EXPECT_LE(d.back(), 0.01 * height) << "largest base move (mm)";  // measured 0.0019 of the height
  EXPECT_EQ(clean.projected, spikes.projected);
  // With the single ray, a vertex whose ray meets a spike is rejected and left at its RBF position,
  // over a millimetre off (measured 1.1 mm).
  const std::vector<double> single = normal_differences(fit(*clean_scene_, 0), fit(scene, 0));
  EXPECT_GE(single.back(), 0.05 * height);
}

TEST_F(BaseFitting, CleanScanFitStaysOnTheScan) {
  // Distances of the base vertices moved onto the clean scan to that scan: the footprint smooths only
  // what is finer than the base (measured RMS 0.046 mm, p95 0.088 mm, max 0.44 mm; the single ray
  // puts them on the scan, at float precision).
  const BaseFit c = fit(*clean_scene_, 2);
  std::vector<double> d;
  for (std::size_t i = 0; i < c.base.size(); ++i)
    if (c.on_scan[i]) d.push_back(clean_scene_->closest_point(c.base[i], INFINITY).distance);
  std::sort(d.begin(), d.end());
  double sum = 0;
  for (double x : d) sum += x * x;
  const double face_size = 302.8;                                    // f36's bounding-box diagonal, mm
  EXPECT_LE(std::sqrt(sum / double(d.size())), 0.0003 * face_size);  // 0.09 mm
  EXPECT_LE(percentile(d, 0.95), 0.0005 * face_size);                // 0.15 mm
  EXPECT_LE(d.back(), 0.004 * face_size);                            // 1.2 mm
  // No fewer vertices reach the scan than with the single ray (measured 1759 against 1757).
  EXPECT_GE(c.projected, fit(*clean_scene_, 0).projected);
}

TEST_F(BaseFitting, HolesKeepTheRbfPosition) {
  bench::DegradeOptions o = nothing();
  o.holes = 4;
  o.hole_region = {0.25, 0.3, 0.5, 0.75, 0.75, 1};  // on the face, inside the template's coverage
  const bench::DegradedScan holed = bench::degrade_scan(*clean_, o);
  ASSERT_EQ(holed.report.holes.size(), 4u);
  const TriangleScene scene(holed.mesh.vertices, holed.mesh.faces);
  const BaseFit f = fit(scene, 2);
  const std::vector<Vec3f> rbf = hierarchy_->to_base(f.deformed_template);
  // Every base vertex over the inner half of a hole keeps its RBF position: nothing is projected into
  // a hole, whatever the footprint's rim reaches.
  std::size_t inside = 0;
  for (const bench::HoleReport& h : holed.report.holes)
    for (std::size_t i = 0; i < f.base.size(); ++i) {
      const ClosestPoint c = clean_scene_->closest_point(f.base[i], INFINITY);
      if (norm(c.point - h.centre) > 0.5 * h.radius) continue;
      ++inside;
      EXPECT_FALSE(f.on_scan[i]) << "vertex " << i;
      EXPECT_EQ(f.base[i], rbf[i]) << "vertex " << i;
    }
  EXPECT_GE(inside, 8u);
}

//! Base faces whose normal turned by 90 degrees or more from the RBF-deformed template's.
std::size_t folded_faces(const BaseFit& f, const SubdivisionHierarchy& h) {
  const std::vector<Vec3f> rbf = h.to_base(f.deformed_template);
  std::size_t n = 0;
  for (const Tri& t : h.base_faces()) {
    const Vec3d a0(rbf[t[0]]), a1(f.base[t[0]]);
    const Vec3d n0 = cross(Vec3d(rbf[t[1]]) - a0, Vec3d(rbf[t[2]]) - a0);
    const Vec3d n1 = cross(Vec3d(f.base[t[1]]) - a1, Vec3d(f.base[t[2]]) - a1);
    n += dot(n0, n1) <= 0;
  }
  return n;
}

TEST(BaseFoldGuard, NoBaseFaceFoldsAndTwoSubjectsBasesStayComparable) {
  // igea and f26 with automatic landmarks, as `skinbank add` fits them. Without the fold guard the
  // inner lips fold (25 and 51 of 3,592 faces turned over against the RBF template) and an edge of
  // f26's base, in the template frame, is 16.0 times as long as igea's (a skin transfer stretches the
  // scan by that ratio: 8.4 times on the 4M-triangle input). With it: no fold, at most 6.36 times.
  const Mesh tmpl = stream::read_mesh(testing::data_path("canonical_face_model.obj"));
  std::vector<std::uint32_t> features;
  for (const stream::NamedVertex& v :
       stream::read_template_landmarks(testing::data_path("canonical_face_landmarks.csv")))
    features.push_back(v.vertex);
  const SubdivisionHierarchy h(tmpl, 1, 0);
  std::vector<BaseFit> fits;
  for (const char* name : {"igea.ply", "facefuns/f26.ply"}) {
    const Mesh scan = stream::read_mesh(testing::data_path(name));
    const TriangleScene scene(scan.vertices, scan.faces);
    const FeatureMatch m{features, estimate_landmarks(tmpl, features, scan.vertices, scene).points, {}};
    fits.push_back(fit_base_model(tmpl, m, h, scene));
    EXPECT_EQ(folded_faces(fits.back(), h), 0u) << name;
    EXPECT_GT(fits.back().unfolded, 0u) << name;  // the guard had work to do
    FitOptions unguarded;
    unguarded.fold_guard = false;
    EXPECT_GE(folded_faces(fit_base_model(tmpl, m, h, scene, unguarded), h), 10u) << name;
  }
  double worst = 0;
  const double scale = fits[1].to_scan.scale / fits[0].to_scan.scale;
  for (const Tri& t : h.base_faces())
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      worst = std::max(worst, norm(Vec3d(fits[1].base[a]) - Vec3d(fits[1].base[b])) /
                                  (scale * norm(Vec3d(fits[0].base[a]) - Vec3d(fits[0].base[b]))));
    }
  EXPECT_LT(worst, 8.0);  // measured 6.36
}

//! The template as `skinbank add` prepares it (its folds faired), and its feature vertices.
std::pair<Mesh, std::vector<std::uint32_t>> faired_template() {
  Mesh tmpl = stream::read_mesh(testing::data_path("canonical_face_model.obj"));
  fair_template_folds(tmpl);
  std::vector<std::uint32_t> features;
  for (const stream::NamedVertex& v :
       stream::read_template_landmarks(testing::data_path("canonical_face_landmarks.csv")))
    features.push_back(v.vertex);
  return {std::move(tmpl), std::move(features)};
}

TEST(FairedTemplateFit, RealScansBasesNeitherFoldNorIntersectThemselves) {
  // igea and f26 with automatic landmarks, on the template as `skinbank add` prepares it (its curled
  // inner lips faired). Their bases have no self-intersecting triangle pairs, no face folded against the
  // RBF template even without the fold guard, and no face squashed to under half its RBF shape across
  // (measured: at least 0.71).
  const auto [tmpl, features] = faired_template();
  const SubdivisionHierarchy h(tmpl, 1, 0);
  for (const char* name : {"igea.ply", "facefuns/f26.ply"}) {
    const Mesh scan = stream::read_mesh(testing::data_path(name));
    const TriangleScene scene(scan.vertices, scan.faces);
    const FeatureMatch m{features, estimate_landmarks(tmpl, features, scan.vertices, scene).points, {}};
    const BaseFit fit = fit_base_model(tmpl, m, h, scene);
    EXPECT_EQ(find_self_intersections(fit.base, h.base_faces()).pairs, 0u) << name;
    EXPECT_EQ(folded_faces(fit, h), 0u) << name;
    EXPECT_EQ(fit.kept, 0u) << name;  // every vertex on the scan: none held back in the mouth
    FitOptions unguarded;
    unguarded.fold_guard = false;
    const BaseFit raw = fit_base_model(tmpl, m, h, scene, unguarded);
    EXPECT_EQ(folded_faces(raw, h), 0u) << name;
    // Squash: the smaller singular value of each face's map from its RBF shape to its fitted shape.
    const std::vector<Vec3f> rbf = h.to_base(fit.deformed_template);
    double least = INFINITY;
    for (const Tri& t : h.base_faces()) {
      const Vec3d a0(rbf[t[0]]), e1 = Vec3d(rbf[t[1]]) - a0, e2 = Vec3d(rbf[t[2]]) - a0;
      const Vec3d b0(fit.base[t[0]]), f1 = Vec3d(fit.base[t[1]]) - b0, f2 = Vec3d(fit.base[t[2]]) - b0;
      // Gram matrices G = E^T E (RBF) and H = F^T F (fitted): the squared singular values are the
      // eigenvalues of G^-1 H.
      const double g11 = dot(e1, e1), g12 = dot(e1, e2), g22 = dot(e2, e2);
      const double h11 = dot(f1, f1), h12 = dot(f1, f2), h22 = dot(f2, f2);
      const double det = g11 * g22 - g12 * g12;
      if (!(det > 0)) continue;
      const double m11 = (g22 * h11 - g12 * h12) / det, m12 = (g22 * h12 - g12 * h22) / det;
      const double m21 = (g11 * h12 - g12 * h11) / det, m22 = (g11 * h22 - g12 * h12) / det;
      const double tr = m11 + m22, dm = m11 * m22 - m12 * m21;
      const double low = 0.5 * tr - std::sqrt(std::max(0.0, 0.25 * tr * tr - dm));
      least = std::min(least, std::sqrt(std::max(0.0, low)));
    }
    EXPECT_GT(least, 0.5) << name;
  }
}

TEST(FeatureSpacing, AClosedMouthKeepsTheTemplatesInnerLipsApart) {
  // An image detector reads a closed mouth's inner lips (the template's vertices 13 and 14, apart in
  // the template) on one line, or even crossed. The RBF's targets keep half their aligned template
  // distance along the template's direction, so the faces between them do not collapse (with the bound
  // off they do) and the fitted base does not intersect itself.
  const auto [tmpl, features] = faired_template();
  const auto upper = std::find(features.begin(), features.end(), 13u) - features.begin();
  const auto lower = std::find(features.begin(), features.end(), 14u) - features.begin();
  ASSERT_LT(std::size_t(upper), features.size());
  ASSERT_LT(std::size_t(lower), features.size());
  const SubdivisionHierarchy h(tmpl, 1, 0);
  const Mesh scan = stream::read_mesh(testing::data_path("facefuns/f36.ply"));
  const TriangleScene scene(scan.vertices, scan.faces);
  FeatureMatch m{features, estimate_landmarks(tmpl, features, scan.vertices, scene).points, {}};
  const Vec3f mid = 0.5f * (m.scan_points[upper] + m.scan_points[lower]);
  const Vec3f crossed = 0.05f * (m.scan_points[upper] - m.scan_points[lower]);
  for (const Vec3f offset : {Vec3f{}, -1.0f * crossed}) {  // closed; then the upper lip a little below
    m.scan_points[upper] = mid + offset;
    m.scan_points[lower] = mid - offset;
    const BaseFit fit = fit_base_model(tmpl, m, h, scene);
    EXPECT_EQ(fit.spread_features, 2u);
    const Vec3d d = fit.to_scan.apply(Vec3d(tmpl.vertices[13])) - fit.to_scan.apply(Vec3d(tmpl.vertices[14]));
    const double along =
        dot(Vec3d(fit.deformed_template[13]) - Vec3d(fit.deformed_template[14]), d) / norm(d);
    EXPECT_NEAR(along / norm(d), 0.5, 0.01);  // the RBF interpolates its targets
    EXPECT_EQ(find_self_intersections(fit.base, h.base_faces()).pairs, 0u);

    FitOptions unbounded;
    unbounded.min_feature_spacing = 0;
    const BaseFit collapsed = fit_base_model(tmpl, m, h, scene, unbounded);
    EXPECT_EQ(collapsed.spread_features, 0u);
    const double collapsed_along =
        dot(Vec3d(collapsed.deformed_template[13]) - Vec3d(collapsed.deformed_template[14]), d) / norm(d);
    EXPECT_LT(collapsed_along / norm(d), 0.01);
  }
}

}  // namespace
}  // namespace skinbank
