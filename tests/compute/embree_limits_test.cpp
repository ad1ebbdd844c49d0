// compute/embree_limits.h: Embree asserts on rays beyond +-1.844e18 (and on NaN), which ends the
// process; such queries miss, and scenes with vertices that far are refused with an error.
#include "compute/embree_limits.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "compute/embree_scene.h"
#include "compute/render/render_scene.h"
#include "core/errors.h"

namespace skinbank {
namespace {

const std::vector<Vec3f> kVertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
const std::vector<Tri> kFaces = {{0, 1, 2}};

TEST(EmbreeLimits, QueriesOutsideTheValidRangeMissInsteadOfAborting) {
  const TriangleScene scene(kVertices, kFaces);
  EXPECT_TRUE(scene.cast({0.2f, 0.2f, 1}, {0, 0, -1}, 0, 10).hit);
  for (const Vec3f& origin :
       {Vec3f{3e38f, 0, 0}, Vec3f{0, -1e20f, 0}, Vec3f{NAN, 0, 0}, Vec3f{0, 0, INFINITY}}) {
    EXPECT_FALSE(scene.cast(origin, {0, 0, -1}, 0, 10).hit);
    EXPECT_FALSE(scene.cast({0.2f, 0.2f, 1}, origin, 0, 10).hit);
    EXPECT_FALSE(scene.closest_point(origin, 1e30f).found);
    std::vector<std::uint32_t> near;
    scene.triangles_near(origin, 1, near);
    EXPECT_TRUE(near.empty());
  }
  EXPECT_FALSE(scene.cast({0.2f, 0.2f, 1}, {0, 0, -1}, NAN, 10).hit);
}

TEST(EmbreeLimits, ScenesRefuseVerticesBeyondTheRange) {
  for (const float x : {2e18f, 3e38f, INFINITY, NAN}) {
    std::vector<Vec3f> v = kVertices;
    v[1].x = x;
    EXPECT_THROW(TriangleScene(v, kFaces), InvalidInput) << x;
    EXPECT_THROW(render::RenderScene(v, kFaces), InvalidInput) << x;
  }
  const render::RenderScene ok(kVertices, kFaces);
  render::SurfaceHit hit;
  EXPECT_TRUE(ok.intersect({0.2f, 0.2f, 1}, {0, 0, -1}, 0, 10, hit));
  EXPECT_FALSE(ok.intersect({1e20f, 0.2f, 1}, {0, 0, -1}, 0, 10, hit));
  EXPECT_FALSE(ok.occluded({0.2f, 0.2f, 1}, {0, 0, -1e30f}, 0, 10));
}

}  // namespace
}  // namespace skinbank
