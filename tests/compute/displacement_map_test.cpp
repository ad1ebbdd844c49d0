#include "compute/displacement_map.h"

#include <gtest/gtest.h>

#include <cmath>

#include "compute/loop_subdivision.h"

namespace skinbank {
namespace {

// The unit square in texture space as two triangles (0,0) (1,0) (1,1) (0,1).
const std::vector<Tri> kSquare = {{0, 1, 2}, {0, 2, 3}};
const std::vector<TexCoord> kSquareUv = {TexCoord{0, 0}, TexCoord{1, 0}, TexCoord{1, 1}, TexCoord{0, 1}};

TEST(DisplacementMap, TextureCoordinatesFollowTheLoopNumberingLinearly) {
  const std::vector<TexCoord> uv = subdivide_texcoords(kSquare, kSquareUv, 2);
  const std::vector<LoopStep> steps = make_loop_steps(kSquare, 4, 2);
  ASSERT_EQ(uv.size(), steps.back().new_vertex_count());
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(uv[k], kSquareUv[k]);
  // Every level-2 face is a quarter of its parent in texture space: area 1/2 / 16 each, positive.
  for (const Tri& t : steps.back().faces) {
    const float area = 0.5f * ((uv[t[1]][0] - uv[t[0]][0]) * (uv[t[2]][1] - uv[t[0]][1]) -
                               (uv[t[2]][0] - uv[t[0]][0]) * (uv[t[1]][1] - uv[t[0]][1]));
    EXPECT_NEAR(area, 0.5f / 16.f, 1e-7f);
  }
  // The point of edge (0, 2), the square's diagonal, is its midpoint.
  const Tri& mid = steps[0].faces[3];  // middle child of face 0: points of (0,1), (1,2), (2,0)
  EXPECT_EQ(uv[mid[2]], (TexCoord{0.5f, 0.5f}));
  EXPECT_EQ(uv[mid[0]], (TexCoord{0.5f, 0.f}));
  const std::vector<Tri> bad = {{0, 1, 7}};
  EXPECT_THROW(subdivide_texcoords(bad, kSquareUv, 1), InvalidInput);
}

TEST(DisplacementMap, ALinearFieldIsBakedAndSampledExactly) {
  // d = 1 + 2u - 3v on a fine grid of triangles covering the square.
  const int n = 20;
  std::vector<TexCoord> uv;
  std::vector<float> d;
  std::vector<Tri> faces;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      uv.push_back({float(i) / n, float(j) / n});
      d.push_back(1.f + 2.f * uv.back()[0] - 3.f * uv.back()[1]);
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = std::uint32_t(i + (n + 1) * j), b = a + 1, c = a + n + 2, e = a + n + 1;
      faces.push_back({a, b, c});
      faces.push_back({a, c, e});
    }
  DisplacementBaker baker(64);
  baker.add(std::span(faces).first(faces.size() / 2), uv, d);  // in two chunks
  baker.add(std::span(faces).subspan(faces.size() / 2), uv, d);
  const DisplacementMap m = std::move(baker).finish();
  EXPECT_EQ(m.covered, 64u * 64u);
  for (std::uint32_t j = 0; j < 64; ++j)
    for (std::uint32_t i = 0; i < 64; ++i) {
      const float u = (i + 0.5f) / 64, v = 1 - (j + 0.5f) / 64;
      ASSERT_NEAR(m.d[i + 64 * j], 1 + 2 * u - 3 * v, 1e-5f) << i << "," << j;  // row 0 is v = 1
    }
  for (float u : {0.1f, 0.37f, 0.5f, 0.9f})
    for (float v : {0.2f, 0.55f, 0.81f}) EXPECT_NEAR(m.sample(u, v), 1 + 2 * u - 3 * v, 1e-5f);
  // 16 bits: within half a step, and 0 is representable.
  const QuantizedMap q = quantize(m);
  const DisplacementMap back = dequantize(q);
  EXPECT_NEAR(q.min, 1 + 2 * (0.5f / 64) - 3 * (1 - 0.5f / 64), 1e-5f);
  EXPECT_LE(q.offset, 0.0);
  for (std::size_t k = 0; k < m.d.size(); ++k) ASSERT_NEAR(back.d[k], m.d[k], 0.5 * q.scale + 1e-6);
}

TEST(DisplacementMap, OverlapsKeepTheOutermostSurfaceAndPaddingFillsAround) {
  // Two triangles over the same lower-left corner, d 1 and 2; nothing elsewhere.
  const std::vector<TexCoord> uv = {TexCoord{0, 0},    TexCoord{0.5f, 0}, TexCoord{0, 0.5f},   TexCoord{0, 0},
                                    TexCoord{0.5f, 0}, TexCoord{0, 0.5f}, TexCoord{0.9f, 0.9f}};
  const std::vector<float> d = {1, 1, 1, 2, 2, 2, std::nanf("")};
  DisplacementBaker baker(32);
  baker.add(std::vector<Tri>{{0, 1, 2}, {3, 4, 5}, {0, 1, 6}}, uv, d);  // the last has an unmapped corner
  const DisplacementMap m = std::move(baker).finish(2);
  EXPECT_GT(m.covered, 0u);
  EXPECT_GT(m.padded, 0u);
  std::uint64_t two = 0, empty = 0;
  for (float v : m.d) {
    if (std::isnan(v)) {
      ++empty;
      continue;
    }
    EXPECT_FLOAT_EQ(v, 2.f);
    ++two;
  }
  EXPECT_EQ(two, m.covered + m.padded);
  EXPECT_GT(empty, 0u);
  EXPECT_TRUE(std::isnan(m.sample(0.9f, 0.9f)));
  EXPECT_FLOAT_EQ(m.sample(0.1f, 0.1f), 2.f);
  EXPECT_THROW(DisplacementBaker(0), InvalidInput);
  DisplacementBaker bad(8);
  EXPECT_THROW(bad.add(std::vector<Tri>{{0, 1, 9}}, uv, d), InvalidInput);
  EXPECT_THROW(quantize(std::move(bad).finish()), InvalidInput);  // no value at all
}

TEST(DisplacementMap, TangentSpaceNormalsFollowTheTextureDirections) {
  // The unit square in the plane z = 0, normals +z, texture coordinates (x, y); then mirrored in u.
  NormalMesh domain;
  domain.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  domain.normals.assign(4, Vec3f{0, 0, 1});
  domain.faces = kSquare;
  const std::vector<SkinTuple> tuples = {
      {0, 0.2f, 0.3f, 0.f}, {1, 0.4f, 0.1f, 0.f}, {0, 0.5f, 0.1f, 0.f}, {SkinTuple::kUnmapped, 0, 0, 0}};
  const std::vector<Vec3f> scan = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}};
  const auto n = tangent_space_normals(domain, kSquareUv, tuples, scan);
  EXPECT_EQ(n[0], (std::array<float, 3>{0, 0, 1}));
  EXPECT_EQ(n[1], (std::array<float, 3>{1, 0, 0}));
  EXPECT_EQ(n[2], (std::array<float, 3>{0, 1, 0}));
  EXPECT_EQ(n[3], (std::array<float, 3>{0, 0, 1}));  // unmapped
  std::vector<TexCoord> mirrored = kSquareUv;
  for (TexCoord& t : mirrored) t[0] = 1 - t[0];
  const auto m = tangent_space_normals(domain, mirrored, tuples, scan);
  EXPECT_NEAR(m[1][0], -1.f, 1e-6f);  // +x points to increasing u, now -x in space
  EXPECT_NEAR(m[2][1], 1.f, 1e-6f);   // +y still to increasing v

  // Baked: a tilted scan normal everywhere comes back in every covered and padded texel.
  const std::vector<std::array<float, 3>> tilt(4, {0.6f, 0.f, 0.8f});
  DisplacementBaker baker(16, true);
  baker.add(kSquare, kSquareUv, std::vector<float>{0, 1, 2, 1}, tilt);
  const DisplacementMap map = std::move(baker).finish();
  ASSERT_EQ(map.normals.size(), 256u);
  for (const auto& t : map.normals) {
    EXPECT_NEAR(t[0], 0.6f, 1e-6f);
    EXPECT_NEAR(t[2], 0.8f, 1e-6f);
  }
  DisplacementBaker needs(16, true);
  EXPECT_THROW(needs.add(kSquare, kSquareUv, std::vector<float>{0, 1, 2, 1}), InvalidInput);
}

}  // namespace
}  // namespace skinbank
