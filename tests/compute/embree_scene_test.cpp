// TriangleScene's batched cast_both_ways: the parallel lines of a footprint cast as Embree ray
// packets meet what each line cast alone meets, bit for bit (the base fit's heights depend on it).
#include "compute/embree_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

TEST(TriangleScene, BatchedCastsBothWaysMeetWhatSingleCastsMeet) {
  const Mesh bunny = stream::read_mesh(testing::data_path("stanford-bunny.obj"));
  const TriangleScene scene(bunny.vertices, bunny.faces);
  Box3f box;
  for (const Vec3f& v : bunny.vertices) box.add(v);
  const float reach = 0.3f * box.diagonal();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(-1.f, 1.f);
  // Sizes that leave a last packet of one ray and of a few, origins on both sides of the surface and
  // beyond reach of it, directions off the axes.
  std::size_t met = 0, behind = 0, total = 0;
  for (const std::size_t count : {std::size_t(1), std::size_t(5), std::size_t(60), std::size_t(333)}) {
    const Vec3f d = normalized(Vec3f{unit(rng), unit(rng), unit(rng)});
    std::vector<Vec3f> origins(count);
    for (Vec3f& o : origins)
      o = box.center() + Vec3f{unit(rng), unit(rng), unit(rng)} * (0.6f * box.diagonal());
    std::vector<RayHit> batch(count);
    scene.cast_both_ways(origins, d, reach, batch);
    for (std::size_t i = 0; i < count; ++i, ++total) {
      const RayHit one = scene.cast_both_ways(origins[i], d, reach);
      ASSERT_EQ(one.hit, batch[i].hit) << "line " << i << " of " << count;
      if (!one.hit) continue;
      ++met;
      behind += one.t < 0;
      EXPECT_EQ(one.triangle, batch[i].triangle) << i;
      EXPECT_EQ(std::memcmp(&one.t, &batch[i].t, sizeof(float)), 0) << i;
      EXPECT_EQ(std::memcmp(&one.u, &batch[i].u, sizeof(float)), 0) << i;
      EXPECT_EQ(std::memcmp(&one.v, &batch[i].v, sizeof(float)), 0) << i;
    }
  }
  // Enough of both kinds of hit for the comparison to mean something.
  EXPECT_GT(met, total / 10);
  EXPECT_GT(behind, 0u);
  EXPECT_GT(met - behind, 0u);
}

}  // namespace
}  // namespace skinbank
