// Resolution augmentation, center face, regions and steered exaggeration through the skinbank
// command, on a degraded facefuns face (benchmarks/scan_degradation.h) and a bank of igea, f26, m56.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <map>
#include <regex>
#include <string>

#include "benchmarks/scan_degradation.h"
#include "compute/domain.h"
#include "compute/embree_scene.h"
#include "compute/self_intersection.h"
#include "store/bank.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/cli/readme_bank.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

class Augment : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    bank_ = dir_->path() / "bank.h5";
    // The pipeline tests' bank of igea, f26 and m56 (their landmark files come along, unused here).
    ASSERT_TRUE(testing::readme_bank(dir_->path()));
    // The low-quality scan: f46 (not in the bank) decimated, with holes, scan lines and outliers.
    clean_ = new Mesh(stream::read_mesh(testing::data_path("facefuns/f46.ply")));
    bench::DegradeOptions o;
    o.hole_region = {0.25, 0.3, 0.5, 0.75, 0.75, 1};  // holes on the face, inside the template's coverage
    degraded_ = new bench::DegradedScan(bench::degrade_scan(*clean_, o));
    low_ = dir_->path() / "f46_low.ply";
    stream::write_mesh(low_, degraded_->mesh);
    // The detector reads this degraded face's mouth up by the nose, and the point check refuses that
    // fit (AutomaticLandmarksOfTheDegradedScanAreRefused): the augmentation tests give it the feature
    // points of its clean face, which its surface still holds.
    ASSERT_TRUE(testing::shared_fixture("f46-landmarks", dir_->path(), [](const std::filesystem::path& into) {
      const Outcome r = run("fit " + q(testing::data_path("facefuns/f46.ply")) + " -o " +
                            q(into / "f46_base.ply") + " --landmarks-out " + q(into / "f46_landmarks.csv"));
      EXPECT_EQ(r.code, 0) << r.out;
      return r.code == 0;
    }));
    landmarks_ = dir_->path() / "f46_landmarks.csv";
  }
  static void TearDownTestSuite() {
    delete degraded_;
    delete clean_;
    delete dir_;
  }
  static testing::TempDir* dir_;
  static std::filesystem::path bank_, low_, landmarks_;
  static Mesh* clean_;
  static bench::DegradedScan* degraded_;
};
testing::TempDir* Augment::dir_ = nullptr;
std::filesystem::path Augment::bank_, Augment::low_, Augment::landmarks_;
Mesh* Augment::clean_ = nullptr;
bench::DegradedScan* Augment::degraded_ = nullptr;

double median_edge(const Mesh& m) {
  std::vector<double> e;
  for (const Tri& t : m.faces)
    for (int k = 0; k < 3; ++k) e.push_back(norm(m.vertices[t[k]] - m.vertices[t[(k + 1) % 3]]));
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  return e[e.size() / 2];
}

//! Vertices of m on boundary edges.
std::vector<char> outline(const Mesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
  for (const Tri& t : m.faces)
    for (int e = 0; e < 3; ++e) ++uses[{std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3])}];
  std::vector<char> out(m.vertices.size(), 0);
  for (const auto& [edge, n] : uses)
    if (n == 1) out[edge.first] = out[edge.second] = 1;
  return out;
}

double largest_distance(std::span<const Vec3f> points, const Mesh& surface) {
  const TriangleScene scene(surface.vertices, surface.faces);
  double m = 0;
  for (const Vec3f& p : points) m = std::max(m, double(scene.closest_point(p, INFINITY).distance));
  return m;
}

