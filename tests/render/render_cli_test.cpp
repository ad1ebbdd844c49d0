// `skinbank render` on a real mesh file rendered from chunks: forced with --chunk-triangles
// or chosen by --max-memory, the picture equals the whole-mesh one; a budget too small is refused.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"
#include "tests/render/read_png.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

std::size_t differing_pixels(const testing::Png& a, const testing::Png& b) {
  EXPECT_EQ(a.rgba.size(), b.rgba.size());
  std::size_t n = 0;
  for (std::size_t i = 0; i + 3 < std::min(a.rgba.size(), b.rgba.size()); i += 4) {
    bool differs = false;
    for (int c = 0; c < 4; ++c) differs = differs || std::abs(int(a.rgba[i + c]) - int(b.rgba[i + c])) > 1;
    n += differs;
  }
  return n;
}

TEST(RenderCli, ChunkedBunnyEqualsTheWholeMeshPicture) {
  testing::TempDir dir;
  const std::string bunny = q(testing::data_path("stanford-bunny.obj"));
  const std::string common = " --size 200x200 --view front,left ";
  const Outcome whole = run("render " + bunny + common + "-o " + q(dir / "whole.png"));
  ASSERT_EQ(whole.code, 0) << whole.out;
  EXPECT_EQ(whole.out.find("chunk"), std::string::npos) << whole.out;
  const Outcome forced =
      run("render " + bunny + common + "--chunk-triangles 10000 -o " + q(dir / "forced.png"));
  ASSERT_EQ(forced.code, 0) << forced.out;
  EXPECT_NE(forced.out.find("from 7 chunks of up to 10000 triangles"), std::string::npos) << forced.out;
  // 200x200 pictures, 2 views, 1 sample: 1.2 MiB of sample buffers; the bunny's 35,947 vertices need
  // 1.7 MiB, so a 5 MiB budget leaves room for chunks of 26,208 of its 69,451 triangles.
  const Outcome budget =
      run("render " + bunny + common + "--aa 1 --max-memory 5MiB -o " + q(dir / "budget.png"));
  ASSERT_EQ(budget.code, 0) << budget.out;
  EXPECT_NE(budget.out.find("from 3 chunks"), std::string::npos) << budget.out;
  const Outcome whole1 = run("render " + bunny + common + "--aa 1 -o " + q(dir / "whole1.png"));
  ASSERT_EQ(whole1.code, 0) << whole1.out;
  EXPECT_LE(differing_pixels(testing::read_png(dir / "whole.png"), testing::read_png(dir / "forced.png")),
            4u);
  EXPECT_LE(differing_pixels(testing::read_png(dir / "whole1.png"), testing::read_png(dir / "budget.png")),
            4u);
}

TEST(RenderCli, RefusesABudgetTheVerticesDoNotFit) {
  testing::TempDir dir;
  const Outcome r = run("render " + q(testing::data_path("stanford-bunny.obj")) + " --max-memory 1MiB -o " +
                        q(dir / "x.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("--max-memory 1MiB is too small"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stanford-bunny.obj"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
}

}  // namespace
}  // namespace skinbank
