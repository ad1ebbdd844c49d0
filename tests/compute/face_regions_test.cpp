// Face regions on the real template: grown from the feature points, disjoint, where they should be;
// region weights form a partition of unity with a smooth border.
#include "compute/face_regions.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "stream/landmarks.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

struct Template {
  Mesh mesh = stream::read_mesh(testing::data_path("canonical_face_model.obj"));
  std::vector<std::string> names;
  std::vector<std::uint32_t> vertices;
  Template() {
    for (const auto& nv :
         stream::read_template_landmarks(testing::data_path("canonical_face_landmarks.csv"))) {
      names.push_back(nv.name);
      vertices.push_back(nv.vertex);
    }
  }
  std::uint32_t feature(const std::string& name) const {
    return vertices[std::size_t(std::find(names.begin(), names.end(), name) - names.begin())];
  }
  FaceRegions regions(const RegionGrowthOptions& o = {}) const {
    const std::vector<RegionSeed> seeds = default_region_seeds();
    return grow_face_regions(mesh, names, vertices, seeds, o);
  }
};

int region_of(const FaceRegions& r, std::uint32_t v) {
  for (std::size_t i = 0; i < r.members.size(); ++i)
    if (std::binary_search(r.members[i].begin(), r.members[i].end(), v)) return int(i);
  return -1;
}

TEST(FaceRegions, SevenDisjointRegionsAroundTheirFeaturePoints) {
  const Template t;
  const FaceRegions r = t.regions();
  ASSERT_EQ(r.names, (std::vector<std::string>{"nose", "chin", "brow", "cheeks", "mouth", "eyes", "jaw"}));
  EXPECT_NO_THROW(validate_face_regions(r, t.mesh.vertices.size()));
  std::size_t assigned = 0;
  for (std::size_t i = 0; i < r.members.size(); ++i) {
    EXPECT_GT(r.members[i].size(), 5u) << r.names[i];
    assigned += r.members[i].size();
  }
  EXPECT_LT(assigned, t.mesh.vertices.size());  // the forehead and temples stay default
  EXPECT_EQ(region_of(r, t.feature("forehead_top")), -1);
  EXPECT_EQ(r.names[region_of(r, t.feature("nose_tip"))], "nose");
  EXPECT_EQ(r.names[region_of(r, t.feature("chin"))], "chin");
  EXPECT_EQ(r.names[region_of(r, t.feature("brow_mid_left"))], "brow");
  EXPECT_EQ(r.names[region_of(r, t.feature("cheek_right"))], "cheeks");
  EXPECT_EQ(r.names[region_of(r, t.feature("lip_upper_outer"))], "mouth");
  EXPECT_EQ(r.names[region_of(r, t.feature("eye_upper_left"))], "eyes");
  EXPECT_EQ(r.names[region_of(r, t.feature("jaw_left"))], "jaw");
  // A larger radius assigns more vertices.
  RegionGrowthOptions wide;
  wide.radius = 0.2;
  std::size_t wide_assigned = 0;
  for (const auto& m : t.regions(wide).members) wide_assigned += m.size();
  EXPECT_GT(wide_assigned, assigned);
}

TEST(FaceRegions, WeightsArePartitionOfUnityWithSmoothBorders) {
  const Template t;
  const FaceRegions r = t.regions();
  const std::vector<double> ones = region_weights(t.mesh, r, {{"nose", 1}, {"default", 1}});
  for (double w : ones) EXPECT_NEAR(w, 1.0, 1e-12);
  const std::vector<double> w = region_weights(t.mesh, r, {{"nose", 2}});
  EXPECT_NEAR(w[t.feature("nose_tip")], 2.0, 1e-9);      // deep in the nose
  EXPECT_NEAR(w[t.feature("forehead_top")], 1.0, 1e-9);  // far from it
  for (double x : w) {
    EXPECT_GE(x, 1.0 - 1e-12);
    EXPECT_LE(x, 2.0 + 1e-12);
  }
  // Hard borders jump by the full difference across an edge; the falloff spreads it out.
  FaceRegions hard = r;
  hard.falloff = 0;
  const std::vector<double> h = region_weights(t.mesh, hard, {{"nose", 2}});
  double jump_hard = 0, jump_smooth = 0;
  std::size_t between = 0;
  for (const Tri& f : t.mesh.faces)
    for (int e = 0; e < 3; ++e) {
      jump_hard = std::max(jump_hard, std::abs(h[f[e]] - h[f[(e + 1) % 3]]));
      jump_smooth = std::max(jump_smooth, std::abs(w[f[e]] - w[f[(e + 1) % 3]]));
    }
  for (double x : w) between += x > 1.05 && x < 1.95;
  EXPECT_DOUBLE_EQ(jump_hard, 1.0);
  EXPECT_LT(jump_smooth, 0.75);  // the template's longest edges are longer than the kernel radius
  EXPECT_GT(between, 10u);
}

TEST(FaceRegions, RejectsUnknownRegionsAndForeignFiles) {
  const Template t;
  const FaceRegions r = t.regions();
  EXPECT_THROW(region_weights(t.mesh, r, {{"ears", 2}}), InvalidInput);
  EXPECT_THROW(region_weights(t.mesh, r, {{"nose", INFINITY}}), InvalidInput);
  FaceRegions bad = r;
  bad.members[1].push_back(bad.members[0].front());  // a vertex in two regions
  EXPECT_THROW(validate_face_regions(bad, t.mesh.vertices.size()), InvalidInput);
  EXPECT_THROW(validate_face_regions(r, t.mesh.vertices.size() + 1), InvalidInput);
  const std::vector<RegionSeed> none = {{"ears", {"no_such_point"}}};
  EXPECT_THROW(grow_face_regions(t.mesh, t.names, t.vertices, none), InvalidInput);
}

TEST(GeodesicDistances, FollowEdgesNotStraightLines) {
  // A strip 0-1-2 bent at 1: the geodesic to 2 is the sum of the two edges.
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}};
  const std::uint32_t src[1] = {0};
  const std::vector<double> d = geodesic_distances(m, src);
  EXPECT_DOUBLE_EQ(d[1], 1.0);
  EXPECT_NEAR(d[2], std::sqrt(2.0), 1e-12);
  EXPECT_TRUE(std::isinf(d[3]));  // on no face
}

}  // namespace
}  // namespace skinbank
