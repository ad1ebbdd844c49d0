#include <gtest/gtest.h>
#include <png.h>

#include <cstdio>
#include <memory>

#include "compute/render/renderer.h"
#include "stream/mesh_reader.h"
#include "stream/png_writer.h"
#include "tests/common/test_data.h"
#include "tests/render/read_png.h"
#include "tests/render/test_meshes.h"

namespace skinbank::render {
namespace {

using ReadPng = skinbank::testing::Png;
using skinbank::testing::read_png;

TEST(RenderPng, WrittenPictureReadsBackWithItsSizeAndPixels) {
  testing::TempDir dir;
  Mesh m = testing::make_sphere({0, 0, 0}, 1.f, 16, 32);
  const RenderScene scene(std::move(m.vertices), std::move(m.faces));
  RenderOptions o;
  o.width = 120;
  o.height = 80;
  const Image im = render(scene, o);
  stream::write_png(dir / "sphere.png", im.width, im.height, im.rgba);
  const ReadPng back = read_png(dir / "sphere.png");
  EXPECT_EQ(back.width, 120u);
  EXPECT_EQ(back.height, 80u);
  EXPECT_EQ(back.rgba, im.rgba);
  EXPECT_EQ(back.rgba[3], 0);  // transparent corner
  EXPECT_FALSE(std::filesystem::exists(dir / "sphere.png.partial"));
}

// The real head scan (a strip-encoded PLY) front view: a head in the middle, framed with the margin.
TEST(RenderRealMesh, IgeaFrontViewShowsTheHeadFramed) {
  Mesh m = stream::read_mesh(testing::data_path("igea.ply"));
  const RenderScene scene(std::move(m.vertices), std::move(m.faces));
  RenderOptions o;
  o.width = o.height = 200;
  o.samples = 1;
  const Image im = render(scene, o);
  double covered = 0;
  std::uint32_t top = im.height, bottom = 0;
  for (std::uint32_t y = 0; y < im.height; ++y)
    for (std::uint32_t x = 0; x < im.width; ++x)
      if (im.at(x, y).a > 127) {
        covered += 1;
        top = std::min(top, y);
        bottom = std::max(bottom, y);
      }
  covered /= double(im.width) * im.height;
  EXPECT_GT(covered, 0.3);
  EXPECT_LT(covered, 0.8);
  EXPECT_EQ(im.at(100, 100).a, 255);
  // The head is taller than wide, so its height fills the frame up to the 5% margin.
  EXPECT_NEAR(double(top), 10.0, 1.5);
  EXPECT_NEAR(double(bottom), 189.0, 1.5);
}

}  // namespace
}  // namespace skinbank::render
