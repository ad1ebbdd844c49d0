// skinbank render on a bank input: a small real bank is made with `skinbank add` on a
// facefuns face, then its subject is drawn as base model and as mapping picture through the command.
#include <gtest/gtest.h>
#include <png.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"
#include "tests/render/read_png.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

using testing::Png;
using testing::read_png;

// One bank with f26 for all tests of this file.
class BankRender : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    // The same bank as the hostile-input tests', made once per ctest run (tests/common/shared_fixture.h).
    ASSERT_TRUE(
        testing::shared_fixture("bank-f26-landmarks", dir_->path(), [](const std::filesystem::path& into) {
          return testing::add_scans(
              into / "bank.h5",
              {{"facefuns/f26.ply", "f26 --landmarks-out " + q(into / "f26_landmarks.csv")}});
        }));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::filesystem::path bank() { return *dir_ / "bank.h5"; }
  static std::filesystem::path file(const std::string& name) { return *dir_ / name; }

 private:
  static testing::TempDir* dir_;
};
testing::TempDir* BankRender::dir_ = nullptr;

// Lit colours of the two mapping classes (viridis ends, yellow and dark purple), by hue only.
bool yellowish(const std::uint8_t* p) { return p[3] > 200 && p[0] > 120 && p[1] > 100 && p[2] < p[1] / 2; }
bool purplish(const std::uint8_t* p) { return p[3] > 200 && p[2] > p[1] + 20 && p[0] > p[1] + 10; }

// Pixels with x < x_end and y < y_end (0 = the whole width or height) for which pred holds.
std::size_t count_pixels(const Png& png, bool (*pred)(const std::uint8_t*), std::uint32_t x_end = 0,
                         std::uint32_t y_end = 0) {
  if (x_end == 0) x_end = png.width;
  if (y_end == 0) y_end = png.height;
  std::size_t n = 0;
  for (std::uint32_t y = 0; y < y_end; ++y)
    for (std::uint32_t x = 0; x < x_end; ++x) n += pred(&png.rgba[(std::size_t(y) * png.width + x) * 4]);
  return n;
}

