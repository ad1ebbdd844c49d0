// Identity survives augmentation (label "large", about 10 s): three facefuns faces degraded
// (holes on the face, scan lines, outliers), augmented with igea's skin; the output's base-scale shape
// (`skinbank fit` of the output) is closer to its own clean face than to any other facefuns face.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "benchmarks/scan_degradation.h"
#include "compute/embree_scene.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::q;
using testing::run;

double rms_to(const std::vector<Vec3f>& points, const TriangleScene& surface) {
  double sum = 0;
  for (const Vec3f& p : points) {
    const double d = surface.closest_point(p, INFINITY).distance;
    sum += d * d;
  }
  return std::sqrt(sum / double(points.size()));
}

TEST(AugmentIdentity, OutputIsClosestToItsOwnCleanFace) {
  testing::TempDir dir;
  const auto bank = dir / "bank.h5";
  ASSERT_EQ(run("add " + q(bank) + " " + q(testing::data_path("igea.ply")) + " --id igea").code, 0);
  const std::vector<std::string> names = {"f18", "f26", "f36", "f46", "f56", "f66",
                                          "m18", "m26", "m36", "m46", "m56", "m66"};
  std::vector<Mesh> faces;
  for (const std::string& n : names)
    faces.push_back(stream::read_mesh(testing::data_path("facefuns/" + n + ".ply")));
  std::vector<std::unique_ptr<TriangleScene>> scenes;
  for (const Mesh& m : faces) scenes.push_back(std::make_unique<TriangleScene>(m.vertices, m.faces));
  for (std::size_t own : {std::size_t(2), std::size_t(7), std::size_t(11)}) {  // f36, m26, m66
    bench::DegradeOptions o;
    o.hole_region = {0.25, 0.3, 0.5, 0.75, 0.75, 1};
    const auto low = dir / (names[own] + "_low.ply"), out = dir / (names[own] + "_igea.ply"),
               refit = dir / (names[own] + "_refit.ply");
    stream::write_mesh(low, bench::degrade_scan(faces[own], o).mesh);
    const testing::Outcome a = run("augment " + q(bank) + " " + q(low) + " --skin igea -o " + q(out));
    ASSERT_EQ(a.code, 0) << a.out;
    const testing::Outcome f = run("fit " + q(out) + " -o " + q(refit));
    ASSERT_EQ(f.code, 0) << f.out;
    const std::vector<Vec3f> shape = stream::read_mesh(refit).vertices;
    const double own_rms = rms_to(shape, *scenes[own]);
    for (std::size_t i = 0; i < faces.size(); ++i)
      if (i != own) {
        EXPECT_LT(own_rms, rms_to(shape, *scenes[i])) << names[own] << " looks more like " << names[i];
      }
  }
}

}  // namespace
}  // namespace skinbank
