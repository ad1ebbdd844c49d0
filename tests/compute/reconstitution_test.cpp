// Reconstitution on the real template's hierarchy: the round trip is exact, exaggeration with ef = 0 or
// against a one-subject center gives the face back, and a skin follows its shape across frames.
#include "compute/reconstitution.h"

#include <gtest/gtest.h>

#include <random>

#include "compute/domain.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

struct Fixture {
  Mesh tmpl = stream::read_mesh(testing::data_path("canonical_face_model.obj"));
  SubdivisionHierarchy hierarchy{tmpl, 1, 2};
  std::vector<Vec3f> base = hierarchy.to_base(tmpl.vertices);
};

// Points with detail: random tuples evaluated on the domain.
std::vector<Vec3f> synthetic_scan(const NormalMesh& domain, int n, double max_offset) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(0, 1), off(-max_offset, max_offset);
  std::uniform_int_distribution<std::uint32_t> tri(0, std::uint32_t(domain.faces.size() - 1));
  std::vector<Vec3f> pts;
  for (int k = 0; k < n; ++k) {
    double u = uni(rng), v = uni(rng);
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    pts.push_back(Vec3f(evaluate_tuple(domain, tri(rng), u, v, off(rng))));
  }
  return pts;
}

std::vector<SkinTuple> capture(const PointMapper& mapper, const std::vector<Vec3f>& pts,
                               std::size_t* mapped) {
  std::vector<SkinTuple> skin(pts.size());
  std::vector<std::uint32_t> scratch;
  *mapped = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    SkinTupleD t;
    if (mapper.map(pts[i], t, scratch)) {
      skin[i] = {t.triangle, float(t.u), float(t.v), float(t.d)};
      ++*mapped;
    }
  }
  return skin;
}

TEST(Reconstitution, RoundTripOnTheTemplateIsExact) {
  Fixture f;
  ASSERT_EQ(f.hierarchy.base_faces().size(), 4 * f.tmpl.faces.size());
  ASSERT_EQ(f.hierarchy.domain_triangle_count(), 64 * f.tmpl.faces.size());
  const NormalMesh domain = f.hierarchy.domain(f.base);
  const PointMapper mapper(domain);
  const auto pts = synthetic_scan(domain, 20000, 0.004 * mapper.diagonal());
  std::size_t mapped = 0;
  const auto skin = capture(mapper, pts, &mapped);
  EXPECT_GT(mapped, pts.size() * 99 / 100);
  const Reconstitutor rec(f.hierarchy.domain(f.base), 1.0, {});
  std::vector<Vec3f> out(pts.size());
  rec.evaluate(skin, out);
  double worst = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (skin[i].mapped()) worst = std::max(worst, double(norm(out[i] - pts[i])));
  EXPECT_LT(worst, 1e-6 * mapper.diagonal());
}

TEST(Exaggeration, ZeroFactorReturnsTheBaseBitForBit) {
  Fixture f;
  FramedBase b{f.base, {}};
  b.to_scan.scale = 0.01;
  b.to_scan.translation = {1, 2, 3};
  for (Vec3f& p : b.base) p = b.to_scan.apply(p);
  const FramedBase other{std::vector<Vec3f>(b.base.size(), Vec3f{}), b.to_scan};
  const std::vector<FramedBase> both{b, other};
  const auto center = center_face(both);
  EXPECT_EQ(exaggerate(b, center, 0.0), b.base);
}

TEST(Exaggeration, OneSubjectBankGivesItsOwnFaceBackForAnyFactor) {
  Fixture f;
  FramedBase b{f.base, {}};
  b.to_scan.scale = 12.5;  // millimetres-like frame, rotated
  b.to_scan.rotation = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  b.to_scan.translation = {-4, 0, 7};
  for (Vec3f& p : b.base) p = b.to_scan.apply(p);
  const std::vector<FramedBase> one{b};
  const auto center = center_face(one);
  Box3f box;
  for (const Vec3f& p : b.base) box.add(p);
  for (double ef : {0.3, 0.75, 1.2, -0.5}) {
    const auto ex = exaggerate(b, center, ef);
    double worst = 0;
    for (std::size_t i = 0; i < ex.size(); ++i) worst = std::max(worst, double(norm(ex[i] - b.base[i])));
    EXPECT_LT(worst, 1e-6 * box.diagonal()) << "ef " << ef;
  }
}

TEST(Exaggeration, MovesAwayFromTheCenter) {
  Fixture f;
  FramedBase a{f.base, {}}, c{f.base, {}};
  for (Vec3f& p : c.base) p.z *= 0.9f;  // a flatter face: a's nose sticks out more than the mean
  const std::vector<FramedBase> both{a, c};
  const auto center = center_face(both);
  const auto ex = exaggerate(a, center, 1.0);
  const std::uint32_t nose_tip = 4;  // template vertex 4 (vertices keep their index at base level)
  EXPECT_NEAR(ex[nose_tip].z - a.base[nose_tip].z, a.base[nose_tip].z - float(center[nose_tip].z), 1e-4);
  EXPECT_GT(ex[nose_tip].z, a.base[nose_tip].z);
}

TEST(Transfer, SkinFollowsItsShapeIntoAnotherFrame) {
  Fixture f;
  // Subject R in frame A, subject S = the same normalized base in frame B: R's skin on S must give R's
  // scan carried by B * A^-1, offsets rescaled.
  SimilarityTransform ta, tb;
  ta.scale = 0.004;
  ta.translation = {0.01, -0.02, 0.0};
  tb.scale = 10.0;
  tb.rotation = {1, 0, 0, 0, 0, -1, 0, 1, 0};
  tb.translation = {5, 6, 7};
  std::vector<Vec3f> base_a, base_b;
  for (const Vec3f& p : f.base) {
    base_a.push_back(ta.apply(p));
    base_b.push_back(tb.apply(p));
  }
  const NormalMesh domain_a = f.hierarchy.domain(base_a);
  const PointMapper mapper(domain_a);
  const auto pts = synthetic_scan(domain_a, 5000, 0.003 * mapper.diagonal());
  std::size_t mapped = 0;
  const auto skin = capture(mapper, pts, &mapped);
  const Reconstitutor rec(f.hierarchy.domain(base_b), tb.scale / ta.scale, tb.compose(ta.inverse()));
  std::vector<Vec3f> out(pts.size());
  rec.evaluate(skin, out);
  const SimilarityTransform carry = tb.compose(ta.inverse());
  Box3f box;
  for (const Vec3f& p : base_b) box.add(p);
  double worst = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (skin[i].mapped()) worst = std::max(worst, double(norm(out[i] - carry.apply(pts[i]))));
  // Not bit-exact: the two domains are built from differently rounded floats.
  EXPECT_LT(worst, 1e-5 * box.diagonal());
}

}  // namespace
}  // namespace skinbank
