// skinbank print on real scans: --height is the printed part's height, shell included, and the part is
// one piece (small shells removed and reported; the check fails on several parts unless allowed). Igea
// is a closed bust, so its shell is hollow: one part around one enclosed cavity; the open facefuns
// face gives a single shell.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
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

constexpr double kVoxel = 0.3;

// `print SCAN --height 60mm --shell 1.5mm` at 0.3 mm voxels: the command's output and the part.
struct Printed {
  Outcome outcome;
  Mesh mesh;
};
Printed print_60mm(const std::string& scan, const testing::TempDir& dir) {
  const auto stl = dir / "part.stl";
  Printed p;
  p.outcome = run("print " + q(testing::data_path(scan)) + " -o " + q(stl) +
                  " --height 60mm --shell 1.5mm --voxel 0.3mm");
  if (p.outcome.code == 0) p.mesh = stream::read_mesh(stl);
  return p;
}

TEST(PrintShells, A60mmPrintOfIgeaIs60mmTallAndOnePart) {
  testing::TempDir dir;
  const Printed p = print_60mm("igea.ply", dir);
  const Outcome& r = p.outcome;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("removed 2 small shells"), std::string::npos) << r.out;  // bubbles inside the wall
  EXPECT_NE(r.out.find("check passed: one closed part, hollow (1 enclosed cavities)"), std::string::npos)
      << r.out;
  const print::PrintCheck c = print::check_printable(p.mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0, kVoxel);
  // The outer wall and the cavity's: one positive and one negative shell.
  const print::ShellLabels l = print::label_shells(p.mesh);
  ASSERT_EQ(l.shells.size(), 2u);
  EXPECT_LT(std::min(l.shells[0].volume, l.shells[1].volume), 0.0);
  EXPECT_GT(std::max(l.shells[0].volume, l.shells[1].volume), 0.0);
}

TEST(PrintShells, A60mmPrintOfAnOpenFaceIs60mmTallAndOneShell) {
  testing::TempDir dir;
  const Printed p = print_60mm("facefuns/f26.ply", dir);
  ASSERT_EQ(p.outcome.code, 0) << p.outcome.out;
  EXPECT_NE(p.outcome.out.find("check passed: one closed shell"), std::string::npos) << p.outcome.out;
  const print::PrintCheck c = print::check_printable(p.mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_EQ(c.shells, 1u);
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0, kVoxel);
}

TEST(PrintShells, SeveralPartsFailTheCheckUnlessAllowed) {
  // Two copies of the face side by side print as two parts: exit 1, the file written anyway.
  testing::TempDir dir;
  Mesh two = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  Box3f box;
  for (const Vec3f& p : two.vertices) box.add(p);
  const std::size_t n = two.vertices.size(), nf = two.faces.size();
  for (std::size_t i = 0; i < n; ++i)
    two.vertices.push_back(two.vertices[i] + Vec3f{2 * (box.hi.x - box.lo.x), 0, 0});
  for (std::size_t f = 0; f < nf; ++f)
    two.faces.push_back({two.faces[f][0] + std::uint32_t(n), two.faces[f][1] + std::uint32_t(n),
                         two.faces[f][2] + std::uint32_t(n)});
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

TEST(PrintShells, AttributesThatAreNotKeptAreNamedOnce) {
  // f26 with a colour per vertex computed from its position.
  testing::TempDir dir;
  const Mesh face = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  {
    std::ofstream out(dir / "coloured.ply");
    out << "ply\nformat ascii 1.0\nelement vertex " << face.vertices.size()
        << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar "
           "green\n"
           "property uchar blue\nelement face "
        << face.faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const Vec3f& p : face.vertices)
      out << p.x << " " << p.y << " " << p.z << " " << (int(std::fabs(p.x)) % 256) << " "
          << (int(std::fabs(p.y)) % 256) << " " << (int(std::fabs(p.z)) % 256) << "\n";
    for (const Tri& t : face.faces) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
  const Outcome r =
      run("print " + q(dir / "coloured.ply") + " -o " + q(dir / "c.stl") + " --height 40mm --voxel 0.7mm");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string warning =
      "warning: " + (dir / "coloured.ply").string() + ": not kept: vertex properties red, green, blue";
  const auto at = r.out.find(warning);
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(warning, at + 1), std::string::npos) << r.out;  // once
}

}  // namespace
}  // namespace skinbank
