// skinbank print on real scans: --height is the printed part's height, shell included, and the part is
// one piece (small shells removed and reported; the check fails on several parts unless allowed). Igea
// is a closed bust, so its shell is hollow: one part around one enclosed cavity; the open facefuns
// face gives a single shell.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <string>
#include <utility>

#include "compute/print/mesh_shells.h"
#include "compute/print/print_check.h"
#include "compute/print/print_units.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "stream/threemf_file.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

constexpr double kVoxel = 0.3;
constexpr double kHeightTolerance = 0.05;  // mm: a print is as tall as asked, whatever the voxel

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
  // Bubbles inside the wall (voids where the scan's layers lie about a shell apart), when the
  // distances leave any, are removed: what is left is the wall and its one cavity (below).
  EXPECT_NE(r.out.find("check passed: one closed part, hollow (1 enclosed cavities)"), std::string::npos)
      << r.out;
  const print::PrintCheck c = print::check_printable(p.mesh);
  EXPECT_TRUE(c.printable());
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0, kHeightTolerance);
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
  EXPECT_NEAR(c.bounds.hi.y - c.bounds.lo.y, 60.0, kHeightTolerance);
}

TEST(PrintShells, ThePartIsAsTallAsAskedAtCoarseVoxels) {
  // Meshing puts the top and bottom of the wall a fraction of a voxel inside (59.92 mm for f26 at
  // 0.4 mm); the final fit measures the part and makes it exact.
  testing::TempDir dir;
  for (const auto& [scan, voxel] :
       {std::pair{"facefuns/f26.ply", "0.4mm"}, std::pair{"facefuns/m56.ply", "0.6mm"}}) {
    const auto stl = dir / "part.stl";
    const Outcome r = run("print " + q(testing::data_path(scan)) + " -o " + q(stl) +
                          " --height 60mm --voxel " + voxel + " --no-check");
    ASSERT_EQ(r.code, 0) << r.out;
    const Box3f box = print::referenced_bounds(stream::read_mesh(stl));
    EXPECT_NEAR(box.hi.y - box.lo.y, 60.0, kHeightTolerance) << scan << " at " << voxel;
    EXPECT_NE(r.out.find("as meshed, scaled by"), std::string::npos) << r.out;
  }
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

// f26 with a colour per vertex computed from its position, written to `path` (ASCII PLY).
Mesh write_coloured_face(const std::filesystem::path& path) {
  const Mesh face = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  {
    std::ofstream out(path);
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
  return face;
}

TEST(PrintShells, AttributesThatAreNotKeptAreNamedOnce) {
  testing::TempDir dir;
  write_coloured_face(dir / "coloured.ply");
  const Outcome r =
      run("print " + q(dir / "coloured.ply") + " -o " + q(dir / "c.stl") + " --height 40mm --voxel 0.7mm");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string warning =
      "warning: " + (dir / "coloured.ply").string() + ": not kept: vertex properties red, green, blue";
  const auto at = r.out.find(warning);
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(warning, at + 1), std::string::npos) << r.out;  // once
}

TEST(PrintShells, A3mfPrintIsInMillimetresWithTheScansColours) {
  testing::TempDir dir;
  write_coloured_face(dir / "coloured.ply");
  const auto part = dir / "c.3mf";
  const Outcome r =
      run("print " + q(dir / "coloured.ply") + " -o " + q(part) + " --height 40mm --voxel 0.7mm --json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("not kept"), std::string::npos) << r.out;  // the colours are kept
  const stream::ThreeMfContents c = stream::read_3mf(part);
  EXPECT_EQ(c.unit, "millimeter");
  EXPECT_EQ(c.objects, 1u);
  EXPECT_TRUE(c.manifold_and_oriented);
  EXPECT_NE(r.out.find("\"triangle_count\": " + std::to_string(c.mesh.faces.size())), std::string::npos)
      << r.out;
  EXPECT_TRUE(print::check_printable(c.mesh).printable());
  const Box3f box = print::referenced_bounds(c.mesh);
  EXPECT_NEAR(box.hi.y - box.lo.y, 40.0, kHeightTolerance);
  // Every triangle coloured, with the scan's colours: red is |x| mod 256 of the scan's millimetres, so
  // the part spans many values of it, not one colour.
  ASSERT_EQ(c.corner_colours.size(), c.mesh.faces.size());
  std::set<int> reds;
  for (const auto& corners : c.corner_colours) reds.insert(corners[0][0]);
  EXPECT_GT(reds.size(), 20u);
  EXPECT_NE(r.out.find("\"coloured\": true"), std::string::npos) << r.out;
}

TEST(PrintShells, DecimationIsOnByDefaultAndTurnedOffOrSetByOneOption) {
  testing::TempDir dir;
  const std::string base = "print " + q(testing::data_path("facefuns/f26.ply")) + " -o " + q(dir / "p.stl") +
                           " --height 60mm --voxel 0.7mm";
  const Outcome on = run(base + " --json");
  ASSERT_EQ(on.code, 0) << on.out;
  EXPECT_NE(on.out.find("\"max_deviation_mm\""), std::string::npos) << on.out;
  const std::size_t decimated = stream::read_mesh(dir / "p.stl").faces.size();
  const Outcome off = run(base + " --decimate off --json");
  ASSERT_EQ(off.code, 0) << off.out;
  EXPECT_NE(off.out.find("\"decimation\": null"), std::string::npos) << off.out;
  EXPECT_GT(stream::read_mesh(dir / "p.stl").faces.size(), 3 * decimated);
  const Outcome coarse = run(base + " --decimate 0.5mm");
  ASSERT_EQ(coarse.code, 0) << coarse.out;
  EXPECT_NE(coarse.out.find("within 0.5 mm"), std::string::npos) << coarse.out;
  const Outcome bad = run(base + " --decimate 0");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("--decimate"), std::string::npos) << bad.out;
}

TEST(PrintShells, A3mfPrintOfAScanWithoutColoursHasNone) {
  testing::TempDir dir;
  const auto part = dir / "f26.3mf";
  const Outcome r = run("print " + q(testing::data_path("facefuns/f26.ply")) + " -o " + q(part) +
                        " --height 60mm --voxel 0.7mm");
  ASSERT_EQ(r.code, 0) << r.out;
  const stream::ThreeMfContents c = stream::read_3mf(part);
  EXPECT_EQ(c.unit, "millimeter");
  EXPECT_GT(c.mesh.faces.size(), 1000u);
  EXPECT_TRUE(c.corner_colours.empty());
  EXPECT_FALSE(std::filesystem::exists(dir / "f26.3mf.partial"));
}

}  // namespace
}  // namespace skinbank
