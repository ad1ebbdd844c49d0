// skinbank print on real scans: --height is the printed part's height, shell included, and the part is
// one piece (small shells removed and reported; the check fails on several parts unless allowed). Igea
// is a closed bust, so its shell is hollow: one part around one enclosed cavity; the open facefuns
// face gives a single shell.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "compute/print/mesh_shells.h"
#include "compute/print/print_check.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

TEST(PrintShells, A60mmPrintOfIgeaIs60mmTallAndOnePart) {
  testing::TempDir dir;
  const auto stl = dir / "igea.stl";
  const double voxel = 0.3;
  const Outcome r = run("print " + q(testing::data_path("igea.ply")) + " -o " + q(stl) +
                        " --height 60mm --shell 1.5mm --voxel 0.3mm");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("removed 2 small shells"), std::string::npos) << r.out;  // bubbles inside the wall
  EXPECT_NE(r.out.find("check passed: one closed part, hollow (1 enclosed cavities)"), std::string::npos) << r.out;
  const Mesh m = stream::read_mesh(stl);
  const print::PrintCheck c = print::check_printable(m);
  EXPECT_TRUE(c.printable());
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0, voxel);
  // The outer wall and the cavity's: one positive and one negative shell.
  const print::ShellLabels l = print::label_shells(m);
  ASSERT_EQ(l.shells.size(), 2u);
  EXPECT_LT(std::min(l.shells[0].volume, l.shells[1].volume), 0.0);
  EXPECT_GT(std::max(l.shells[0].volume, l.shells[1].volume), 0.0);
}

TEST(PrintShells, A60mmPrintOfAnOpenFaceIs60mmTallAndOneShell) {
  testing::TempDir dir;
  const auto stl = dir / "f26.stl";
  const double voxel = 0.3;
  const Outcome r = run("print " + q(testing::data_path("facefuns/f26.ply")) + " -o " + q(stl) +
                        " --height 60mm --shell 1.5mm --voxel 0.3mm");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("check passed: one closed shell"), std::string::npos) << r.out;
  const print::PrintCheck c = print::check_printable(stream::read_mesh(stl));
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 1u);
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0, voxel);
}

TEST(PrintShells, SeveralPartsFailTheCheckUnlessAllowed) {
  // Two copies of the face side by side print as two parts: exit 1, the file written anyway.
  testing::TempDir dir;
  Mesh two = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  Box3f box;
  for (const Vec3f& p : two.vertices) box.add(p);
  const std::size_t n = two.vertices.size(), nf = two.faces.size();
  for (std::size_t i = 0; i < n; ++i) two.vertices.push_back(two.vertices[i] + Vec3f{2 * (box.hi.x - box.lo.x), 0, 0});
  for (std::size_t f = 0; f < nf; ++f)
    two.faces.push_back({two.faces[f][0] + std::uint32_t(n), two.faces[f][1] + std::uint32_t(n), two.faces[f][2] + std::uint32_t(n)});
  stream::write_mesh(dir / "two.ply", two);
  const auto stl = dir / "two.stl";
  const std::string args = "print " + q(dir / "two.ply") + " -o " + q(stl) + " --height 40mm --voxel 0.5mm";
  const Outcome kept = run(args);
  EXPECT_EQ(kept.code, 1) << kept.out;
  EXPECT_NE(kept.out.find("2 separate parts"), std::string::npos) << kept.out;
  EXPECT_EQ(print::check_printable(stream::read_mesh(stl), {.self_intersections = false}).shells, 2u);
  const Outcome allowed = run(args + " --allow-shells");
  EXPECT_EQ(allowed.code, 0) << allowed.out;
}

}  // namespace
}  // namespace skinbank