TEST_F(Augment, OutputHasTheSkinsResolutionAndCoversTheHoles) {
  ASSERT_EQ(degraded_->report.holes.size(), 4u);
  const auto out = dir_->path() / "f46_igea.ply";
  const Outcome r = run("augment " + q(bank_) + " " + q(low_) + " --landmarks " + q(landmarks_) +
                        " --skin igea --keep -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const Mesh m = stream::read_mesh(out);
  // igea's connectivity: the triangles of its own round trip.
  const auto back = dir_->path() / "igea_back.ply";
  ASSERT_EQ(run("reconstitute " + q(bank_) + " --skin igea -o " + q(back)).code, 0);
  const Mesh round_trip = stream::read_mesh(back);
  EXPECT_EQ(m.vertices.size(), 134345u);
  EXPECT_EQ(m.faces, round_trip.faces);
  // Raised to igea's resolution: shorter edges than the low-quality scan's (igea's are about 1.4 mm on
  // this face, the 20K-triangle scan's 2.4 mm).
  EXPECT_LT(median_edge(m), 0.7 * median_edge(degraded_->mesh));

  // The base model (--keep) stays near the clean face although the scan has holes, ripples and spikes.
  const Mesh base = stream::read_mesh(dir_->path() / "f46_igea_base.ply");
  const double size = degraded_->report.face_size;
  const double base_to_clean = largest_distance(base.vertices, *clean_);
  // 3.4% measured with image landmarks (2.9% with the ICP ones before them): the detector reads a
  // degraded face less well; docs/correspondence.md.
  EXPECT_LT(base_to_clean, 0.04 * size) << "base to clean face, max";
  EXPECT_TRUE(std::filesystem::exists(dir_->path() / "f46_igea_landmarks.csv"));

  // No hole remains: for every clean vertex inside a cut hole the closest output point is inside the
  // output's surface, not on its outline (a gap), and close to the clean face.
  const TriangleScene out_scene(m.vertices, m.faces);
  const std::vector<char> edge = outline(m);
  std::size_t gaps = 0, inside = 0;
  double fill = 0;
  for (const bench::HoleReport& h : degraded_->report.holes)
    for (const Vec3f& p : clean_->vertices) {
      if (norm(p - h.centre) >= h.radius) continue;
      ++inside;
      const ClosestPoint c = out_scene.closest_point(p, INFINITY);
      const Tri& t = m.faces[c.triangle];
      gaps += (c.feature >= 4 && edge[t[c.feature - 4]]) ||
              (c.feature >= 1 && c.feature <= 3 && edge[t[c.feature - 1]] && edge[t[c.feature % 3]]);
      fill = std::max(fill, double(c.distance));
    }
  EXPECT_GT(inside, 100u);
  EXPECT_EQ(gaps, 0u);
  EXPECT_LT(fill, 0.035 * size) << "the filled holes follow the clean face";  // 3.0% measured, as above
}

TEST_F(Augment, AutomaticLandmarksOfTheDegradedScanAreRefusedNamingThePoint) {
  // Its holes and scan lines mislead the detector: its points put the mouth by the nose, and the base
  // fitted to them misses them there, while the landmark residual passes. Which point it misses most
  // (the lower inner lip, or with the mouth read open the nose's base above the misread lips) the line
  // names, with its region.
  const Outcome r =
      run("augment " + q(bank_) + " " + q(low_) + " --skin igea -o " + q(dir_->path() / "auto.ply"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(std::regex_search(
      r.out, std::regex("(mouth|nose): [a-z ]+ \\(image point (3[1-5]|4[89]|5[0-9]|6[0-7])\\) "
                        "is 0\\.[2-9][0-9] of the eye-mouth distance .* from where the "
                        "fitted template puts it")))
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir_->path() / "auto.ply"));

  // Told the scan's unit, `add` gives the distance as a length (the facefuns faces are in mm), and the
  // bank keeps what it held.
  const std::string before = testing::file_bytes(bank_);
  const Outcome added = run("add " + q(bank_) + " " + q(low_) + " --unit mm --id low");
  EXPECT_EQ(added.code, 1) << added.out;
  EXPECT_TRUE(
      std::regex_search(added.out, std::regex(R"(of the eye-mouth distance \(\d+\.\d mm\) from where)")))
      << added.out;
  EXPECT_EQ(testing::file_bytes(bank_), before);
}

TEST_F(Augment, SeveralSkinsNeedThePlaceholderAndWriteOneFileEach) {
  const Outcome bad =
      run("augment " + q(bank_) + " " + q(low_) + " --skin igea,f26 -o " + q(dir_->path() / "x.ply"));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("{skin}"), std::string::npos) << bad.out;
  const Outcome unknown =
      run("augment " + q(bank_) + " " + q(low_) + " --skin nobody -o " + q(dir_->path() / "y.ply"));
  EXPECT_EQ(unknown.code, 1);
  EXPECT_NE(unknown.out.find("nobody"), std::string::npos) << unknown.out;
  const Outcome r = run("augment " + q(bank_) + " " + q(low_) + " --landmarks " + q(landmarks_) +
                        " --skin igea,f26 -o " + q(dir_->path() / "multi_{skin}.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(stream::read_mesh(dir_->path() / "multi_igea.ply").vertices.size(), 134345u);
  EXPECT_EQ(stream::read_mesh(dir_->path() / "multi_f26.ply").vertices.size(), 30204u);
}

TEST_F(Augment, ManifestRunsEveryRowReportsTheFailedOneAndExitsNonZero) {
  const auto jobs = dir_->path() / "jobs" / "jobs.csv";
  std::filesystem::create_directories(jobs.parent_path());
  std::filesystem::copy_file(low_, jobs.parent_path() / "low.ply");
  std::filesystem::copy_file(landmarks_, jobs.parent_path() / "low.csv");
  {
    std::ofstream f(jobs);
    f << "input,landmarks,skins,exaggeration,output\n"
      << "low.ply,low.csv,igea,,a.ply\n"
      << "missing.ply,low.csv,igea,,b.ply\n"
      << "low.ply,low.csv,\"igea,m56\",0.5,c_{skin}.ply\n";
  }
  const auto outdir = dir_->path() / "batch";
  const Outcome r = run("augment " + q(bank_) + " --manifest " + q(jobs) + " -o " + q(outdir));
  EXPECT_EQ(r.code, 1) << r.out;
  // One line for the failed row, told by the operation's progress as it ends.
  EXPECT_NE(r.out.find("skinbank augment: jobs.csv line 3: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("missing.ply"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2 of 3 rows done, 1 failed"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(outdir / "a.ply"));
  EXPECT_FALSE(std::filesystem::exists(outdir / "b.ply"));
  EXPECT_TRUE(std::filesystem::exists(outdir / "c_igea.ply"));
  EXPECT_TRUE(std::filesystem::exists(outdir / "c_m56.ply"));
  // Exaggerated and plain outputs of the same scan differ.
  EXPECT_NE(stream::read_mesh(outdir / "a.ply").vertices, stream::read_mesh(outdir / "c_igea.ply").vertices);

  std::ofstream(dir_->path() / "bad.csv") << "input,colour\nlow.ply,red\n";
  const Outcome bad =
      run("augment " + q(bank_) + " --manifest " + q(dir_->path() / "bad.csv") + " -o " + q(outdir));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("unknown column 'colour'"), std::string::npos) << bad.out;
}

TEST_F(Augment, CenterFaceIsTheMeanOfTheChosenSubjects) {
  const auto all = dir_->path() / "center.ply", one = dir_->path() / "center_f26.ply";
  ASSERT_EQ(run("center " + q(bank_) + " -o " + q(all)).code, 0);
  const Outcome r = run("center " + q(bank_) + " --subjects f26 --frame f26 -o " + q(one));
  ASSERT_EQ(r.code, 0) << r.out;
  const store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  const std::vector<Vec3f> f26 = bank.base_vertices("f26");
  const Mesh c1 = stream::read_mesh(one), c3 = stream::read_mesh(all);
  ASSERT_EQ(c1.vertices.size(), f26.size());
  ASSERT_EQ(c3.vertices.size(), f26.size());
  double diff = 0, spread = 0;
  for (std::size_t i = 0; i < f26.size(); ++i) diff = std::max(diff, double(norm(c1.vertices[i] - f26[i])));
  EXPECT_LT(diff, 1e-3);  // one subject, written in its own frame (mm): its base model
  for (std::size_t i = 1; i < c3.vertices.size(); ++i)
    spread = std::max(spread, double(norm(c3.vertices[i] - c3.vertices[0])));
  EXPECT_GT(spread, 1.0);  // the template frame, about cm
  const Outcome bad = run("center " + q(bank_) + " --subjects f26,nobody -o " + q(dir_->path() / "c.ply"));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("nobody"), std::string::npos) << bad.out;
}

TEST_F(Augment, RegionWeightsSteerTheExaggeration) {
  const auto plain = dir_->path() / "ex_plain.ply", ones = dir_->path() / "ex_ones.ply",
             zero = dir_->path() / "ex_zero.ply", back = dir_->path() / "ex_back.ply",
             nose = dir_->path() / "ex_nose.ply", regions = dir_->path() / "regions.json";
  const std::string base = "reconstitute " + q(bank_) + " --skin f26 ";
  ASSERT_EQ(run(base + "-o " + q(back)).code, 0);
  ASSERT_EQ(run(base + "--exaggerate 0.8 -o " + q(plain)).code, 0);
  ASSERT_EQ(run(base + "--exaggerate 0.8 --weights default=1 -o " + q(ones)).code, 0);
  ASSERT_EQ(run(base + "--exaggerate 0.8 --weights default=0 -o " + q(zero)).code, 0);
  const Outcome rr = run("regions " + q(bank_) + " -o " + q(regions));
  ASSERT_EQ(rr.code, 0) << rr.out;
  ASSERT_EQ(
      run(base + "--exaggerate 0.8 --regions " + q(regions) + " --weights nose=3,default=0 -o " + q(nose))
          .code,
      0);
  const Mesh p = stream::read_mesh(plain), o = stream::read_mesh(ones), z = stream::read_mesh(zero),
             b = stream::read_mesh(back), n = stream::read_mesh(nose);
  double ones_diff = 0, zero_diff = 0, plain_moved = 0;
  for (std::size_t i = 0; i < p.vertices.size(); ++i) {
    ones_diff = std::max(ones_diff, double(norm(p.vertices[i] - o.vertices[i])));
    zero_diff = std::max(zero_diff, double(norm(z.vertices[i] - b.vertices[i])));
    plain_moved = std::max(plain_moved, double(norm(p.vertices[i] - b.vertices[i])));
  }
  EXPECT_LT(ones_diff, 1e-3);   // weight 1 everywhere = plain exaggeration (mm)
  EXPECT_LT(zero_diff, 1e-3);   // weight 0 everywhere = no exaggeration
  EXPECT_GT(plain_moved, 0.5);  // and exaggeration does move the face
  // Only the nose moves: the vertex that moves most is near the nose tip, the chin does not move.
  std::size_t most = 0;
  double most_moved = 0;
  for (std::size_t i = 0; i < n.vertices.size(); ++i)
    if (double d = norm(n.vertices[i] - b.vertices[i]); d > most_moved) most_moved = d, most = i;
  EXPECT_GT(most_moved, 0.5);
  const store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  Box3f box;
  for (const Vec3f& v : b.vertices) box.add(v);
  EXPECT_GT(b.vertices[most].z, box.hi.z - 0.25f * (box.hi.z - box.lo.z))
      << "the nose is the front of the face";

  const Outcome unknown = run(base + "--exaggerate 0.8 --weights ears=2 -o " + q(dir_->path() / "e.ply"));
  EXPECT_EQ(unknown.code, 1);
  EXPECT_NE(unknown.out.find("no region named 'ears'"), std::string::npos) << unknown.out;
  std::ofstream(dir_->path() / "bad_regions.json") << "{\"format\":\"something else\"}";
  const Outcome foreign = run(base + "--exaggerate 0.8 --weights nose=2 --regions " +
                              q(dir_->path() / "bad_regions.json") + " -o " + q(dir_->path() / "e.ply"));
  EXPECT_EQ(foreign.code, 1);
  EXPECT_NE(foreign.out.find("bad_regions.json"), std::string::npos) << foreign.out;
}

TEST_F(Augment, ALargeFactorWarnsWithTheLargestSafeOne) {
  const Outcome r = run("reconstitute " + q(bank_) + " --skin igea --exaggerate 40 --json -o " +
                        q(dir_->path() / "wild.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("intersects itself"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
  EXPECT_GT(j["self_intersecting_pairs"].get<int>(), 0);
  const double safe = j["largest_safe_exaggeration"].get<double>();
  EXPECT_GT(safe, 0.0);
  EXPECT_LT(safe, 40.0);
  const Outcome ok = run("reconstitute " + q(bank_) + " --skin igea --exaggerate " +
                         std::to_string(0.5 * safe) + " --json -o " + q(dir_->path() / "tame.ply"));
  ASSERT_EQ(ok.code, 0) << ok.out;
  EXPECT_EQ(ok.out.find("intersects itself"), std::string::npos) << ok.out;
}

TEST_F(Augment, TheBaseModelsOfTheReadmeBankDoNotIntersectThemselves) {
  // The template's folds are faired before it is fitted: the closed mouth's inner lips no longer put
  // two sheets of the base onto one lip, so no unexaggerated base meets itself.
  const store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  const SubdivisionHierarchy h(bank.read_template().mesh, 1, 0);
  for (const std::string id : {"igea", "f26", "m56"})
    EXPECT_EQ(find_self_intersections(bank.base_vertices(id), h.base_faces()).pairs, 0u) << id;
}

}  // namespace
}  // namespace skinbank