TEST_F(BankRender, MappingPictureShowsMappedAndUnmappedColoursOnTheFace) {
  const auto out = file("mapping.png");
  const Outcome r =
      run("render " + q(bank()) + " --subject f26 --what mapping --size 320x240 --aa 1 -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const Png png = read_png(out);
  EXPECT_EQ(png.width, 320u);
  EXPECT_EQ(png.height, 240u);
  // Count only the upper two thirds: the legend in the lower left corner has both colours anyway.
  const std::size_t yellow = count_pixels(png, yellowish, 0, png.height * 2 / 3);
  const std::size_t purple = count_pixels(png, purplish, 0, png.height * 2 / 3);
  // f26 is about half mapped (the face) and half unmapped (scalp, ears, neck).
  EXPECT_GT(yellow, 2000u);
  EXPECT_GT(purple, 500u);
}

TEST_F(BankRender, BasePictureHasTheAskedSizeAndNoHeatColours) {
  const auto out = file("base.png");
  const Outcome r =
      run("render " + q(bank()) + " --subject f26 --what base --size 200x160 --aa 1 -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const Png png = read_png(out);
  EXPECT_EQ(png.width, 200u);
  EXPECT_EQ(png.height, 160u);
  const std::size_t covered = count_pixels(png, [](const std::uint8_t* p) { return p[3] == 255; });
  const std::size_t coloured =
      count_pixels(png, [](const std::uint8_t* p) { return yellowish(p) || purplish(p); });
  EXPECT_GT(covered, 200u * 160u / 5);  // the base model fills a good part of the frame
  EXPECT_EQ(coloured, 0u);              // plain grey surface
}

TEST_F(BankRender, ScanAndSkinOffsetPicturesRender) {
  for (const char* what : {"scan", "skin-offset"}) {
    const auto out = file(std::string(what) + ".png");
    const Outcome r =
        run("render " + q(bank()) + " --subject f26 --what " + what + " --size 160 --aa 1 -o " + q(out));
    ASSERT_EQ(r.code, 0) << what << ": " << r.out;
    const Png png = read_png(out);
    EXPECT_EQ(png.width, 160u) << what;
    EXPECT_EQ(png.height, 160u) << what;
  }
}

// A reconstituted mesh keeps its unmapped vertices without faces; the picture is framed on what is
// drawn, so the face fills the frame (margin 5% per side) instead of the scan's whole extent.
TEST_F(BankRender, ReconstitutedFaceIsFramedOnItsDrawnPart) {
  const auto mesh = file("f26_back.ply");
  const Outcome rec = run("reconstitute " + q(bank()) + " --skin f26 -o " + q(mesh));
  ASSERT_EQ(rec.code, 0) << rec.out;
  const auto out = file("f26_back.png");
  const Outcome r = run("render " + q(mesh) + " --size 200 --aa 1 -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const Png png = read_png(out);
  std::uint32_t x0 = png.width, x1 = 0, y0 = png.height, y1 = 0;
  for (std::uint32_t y = 0; y < png.height; ++y)
    for (std::uint32_t x = 0; x < png.width; ++x)
      if (png.rgba[(std::size_t(y) * png.width + x) * 4 + 3] > 0) {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
        y0 = std::min(y0, y);
        y1 = std::max(y1, y);
      }
  ASSERT_LE(x0, x1);
  EXPECT_GE(std::max(x1 - x0, y1 - y0) + 1, 170u);  // 90% of 200 px, less a little for shading
}

TEST_F(BankRender, MissingSubjectIsAnErrorListingTheBanksSubjects) {
  const Outcome none = run("render " + q(bank()) + " --what mapping -o " + q(file("none.png")));
  EXPECT_EQ(none.code, 1);
  EXPECT_NE(none.out.find("needs --subject"), std::string::npos) << none.out;
  EXPECT_NE(none.out.find("f26"), std::string::npos) << none.out;
  const Outcome unknown = run("render " + q(bank()) + " --subject nobody -o " + q(file("nobody.png")));
  EXPECT_EQ(unknown.code, 1);
  EXPECT_NE(unknown.out.find("no subject 'nobody'"), std::string::npos) << unknown.out;
  const Outcome bad = run("render " + q(bank()) + " --subject f26 --what colours -o " + q(file("bad.png")));
  EXPECT_EQ(bad.code, 2);  // a value that is none of the choices: a usage error
  EXPECT_NE(bad.out.find("--what"), std::string::npos) << bad.out;
  EXPECT_FALSE(std::filesystem::exists(file("none.png")));
}

}  // namespace
}  // namespace skinbank

namespace skinbank {
namespace {

// Distance to a surface: a base model against its own scan is near zero nearly everywhere (dark end of
// the map), and the same base against a scan moved away is far (yellow end) everywhere.
TEST(RenderHeatDistance, ColoursVerticesByDistanceToAnotherSurface) {
  testing::TempDir dir;
  const auto base = dir / "base.ply";
  ASSERT_EQ(run("fit " + q(testing::data_path("facefuns/f26.ply")) + " -o " + q(base)).code, 0);
  Mesh far = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  for (Vec3f& p : far.vertices) p.z -= 100.f;  // millimetres: far behind the face
  const auto far_path = dir / "far.ply";
  stream::write_mesh(far_path, far);
  const auto near_png = dir / "near.png", far_png = dir / "far.png";
  const std::string common = " --size 200x200 --aa 1 --range 0,50 ";
  ASSERT_EQ(run("render " + q(base) + common + "--heat-distance " +
                q(testing::data_path("facefuns/f26.ply")) + " -o " + q(near_png))
                .code,
            0);
  ASSERT_EQ(run("render " + q(base) + common + "--heat-distance " + q(far_path) + " -o " + q(far_png)).code,
            0);
  const Png a = read_png(near_png), b = read_png(far_png);
  const std::uint32_t left_of_bar = a.width * 3 / 4;
  EXPECT_GT(count_pixels(a, purplish, left_of_bar), 3000u);
  EXPECT_LT(count_pixels(a, yellowish, left_of_bar), 200u);
  EXPECT_GT(count_pixels(b, yellowish, left_of_bar), 3000u);
  const Outcome both = run("render " + q(base) + " --heat-distance " + q(far_path) + " --heat-diff " +
                           q(far_path) + " -o " + q(dir / "x.png"));
  EXPECT_NE(both.code, 0);
  EXPECT_NE(both.out.find("exclude each other"), std::string::npos) << both.out;
}

}  // namespace
}  // namespace skinbank
