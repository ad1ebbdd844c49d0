#include "compute/render/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "compute/render/bitmap_font.h"
#include "compute/render/colormap.h"
#include "core/errors.h"
#include "tests/render/test_meshes.h"

namespace skinbank::render {
namespace {

using testing::make_grid;
using testing::make_sphere;
using testing::merge;

RenderScene scene_of(Mesh m) { return RenderScene(std::move(m.vertices), std::move(m.faces)); }

double covered_fraction(const Image& im) {
  double sum = 0;
  for (std::uint32_t y = 0; y < im.height; ++y)
    for (std::uint32_t x = 0; x < im.width; ++x) sum += im.at(x, y).a / 255.0;
  return sum / (double(im.width) * im.height);
}

// Alpha-weighted mean x of the covered pixels, in pixels.
double coverage_centroid_x(const Image& im) {
  double sum = 0, weight = 0;
  for (std::uint32_t y = 0; y < im.height; ++y)
    for (std::uint32_t x = 0; x < im.width; ++x) {
      const double a = im.at(x, y).a / 255.0;
      sum += a * (x + 0.5);
      weight += a;
    }
  return sum / weight;
}

bool near(Rgba8 a, Rgba8 b, int tolerance) {
  return std::abs(a.r - b.r) <= tolerance && std::abs(a.g - b.g) <= tolerance &&
         std::abs(a.b - b.b) <= tolerance && std::abs(a.a - b.a) <= tolerance;
}

TEST(Render, SphereCoversPiR2OverFrameArea) {
  const RenderScene scene = scene_of(make_sphere({0, 0, 0}, 1.f));
  RenderOptions o;
  o.width = o.height = 300;
  o.samples = 3;
  o.focus = Focus{{0, 0, 0}, 1.25f};  // the picture spans 2.5 x 2.5 units
  const double expected = 3.14159265 / (2.5 * 2.5);
  EXPECT_NEAR(covered_fraction(render(scene, o)), expected, 0.02 * expected);
  o.projection = Projection::Perspective;
  o.field_of_view = 20.f;
  // Seen from a finite distance d = 1.25 / tan(10 deg) the silhouette is a circle of angular radius
  // asin(1/d), a little smaller than the orthographic one.
  const double d = 1.25 / std::tan(10.0 * 3.14159265 / 180.0);
  const double r = std::tan(std::asin(1.0 / d)) / std::tan(10.0 * 3.14159265 / 180.0);
  const double expected_perspective = 3.14159265 * r * r / 4.0;
  EXPECT_NEAR(covered_fraction(render(scene, o)), expected_perspective, 0.02 * expected_perspective);
}

TEST(Render, AutoFramingLeavesTheMargin) {
  const RenderScene scene = scene_of(make_sphere({5, -3, 2}, 0.5f));
  RenderOptions o;
  o.width = o.height = 200;
  o.margin = 0.1f;
  const Image im = render(scene, o);
  std::uint32_t x0 = im.width, x1 = 0;
  for (std::uint32_t y = 0; y < im.height; ++y)
    for (std::uint32_t x = 0; x < im.width; ++x)
      if (im.at(x, y).a > 127) {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
      }
  EXPECT_NEAR(double(x0), 20.0, 1.5);
  EXPECT_NEAR(double(x1), 179.0, 1.5);
  o.projection = Projection::Perspective;
  const Image perspective = render(scene, o);
  x0 = im.width;
  x1 = 0;
  for (std::uint32_t y = 0; y < im.height; ++y)
    for (std::uint32_t x = 0; x < im.width; ++x)
      if (perspective.at(x, y).a > 127) {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
      }
  EXPECT_NEAR(double(x0), 20.0, 2.5);
  EXPECT_NEAR(double(x1), 179.0, 2.5);
}

TEST(Render, BackViewMirrorsFrontView) {
  // A big sphere with a small one beside it on +x.
  const RenderScene scene =
      scene_of(merge(make_sphere({0, 0, 0}, 1.f, 32, 64), make_sphere({1.6f, 0, 0}, 0.4f, 16, 32)));
  RenderOptions o;
  o.width = o.height = 160;
  o.focus = Focus{{0, 0, 0}, 2.2f};
  o.view = named_view("front");
  const double front = coverage_centroid_x(render(scene, o));
  o.view = named_view("back");
  const double back = coverage_centroid_x(render(scene, o));
  EXPECT_GT(front, 80.0 + 5.0);  // the bump is on the right seen from the front
  EXPECT_LT(back, 80.0 - 5.0);   // and on the left seen from behind
  EXPECT_NEAR(front - 80.0, 80.0 - back, 1.0);
  o.view = named_view("top");
  EXPECT_GT(coverage_centroid_x(render(scene, o)), 85.0);  // +x stays on the right from above
}

TEST(Render, FrontFacesAreNotTintedBackFacesAre) {
  RenderOptions o;
  o.width = o.height = 64;
  o.shading = Shading::Unlit;
  // The grid faces +z: from the front its front side, from the back its back side.
  const RenderScene grid = scene_of(make_grid(2));
  EXPECT_EQ(render(grid, o).at(32, 32), o.surface);
  o.view = named_view("back");
  EXPECT_EQ(render(grid, o).at(32, 32), o.back_face);
  // The outside of the sphere is its front.
  o.view = named_view("three-quarter");
  EXPECT_EQ(render(scene_of(make_sphere({0, 0, 0}, 1.f, 16, 32)), o).at(32, 32), o.surface);
}

TEST(Render, HiddenBackFacesShowWhatIsBehindThem) {
  RenderOptions o;
  o.width = o.height = 64;
  o.shading = Shading::Unlit;
  o.view = named_view("back");
  o.back_faces = BackFaces::Hidden;
  // The grid's back side alone: nothing drawn.
  EXPECT_EQ(render(scene_of(make_grid(2)), o).at(32, 32).a, 0);
  // A sphere behind it (seen through the grid's back) is drawn instead, in the surface colour.
  Mesh grid = make_grid(2);
  const Mesh both = merge(std::move(grid), make_sphere({0.5f, 0.5f, 2.f}, 0.3f, 16, 32));
  const Image through = render(scene_of(Mesh(both)), o);
  EXPECT_EQ(through.at(32, 32), o.surface);
  o.back_faces = BackFaces::Tinted;
  EXPECT_EQ(render(scene_of(Mesh(both)), o).at(32, 32), o.back_face);
}

TEST(Render, VertexColoursAndTexturesColourTheFrontFaces) {
  RenderOptions o;
  o.width = o.height = 64;
  o.shading = Shading::Unlit;
  const Mesh grid = make_grid(2);
  const std::vector<Rgba8> colours(grid.vertices.size(), Rgba8{10, 120, 230, 255});
  o.vertex_colours = colours;
  const RenderScene scene = scene_of(Mesh(grid));
  EXPECT_EQ(render(scene, o).at(32, 32), colours.front());
  // A 2 x 2 texture, every corner at the centre of its lower right texel (v up).
  Image texture(2, 2);
  texture.set(0, 0, {255, 0, 0, 255});
  texture.set(1, 0, {0, 255, 0, 255});
  texture.set(0, 1, {0, 0, 255, 255});
  texture.set(1, 1, {250, 250, 0, 255});
  const std::vector<std::array<float, 6>> corners(scene.face_count(),
                                                  {0.75f, 0.25f, 0.75f, 0.25f, 0.75f, 0.25f});
  o.texture = {&texture, corners};
  EXPECT_EQ(render(scene, o).at(32, 32), (Rgba8{250, 250, 0, 255}));
  // Back faces keep their tint.
  o.view = named_view("back");
  EXPECT_EQ(render(scene, o).at(32, 32), o.back_face);
  const std::vector<std::array<float, 6>> too_few(1);
  o.texture.corners = too_few;
  EXPECT_THROW(render(scene, o), InvalidInput);
}

TEST(Render, LitSphereIsBrighterTowardTheKeyLight) {
  const RenderScene scene = scene_of(make_sphere({0, 0, 0}, 1.f));
  RenderOptions o;
  o.width = o.height = 100;
  const Image im = render(scene, o);
  // Key light from the upper left: upper-left quadrant brighter than lower right.
  EXPECT_GT(int(im.at(35, 35).g), int(im.at(65, 65).g) + 20);
}

TEST(Render, TransparentBackgroundHasAlphaZeroOutsideTheMesh) {
  const RenderScene scene = scene_of(make_sphere({0, 0, 0}, 1.f));
  RenderOptions o;
  o.width = o.height = 100;
  const Image im = render(scene, o);
  EXPECT_EQ(im.at(0, 0).a, 0);
  EXPECT_EQ(im.at(99, 99).a, 0);
  EXPECT_EQ(im.at(2, 50).a, 0);  // beside the sphere, inside the margin
  EXPECT_EQ(im.at(50, 50).a, 255);
  o.background = {10, 20, 30, 255};
  const Image opaque = render(scene, o);
  EXPECT_EQ(opaque.at(0, 0), (Rgba8{10, 20, 30, 255}));
  EXPECT_EQ(opaque.at(50, 50).a, 255);
}

TEST(Render, HeatMapColourAtAKnownVertexIsViridisOfItsValue) {
  Mesh grid = make_grid(4);
  std::vector<float> values;
  for (const Vec3f& v : grid.vertices) values.push_back(v.x * 10.f);  // linear, so exact on any triangulation
  const RenderScene scene = scene_of(std::move(grid));
  RenderOptions o;
  o.width = o.height = 100;
  o.samples = 1;
  o.shading = Shading::Unlit;
  o.focus = Focus{{0.5f, 0.5f, 0}, 0.5f};  // pixel x spans x/100 .. (x+1)/100
  o.heat.values = values;
  o.heat.colour_bar = false;
  const auto [lo, hi] = heat_range(o.heat);
  EXPECT_EQ(lo, 0.f);
  EXPECT_EQ(hi, 10.f);
  const Image im = render(scene, o);
  // Pixel 25 starts at vertex (0.25, 0.5) of value 2.5; its centre is x = 0.255, t = 0.255 (the
  // sample jitter moves t by up to 0.005, a few colour levels at most).
  EXPECT_TRUE(near(im.at(25, 50), to_srgb8(viridis(0.255f)), 4));
  EXPECT_TRUE(near(im.at(75, 50), to_srgb8(viridis(0.755f)), 4));
  // A given range changes the colours: value 2.55 in [0, 5] is t = 0.51.
  o.heat.min = 0.f;
  o.heat.max = 5.f;
  EXPECT_TRUE(near(render(scene, o).at(25, 50), to_srgb8(viridis(0.51f)), 4));
}

TEST(Render, ColourBarShowsTheRangeWithText) {
  Mesh grid = make_grid(4);
  std::vector<float> values;
  for (const Vec3f& v : grid.vertices) values.push_back(v.y);
  const RenderScene scene = scene_of(std::move(grid));
  RenderOptions o;
  o.width = 400;
  o.height = 300;
  o.heat.values = values;
  o.text_scale = 2;
  const Image im = render(scene, o);
  // The strip at the right: scan its middle column from the top for the bar's end colours.
  int dark_text = 0, first_bar_row = -1, last_bar_row = -1;
  const Rgba8 top = to_srgb8(viridis(1.f)), bottom = to_srgb8(viridis(0.f));
  std::uint32_t bar_x = 0;
  for (std::uint32_t x = im.width - 1; x > im.width / 2 && bar_x == 0; --x)
    if (near(im.at(x, im.height / 2), to_srgb8(viridis(0.5f)), 6)) bar_x = x;
  ASSERT_GT(bar_x, 0u);
  for (std::uint32_t y = 0; y < im.height; ++y) {
    const Rgba8 c = im.at(bar_x, y);
    if (near(c, top, 8) && first_bar_row < 0) first_bar_row = int(y);
    if (near(c, bottom, 8)) last_bar_row = int(y);
  }
  EXPECT_GE(first_bar_row, 0);
  EXPECT_GT(last_bar_row, first_bar_row + int(im.height) / 3);
  // The max ("1") is printed above the bar (above its 1-pixel frame): dark pixels there.
  for (int y = 0; y < first_bar_row - 2; ++y)
    for (std::uint32_t x = bar_x - 20; x < std::min(bar_x + 20, im.width); ++x)
      dark_text += im.at(x, std::uint32_t(y)).a > 200 && im.at(x, std::uint32_t(y)).r < 60;
  EXPECT_GT(dark_text, 20);  // "1" has 10 glyph pixels, 40 at scale 2
}

TEST(Render, ColourBarShowsWithALongLabel) {
  Mesh grid = make_grid(4);
  std::vector<float> values;
  for (const Vec3f& v : grid.vertices) values.push_back(v.y);
  const RenderScene scene = scene_of(std::move(grid));
  RenderOptions o;
  o.width = 400;
  o.height = 300;
  o.heat.values = values;
  o.heat.label =
      std::string(40, 'x') + " the signed offset of every scan vertex along its base normal, in mm";
  o.text_scale = 2;
  const Image im = render(scene, o);
  // A column at the right whose pixels run through the colour map over a third of the height.
  const auto viridis_like = [](Rgba8 c) {
    for (int k = 0; k <= 100; ++k)
      if (near(c, to_srgb8(viridis(float(k) / 100.f)), 6)) return true;
    return false;
  };
  std::uint32_t bar_x = 0;
  for (std::uint32_t x = im.width - 1; x > im.width / 2 && bar_x == 0; --x) {
    std::uint32_t rows = 0;
    for (std::uint32_t y = 0; y < im.height; ++y) rows += viridis_like(im.at(x, y));
    if (rows > im.height / 3) bar_x = x;
  }
  EXPECT_GT(bar_x, 0u) << "no colour bar";
  // Its label is above it, within the picture: dark text in the strip's top rows.
  int dark = 0;
  for (std::uint32_t y = 0; y < im.height / 4; ++y)
    for (std::uint32_t x = im.width * 2 / 3; x < im.width; ++x)
      dark += im.at(x, y).a > 200 && im.at(x, y).r < 60;
  EXPECT_GT(dark, 50);
}

TEST(Render, VisibleLandmarkIsAFilledDotHiddenOneARing) {
  const RenderScene scene = scene_of(make_sphere({0, 0, 0}, 1.f));
  RenderOptions o;
  o.width = o.height = 200;
  o.shading = Shading::Unlit;
  o.landmarks = {{"front", {0, 0, 1}}};
  Image im = render(scene, o);
  const Rgba8 dot = im.at(100, 100);
  EXPECT_FALSE(near(dot, o.surface, 20));  // the dot's colour, not the surface's
  o.landmarks = {{"back", {0, 0, -1}}};
  im = render(scene, o);
  EXPECT_EQ(im.at(100, 100), o.surface);  // ring only: the centre shows the surface
  int marked = 0;
  for (std::uint32_t x = 100; x < 115; ++x) marked += !near(im.at(x, 100), o.surface, 10);
  EXPECT_GT(marked, 0);
}

TEST(Render, RejectsBadInput) {
  EXPECT_THROW(RenderScene({{0, 0, 0}, {1, 0, 0}}, {{0, 1, 2}}), InvalidInput);
  EXPECT_THROW(RenderScene({{0, 0, 0}}, {}), InvalidInput);
  EXPECT_THROW(RenderScene({{0, 0, 0}, {1, 0, 0}, {0, NAN, 0}}, {{0, 1, 2}}), InvalidInput);
  EXPECT_THROW(named_view("sideways"), InvalidInput);
  EXPECT_THROW(view_along({0, 0, 0}), InvalidInput);
  const RenderScene scene = scene_of(make_grid(1));
  RenderOptions o;
  std::vector<float> values(3, 1.f);
  o.heat.values = values;
  EXPECT_THROW(render(scene, o), InvalidInput);
  o.heat.values = {};
  o.samples = 0;
  EXPECT_THROW(render(scene, o), InvalidInput);
}

TEST(Text, GlyphPixelsAreDarkAndNothingElse) {
  Image im(60, 30, {255, 255, 255, 255});
  draw_text(im, 10, 5, "A", {{0, 0, 0, 255}, {}, 2});
  // 'A': column 0 is rows 1..6, column 2 has rows 0 and 3 set (a bar across the middle).
  EXPECT_EQ(im.at(10, 5 + 2 * 3), (Rgba8{0, 0, 0, 255}));
  EXPECT_EQ(im.at(10 + 2 * 2 + 1, 5 + 2 * 3 + 1), (Rgba8{0, 0, 0, 255}));
  EXPECT_EQ(im.at(10, 5), (Rgba8{255, 255, 255, 255}));  // column 0 row 0 is empty
  int dark = 0, dark_outside = 0;
  for (std::uint32_t y = 0; y < im.height; ++y)
    for (std::uint32_t x = 0; x < im.width; ++x) {
      const bool is_dark = im.at(x, y).r == 0;
      const bool inside = x >= 10 && x < 10u + std::uint32_t(text_width("A", 2)) && y >= 5 && y < 5u + 16u;
      dark += is_dark;
      dark_outside += is_dark && !inside;
    }
  EXPECT_GT(dark, 40);
  EXPECT_EQ(dark_outside, 0);
  EXPECT_EQ(text_width("AB", 1), 11);
}

TEST(Sheet, LabelsSitAboveTheirCells) {
  Image red(40, 30, {255, 0, 0, 255}), blue(40, 30, {0, 0, 255, 255});
  std::vector<Image> images{red, blue};
  SheetOptions o;
  o.columns = 2;
  o.rows = 1;
  o.labels = {"", "xx"};
  o.spacing = 4;
  o.text_scale = 1;
  o.background = {255, 255, 255, 255};
  const Image sheet = compose_sheet(images, o);
  const std::uint32_t label_h = std::uint32_t(text_height(1) + 6);
  EXPECT_EQ(sheet.width, 4u + 2 * 44u);
  EXPECT_EQ(sheet.height, 4u + label_h + 30u + 4u);
  EXPECT_EQ(sheet.at(4 + 20, 4 + label_h + 15), (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(sheet.at(48 + 20, 4 + label_h + 15), (Rgba8{0, 0, 255, 255}));
  int dark_left = 0, dark_right = 0;
  for (std::uint32_t y = 4; y < 4 + label_h; ++y)
    for (std::uint32_t x = 0; x < sheet.width; ++x)
      if (sheet.at(x, y).r < 60 && sheet.at(x, y).b < 60) (x < 46 ? dark_left : dark_right)++;
  EXPECT_EQ(dark_left, 0);
  EXPECT_GT(dark_right, 10);
  o.labels = {"one"};
  EXPECT_THROW(compose_sheet(images, o), InvalidInput);
  o.labels = {};
  o.columns = 1;
  EXPECT_THROW(compose_sheet(images, o), InvalidInput);
}

}  // namespace
}  // namespace skinbank::render
