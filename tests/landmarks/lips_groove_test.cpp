// The mouth's corners read again where the groove between the lips ends, on a surface made for it:
// a plane facing +z, one eye-mouth distance to the unit, with a groove along y = 0 from x = `from` to
// x = `to` (a Gaussian trough 0.05 deep, as closed lips' groove is 0.03 to 0.08), and nothing else.
#include "compute/landmarks/detail/lips_groove.h"

#include <gtest/gtest.h>

#include <cmath>

namespace skinbank::landmarks::detail {
namespace {

struct Lips {
  float from = -0.35f, to = 0.35f;  //!< where the groove runs, x
  float depth = 0.05f, width = 0.015f;
  float deeper_from = 1, deeper = 0;  //!< from x = deeper_from on, the groove is `deeper` deep
  float noise = 0;                    //!< every point raised or lowered by up to half this, at random
  float height(float x, float y) const {
    const float d = x >= deeper_from ? deeper : depth;
    const float h = x >= from && x <= to ? -d * std::exp(-(y / width) * (y / width)) : 0.f;
    if (noise == 0) return h;
    const float r = std::sin(x * 1298.98f + y * 7823.3f) * 43758.55f;  // a hash of the place
    return h + noise * (r - std::floor(r) - 0.5f);
  }
  //! Rays straight down -z (as the face's front is +z) onto the surface; NaN beyond `reach`.
  HeightRays rays() const {
    return [this](std::span<const Vec3f> origins, const Vec3f& direction, float reach, std::span<float> t) {
      EXPECT_FLOAT_EQ(direction.z, -1.f);
      for (std::size_t k = 0; k < origins.size(); ++k) {
        const float d = origins[k].z - height(origins[k].x, origins[k].y);
        t[k] = d >= 0 && d <= reach ? d : NAN;
      }
    };
  }
};

const FaceFrame kFrame{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1.f};

struct Read {
  std::array<Vec3f, kPoints> points{};
  std::array<std::uint8_t, kPoints> hit{};
};

// The points the groove reading looks at: the eyes' outer corners, the mouth's corners at x = -c48 and
// x = c54, the inner corners `inset` inside them, the inner lips' middle (62 above, 66 below y = 0); and
// on the upper lip its middle (51) and a point 0.7 of the way to each corner (49, 53).
Read read_at(const Lips& lips, float c48, float c54, float inset = 0.03f) {
  Read r;
  r.hit.fill(1);
  const auto on = [&](float x, float y) { return Vec3f{x, y, lips.height(x, y)}; };
  r.points[36] = on(-0.5f, 1.f);
  r.points[45] = on(0.5f, 1.f);
  r.points[48] = on(-c48, 0.f);
  r.points[60] = on(-c48 + inset, 0.f);
  r.points[54] = on(c54, 0.f);
  r.points[64] = on(c54 - inset, 0.f);
  r.points[62] = on(0.f, 0.01f);
  r.points[66] = on(0.f, -0.01f);
  r.points[49] = on(-0.7f * c48, 0.03f);
  r.points[51] = on(0.f, 0.04f);
  r.points[53] = on(0.7f * c54, 0.03f);
  return r;
}

// Reads the corners read at -c48 and c54 again on `lips`, expecting a groove measured and no point
// moved.
LipsGroove expect_none_moved(const Lips& lips, float c48, float c54, float inset = 0.03f) {
  Read r = read_at(lips, c48, c54, inset);
  const Read before = r;
  const LipsGroove g = reread_mouth_corners(r.points, r.hit, kFrame, lips.rays());
  EXPECT_TRUE(g.measured) << c48 << " " << c54;
  EXPECT_FALSE(g.corners[0].moved || g.corners[1].moved) << c48 << " " << c54;
  for (int i = 0; i < kPoints; ++i)
    EXPECT_EQ(r.points[std::size_t(i)], before.points[std::size_t(i)]) << c48 << " " << c54 << " point " << i;
  return g;
}

TEST(LipsGroove, CornersReadShortOfTheGroovesEndsAreTakenToThem) {
  const Lips lips;
  Read r = read_at(lips, 0.25f, 0.25f);
  const LipsGroove g = reread_mouth_corners(r.points, r.hit, kFrame, lips.rays());
  ASSERT_TRUE(g.measured);
  for (const auto& c : g.corners) {
    EXPECT_TRUE(c.moved) << c.point;
    EXPECT_NEAR(c.end_offset, 0.10f, 0.015f) << c.point;
    EXPECT_GT(c.depth_beyond, 0.6f) << c.point;
    EXPECT_NEAR(c.distance, 0.10f, 0.015f) << c.point;
  }
  EXPECT_NEAR(r.points[48].x, -0.35f, 0.015f);
  EXPECT_NEAR(r.points[54].x, 0.35f, 0.015f);
  // Taken onto the surface at the groove's end, and the inner corners moved with them, on it too.
  for (const int i : {48, 54, 60, 64}) {
    EXPECT_NEAR(r.points[std::size_t(i)].y, 0.f, 0.015f) << i;
    EXPECT_NEAR(r.points[std::size_t(i)].z,
                lips.height(r.points[std::size_t(i)].x, r.points[std::size_t(i)].y), 1e-5f)
        << i;
  }
  EXPECT_NEAR(r.points[60].x, -0.32f, 0.015f);
  EXPECT_NEAR(r.points[64].x, 0.32f, 0.015f);
  // The lip's other points by their share of the corner's distance from the middle: 0.7 of 0.1; the
  // middle stays.
  EXPECT_NEAR(r.points[49].x, -0.7f * 0.25f - 0.07f, 0.012f);
  EXPECT_NEAR(r.points[53].x, 0.7f * 0.25f + 0.07f, 0.012f);
  EXPECT_NEAR(r.points[49].y, 0.03f, 1e-5f);
  EXPECT_NEAR(r.points[49].z, lips.height(r.points[49].x, r.points[49].y), 1e-5f);
  EXPECT_EQ(r.points[51], read_at(lips, 0.25f, 0.25f).points[51]);
}

TEST(LipsGroove, AMouthDrawnToOneSideHasOneCornerMovedInAndTheOtherOut) {
  // The groove runs from -0.25 to 0.45: read symmetric at +-0.35, the subject's right corner (48) lies
  // beyond the groove's end, the left one (54) short of it.
  Lips lips;
  lips.from = -0.25f;
  lips.to = 0.45f;
  Read r = read_at(lips, 0.35f, 0.35f);
  const LipsGroove g = reread_mouth_corners(r.points, r.hit, kFrame, lips.rays());
  ASSERT_TRUE(g.measured);
  EXPECT_TRUE(g.corners[0].moved && g.corners[1].moved);
  EXPECT_LT(g.corners[0].end_offset, -0.08f);
  EXPECT_LT(g.corners[0].depth_at, 0.1f);
  EXPECT_GT(g.corners[1].end_offset, 0.08f);
  EXPECT_NEAR(r.points[48].x, -0.25f, 0.015f);
  EXPECT_NEAR(r.points[54].x, 0.45f, 0.015f);
  EXPECT_NEAR(r.points[60].x, -0.22f, 0.015f);
  EXPECT_NEAR(r.points[64].x, 0.42f, 0.015f);
  // 48, read beyond the groove's end, belongs to a mouth moved sideways: the lips' points move by
  // their share of the way from 54 (49 by 0.85 of 48's 0.1, the middle 51 by half, 53 by 0.15).
  // Then 54, read short of its end, belongs to a mouth drawn out on that side: 53 and 51 move by
  // their share of 54's distance from the middle (0.26 / 0.35 and 0.05 / 0.35 of its 0.1).
  EXPECT_NEAR(r.points[49].x, -0.245f + 0.085f, 0.012f);
  EXPECT_NEAR(r.points[51].x, 0.05f + 0.1f * 0.05f / 0.35f, 0.012f);
  EXPECT_NEAR(r.points[53].x, 0.26f + 0.1f * 0.26f / 0.35f, 0.012f);
}

TEST(LipsGroove, PressedLipsShallowGrooveAndADimpleBesideTheCornerMoveNothing) {
  Lips pressed;  // a groove a third as deep as closed lips' usual
  pressed.depth = 0.015f;
  expect_none_moved(pressed, 0.25f, 0.25f);
  // A crease deeper than the lips' groove beyond the left corner read (a dimple): not the lips'. The
  // right corner is read short of an ordinary groove's end and is moved.
  Lips dimple;
  dimple.deeper_from = 0.2f;
  dimple.deeper = 0.08f;
  Read r = read_at(dimple, 0.25f, 0.25f);
  const Vec3f left = r.points[54];
  const LipsGroove g = reread_mouth_corners(r.points, r.hit, kFrame, dimple.rays());
  ASSERT_TRUE(g.measured);
  EXPECT_TRUE(g.corners[0].moved);
  EXPECT_GT(g.corners[1].end_offset, 0.08f);
  EXPECT_GT(g.corners[1].depth_beyond, 1.5f);
  EXPECT_FALSE(g.corners[1].moved);
  EXPECT_EQ(r.points[54], left);
}

TEST(LipsGroove, BetweenPartedLipsAnOuterCornerBeyondTheOpeningIsWhereItShouldBe) {
  // The groove of parted lips is the opening, which ends at the inner corners (0.37 here): the outer
  // ones lie beyond it, and are not moved.
  Lips parted;
  parted.from = -0.385f;
  parted.to = 0.385f;
  for (const auto& c : expect_none_moved(parted, 0.43f, 0.43f, 0.06f).corners) {
    EXPECT_LE(c.end_offset, -0.04f) << c.point;
    EXPECT_LT(c.depth_at, 0.1f) << c.point;
  }
}

TEST(LipsGroove, CornersAtTheGroovesEndsStayWhereTheyWereRead) {
  const Lips lips;
  for (const float c : {0.34f, 0.36f, 0.37f}) expect_none_moved(lips, c, c);
}

TEST(LipsGroove, AShortGrooveOfRoundedLipsSaysNothingOfTheirCorners) {
  // A pucker: the groove runs 0.1 to each side, the corners and the inner ones well beyond it.
  Lips lips;
  lips.from = -0.1f;
  lips.to = 0.1f;
  EXPECT_LT(expect_none_moved(lips, 0.3f, 0.3f).corners[0].end_offset, -0.15f);
}

TEST(LipsGroove, ARoughSurfacesGroovesSayNothing) {
  // The corners read short of the groove's ends, as in the first test, on a surface as rough as a
  // noisy scan's: its small grooves are followed as well as the lips', and nothing is moved.
  Lips rough;
  rough.noise = 0.04f;
  const LipsGroove g = expect_none_moved(rough, 0.25f, 0.25f);
  EXPECT_GT(8 * g.roughness, 0.05f);
  Lips smooth;
  Read r = read_at(smooth, 0.25f, 0.25f);
  EXPECT_EQ(reread_mouth_corners(r.points, r.hit, kFrame, smooth.rays()).roughness, 0.f);
}

TEST(LipsGroove, NothingIsMeasuredWithoutTheMouthsPointsOrAGrooveOrTheSurface) {
  const Lips lips;
  {
    Read r = read_at(lips, 0.25f, 0.25f);
    r.hit[66] = 0;  // the lower inner lip did not meet the surface
    const Read before = r;
    EXPECT_FALSE(reread_mouth_corners(r.points, r.hit, kFrame, lips.rays()).measured);
    for (int i = 0; i < kPoints; ++i) EXPECT_EQ(r.points[std::size_t(i)], before.points[std::size_t(i)]) << i;
  }
  {
    Lips flat = lips;  // no groove: parted or pressed lips show none
    flat.depth = 0;
    Read r = read_at(flat, 0.25f, 0.25f);
    EXPECT_FALSE(reread_mouth_corners(r.points, r.hit, kFrame, flat.rays()).measured);
  }
  {
    Read r = read_at(lips, 0.25f, 0.25f);
    const Read before = r;
    const HeightRays miss = [](std::span<const Vec3f>, const Vec3f&, float, std::span<float> t) {
      for (float& x : t) x = NAN;
    };
    EXPECT_FALSE(reread_mouth_corners(r.points, r.hit, kFrame, miss).measured);
    for (int i = 0; i < kPoints; ++i) EXPECT_EQ(r.points[std::size_t(i)], before.points[std::size_t(i)]) << i;
  }
  {
    Read r = read_at(lips, 0.25f, 0.25f);
    EXPECT_FALSE(
        reread_mouth_corners(r.points, r.hit, FaceFrame{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 0.f}, lips.rays())
            .measured);
  }
}

}  // namespace
}  // namespace skinbank::landmarks::detail
