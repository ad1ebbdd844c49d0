// The core pipeline end to end through the skinbank command, on the real scans of ../shared/data:
// add (automatic landmarks), list, info, replace, exact round trip, exaggeration, transfer, and the
// errors a user sees for bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "store/bank.h"
#include "stream/mesh_reader.h"
#include "tests/cli/readme_bank.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

Mesh read(const std::filesystem::path& p) { return stream::read_mesh(p); }

double diagonal(const Mesh& m) {
  Box3f b;
  for (const Vec3f& p : m.vertices) b.add(p);
  return b.diagonal();
}

// One bank with igea and two facefuns faces, shared by the tests of this file (adding igea takes seconds).
class Pipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    bank_ = dir_->path() / "bank.h5";
    ASSERT_TRUE(testing::readme_bank(dir_->path()));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static testing::TempDir* dir_;
  static std::filesystem::path bank_;
};
testing::TempDir* Pipeline::dir_ = nullptr;
std::filesystem::path Pipeline::bank_;

TEST_F(Pipeline, ListAndInfoDescribeTheSubjects) {
  const Outcome list = run("list " + q(bank_) + " --json");
  ASSERT_EQ(list.code, 0) << list.out;
  const auto j = nlohmann::json::parse(list.out)["subjects"];
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j[1]["id"], "igea");
  EXPECT_EQ(j[1]["vertex_count"], 134345);
  EXPECT_EQ(j[1]["triangle_count"], 268686);
  const Outcome info = run("info " + q(bank_) + " f26 --json");
  ASSERT_EQ(info.code, 0) << info.out;
  const auto i = nlohmann::json::parse(info.out);
  EXPECT_EQ(i["vertex_count"], 30204);
  EXPECT_EQ(i["triangle_count"], 59697);
  EXPECT_EQ(i["source_file"], "f26.ply");
  EXPECT_EQ(i["source_hash"].get<std::string>().rfind("xxh3-64:", 0), 0u);
  EXPECT_GT(i["mapped_fraction_of_covered"].get<double>(), 0.9);
  EXPECT_LT(i["fit_rms"].get<double>(), 0.01);
  EXPECT_EQ(i["parameters"]["landmarks"], "automatic");
}

TEST_F(Pipeline, TheRefinementProxyIsAnEighthOfTheScanBetween100kAnd250kTriangles) {
  // f26 (59,697 triangles) is its own proxy; igea (268,686) is clustered to about 100,000.
  const auto proxy = [&](const std::string& id) {
    const Outcome info = run("info " + q(bank_) + " " + id + " --json");
    EXPECT_EQ(info.code, 0) << info.out;
    return nlohmann::json::parse(info.out)["parameters"]["proxy_triangles"].get<std::uint64_t>();
  };
  EXPECT_EQ(proxy("f26"), 59697u);
  const std::uint64_t igea = proxy("igea");
  EXPECT_GT(igea, 90'000u);
  EXPECT_LT(igea, 110'000u);
}

TEST_F(Pipeline, RoundTripReproducesEveryMappedIgeaVertex) {
  const auto out = dir_->path() / "igea_back.ply";
  const Outcome r = run("reconstitute " + q(bank_) + " --skin igea -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const Mesh scan = read(testing::data_path("igea.ply"));
  const Mesh back = read(out);
  ASSERT_EQ(back.vertices.size(), scan.vertices.size());
  store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  store::SubjectReader skin = bank.open_subject("igea");
  std::vector<SkinTuple> tuples(skin.info().vertex_count);
  skin.read_skin(0, tuples);
  const double diag = diagonal(scan);
  double worst = 0, worst_unmapped = 0;
  std::size_t mapped = 0;
  for (std::size_t i = 0; i < tuples.size(); ++i) {
    const double e = norm(back.vertices[i] - scan.vertices[i]);
    if (tuples[i].mapped()) {
      worst = std::max(worst, e);
      ++mapped;
    } else {
      worst_unmapped = std::max(worst_unmapped, e);  // placed by detail correction
    }
  }
  EXPECT_EQ(mapped, skin.info().mapped_count);
  EXPECT_GT(mapped, 10000u);
  EXPECT_LT(worst, 1e-5 * diag);
  EXPECT_LT(worst_unmapped, 1e-3 * diag);
  // Faces come back in the scan's order, all of them.
  EXPECT_EQ(back.faces, scan.faces);
}

TEST_F(Pipeline, ExaggerationZeroEqualsPlainReconstitution) {
  const auto plain = dir_->path() / "f26_plain.ply", zero = dir_->path() / "f26_zero.ply";
  ASSERT_EQ(run("reconstitute " + q(bank_) + " --skin f26 -o " + q(plain)).code, 0);
  ASSERT_EQ(run("reconstitute " + q(bank_) + " --skin f26 --exaggerate 0 -o " + q(zero)).code, 0);
  std::ifstream a(plain, std::ios::binary), b(zero, std::ios::binary);
  const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
  EXPECT_FALSE(sa.empty());
  EXPECT_EQ(sa, sb);
}

TEST_F(Pipeline, ExaggerationMovesTheFaceAndOneSubjectCenterGivesItBack) {
  const auto plain = dir_->path() / "m56_plain.ply", ex = dir_->path() / "m56_ex.ply",
             self = dir_->path() / "m56_self.ply";
  ASSERT_EQ(run("reconstitute " + q(bank_) + " --skin m56 -o " + q(plain)).code, 0);
  ASSERT_EQ(run("reconstitute " + q(bank_) + " --skin m56 --exaggerate 0.75 -o " + q(ex)).code, 0);
  ASSERT_EQ(run("reconstitute " + q(bank_) + " --skin m56 --exaggerate 0.75 --center m56 -o " + q(self)).code,
            0);
  const Mesh a = read(plain), b = read(ex), c = read(self);
  const double diag = diagonal(a);
  double moved = 0, self_err = 0;
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    moved = std::max(moved, double(norm(b.vertices[i] - a.vertices[i])));
    self_err = std::max(self_err, double(norm(c.vertices[i] - a.vertices[i])));
  }
  EXPECT_GT(moved, 1e-3 * diag);     // a caricature differs from the face
  EXPECT_LT(self_err, 1e-5 * diag);  // against its own center the face is its own caricature
}

TEST_F(Pipeline, TransferPutsASkinOnAnotherShape) {
  const auto out = dir_->path() / "m56_with_f26_skin.ply";
  const Outcome r = run("reconstitute " + q(bank_) + " --skin f26 --shape m56 -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const Mesh t = read(out), f26 = read(testing::data_path("facefuns/f26.ply"));
  ASSERT_EQ(t.vertices.size(), f26.vertices.size());
  // Different shape: the result is not f26 itself, but stays at face scale in m56's frame.
  double diff = 0;
  for (std::size_t i = 0; i < t.vertices.size(); ++i)
    diff = std::max(diff, double(norm(t.vertices[i] - f26.vertices[i])));
  EXPECT_GT(diff, 1e-3 * diagonal(f26));
  EXPECT_NEAR(diagonal(t), diagonal(f26), 0.3 * diagonal(f26));
}

// The PLY header's comment lines, in order.
std::vector<std::string> ply_comments(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line) && line != "end_header";)
    if (line.starts_with("comment ")) out.push_back(line.substr(8));
  return out;
}

bool has_line(const std::vector<std::string>& lines, const std::string& line) {
  return std::find(lines.begin(), lines.end(), line) != lines.end();
}

TEST_F(Pipeline, OutputsRecordWhatMadeThem) {
  const auto out = dir_->path() / "made.ply";
  const Outcome r =
      run("reconstitute " + q(bank_) + " --skin f26 --shape m56 --exaggerate 0.5 --center f26,m56 " +
          "--weights nose=1.5 --no-intersection-check --json -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::vector<std::string> comments = ply_comments(out);
  EXPECT_TRUE(has_line(comments, "bank bank.h5"));
  EXPECT_TRUE(has_line(comments, "skin f26 (scan f26.ply)"));
  EXPECT_TRUE(has_line(comments, "shape m56"));
  EXPECT_TRUE(has_line(comments, "exaggerated 0.5 against the center face of f26,m56; weights nose=1.5"));
  // The JSON says the same; the mesh reads back whole.
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["provenance"].get<std::vector<std::string>>(),
            std::vector<std::string>(comments.begin() + 1, comments.end()));  // after "written by skinbank"
  EXPECT_EQ(read(out).vertices.size(), read(testing::data_path("facefuns/f26.ply")).vertices.size());
  // The center face names the subjects it averages; all of them when none are chosen.
  const auto mean = dir_->path() / "mean.ply";
  ASSERT_EQ(run("center " + q(bank_) + " -o " + q(mean)).code, 0);
  EXPECT_TRUE(has_line(ply_comments(mean), "mean base model of f26,igea,m56")) << ply_comments(mean).size();
}

TEST_F(Pipeline, AUnitGivenIsRecordedAndTheFitErrorsAreAlsoLengths) {
  const auto copy = dir_->path() / "units.h5";
  std::filesystem::copy_file(bank_, copy);
  const Outcome add = run("add " + q(copy) + " " + q(testing::data_path("facefuns/f26.ply")) +
                          " --id f26mm --unit mm --json");
  ASSERT_EQ(add.code, 0) << add.out;
  const auto a = nlohmann::json::parse(add.out);
  const double d = diagonal(read(testing::data_path("facefuns/f26.ply")));
  EXPECT_EQ(a["units"], "mm");
  EXPECT_NEAR(a["fit_rms_length"].get<double>(), a["fit_rms"].get<double>() * d,
              1e-3 * d * a["fit_rms"].get<double>());
  const auto info = nlohmann::json::parse(run("info " + q(copy) + " f26mm --json").out);
  EXPECT_EQ(info["units"], "mm");
  EXPECT_NEAR(info["fit_max_length"].get<double>(), a["fit_max_length"].get<double>(), 1e-9);
  // Without --unit nothing is claimed.
  const auto plain = nlohmann::json::parse(run("info " + q(copy) + " f26 --json").out);
  EXPECT_FALSE(plain.contains("units"));
  EXPECT_FALSE(plain.contains("fit_rms_length"));
  const Outcome bad =
      run("add " + q(copy) + " " + q(testing::data_path("facefuns/f26.ply")) + " --id x --unit inch");
  EXPECT_EQ(bad.code, 2) << bad.out;
}

TEST_F(Pipeline, DuplicateIdIsAnErrorUnlessReplace) {
  const auto copy = dir_->path() / "dup.h5";
  std::filesystem::copy_file(bank_, copy);
  const Outcome dup = run("add " + q(copy) + " " + q(testing::data_path("facefuns/f26.ply")) + " --id f26");
  EXPECT_NE(dup.code, 0);
  EXPECT_NE(dup.out.find("already exists"), std::string::npos) << dup.out;
  const Outcome rep =
      run("add " + q(copy) + " " + q(testing::data_path("facefuns/m66.ply")) + " --id f26 --replace");
  ASSERT_EQ(rep.code, 0) << rep.out;
  const auto info = nlohmann::json::parse(run("info " + q(copy) + " f26 --json").out);
  EXPECT_EQ(info["source_file"], "m66.ply");
  EXPECT_EQ(nlohmann::json::parse(run("list " + q(copy) + " --json").out)["subjects"].size(), 3u);
}

TEST_F(Pipeline, FailedAddLeavesTheBankAsItWas) {
  // A scan whose vertices are fine but whose faces are cut off: add fails after streaming the skin.
  const auto copy = dir_->path() / "fail.h5";
  std::filesystem::copy_file(bank_, copy);
  const auto before = nlohmann::json::parse(run("info " + q(copy) + " igea --json").out);
  const auto src = testing::data_path("facefuns/f36.ply");
  const auto cut = dir_->path() / "f36_cut.ply";
  std::filesystem::copy_file(src, cut);
  std::filesystem::resize_file(cut, std::filesystem::file_size(src) - 5000);
  const Outcome r = run("add " + q(copy) + " " + q(cut) + " --id f36");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("f36_cut.ply"), std::string::npos) << r.out;
  const auto list = nlohmann::json::parse(run("list " + q(copy) + " --json").out)["subjects"];
  EXPECT_EQ(list.size(), 3u);
  EXPECT_EQ(nlohmann::json::parse(run("info " + q(copy) + " igea --json").out), before);
  const auto out = dir_->path() / "after_fail.ply";
  EXPECT_EQ(run("reconstitute " + q(copy) + " --skin igea -o " + q(out)).code, 0);
}

TEST_F(Pipeline, GivenLandmarksAreUsedAndCheckedByName) {
  // The automatic landmarks written by add, fed back as given landmarks, reproduce the fit.
  const auto lm = dir_->path() / "f26_landmarks.csv";
  const auto base = dir_->path() / "f26_base.ply";
  const Outcome ok =
      run("fit " + q(testing::data_path("facefuns/f26.ply")) + " --landmarks " + q(lm) + " -o " + q(base));
  ASSERT_EQ(ok.code, 0) << ok.out;
  EXPECT_EQ(read(base).faces.size(), 3592u);
  const auto bad = dir_->path() / "bad.csv";
  std::ofstream(bad) << "name,x,y,z\nnose_tip,0,0,0\nthird_eye,1,2,3\n";
  const Outcome e =
      run("fit " + q(testing::data_path("facefuns/f26.ply")) + " --landmarks " + q(bad) + " -o " + q(base));
  EXPECT_NE(e.code, 0);
  EXPECT_NE(e.out.find("third_eye"), std::string::npos) << e.out;
  std::ofstream(bad) << "name,x,y,z\nnose_tip,0,0,0\nchin,1,2,3\n";
  const Outcome few =
      run("fit " + q(testing::data_path("facefuns/f26.ply")) + " --landmarks " + q(bad) + " -o " + q(base));
  EXPECT_NE(few.code, 0);
  EXPECT_NE(few.out.find("at least 6"), std::string::npos) << few.out;
}

TEST_F(Pipeline, PrintsAnExaggeratedBankFaceAsAClosedSolid) {
  const auto stl = dir_->path() / "f26_print.stl";
  const Outcome r = run("print " + q(bank_) + " --skin f26 --exaggerate 0.5 -o " + q(stl) +
                        " --height 40mm --solid --voxel 0.4mm");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("check passed"), std::string::npos) << r.out;
  const Mesh m = read(stl);
  Box3f b;
  for (const Vec3f& p : m.vertices) b.add(p);
  EXPECT_NEAR(b.hi.y - b.lo.y, 40.0, 1.0);  // millimetres, within a few voxels
  EXPECT_FALSE(std::filesystem::exists(dir_->path() / "f26_print.stl.source.ply"));
  const Outcome no_skin = run("print " + q(bank_) + " -o " + q(stl) + " --height 40mm");
  EXPECT_NE(no_skin.code, 0);
  EXPECT_NE(no_skin.out.find("--skin"), std::string::npos) << no_skin.out;
}

TEST_F(Pipeline, CylindricalRefinementFitsTheFaceToo) {
  const auto base = dir_->path() / "m56_cyl.ply";
  const Outcome r =
      run("fit " + q(testing::data_path("facefuns/m56.ply")) + " --projection cylindrical -o " + q(base));
  ASSERT_EQ(r.code, 0) << r.out;
  // "fit RMS <x> / max <y> of the scan diagonal; refined <n>, kept <k>"
  const auto at = r.out.find("fit RMS ");
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_LT(std::stod(r.out.substr(at + 8)), 0.01) << r.out;
  const auto refined = r.out.find("refined ");
  ASSERT_NE(refined, std::string::npos);
  EXPECT_GT(std::stoi(r.out.substr(refined + 8)), 1500) << r.out;  // of 1833 base vertices
}

TEST(Cli, BadInputGivesAClearErrorAndNonZeroExit) {
  testing::TempDir dir;
  const auto junk = dir / "junk.ply";
  std::ofstream(junk) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n";
  const Outcome r = run("add " + q(dir / "b.h5") + " " + q(junk));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("junk.ply"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "b.h5")) << "a failed first add must not leave a bank behind";
  const Outcome missing = run("reconstitute " + q(dir / "none.h5") + " --skin x -o " + q(dir / "o.ply"));
  EXPECT_NE(missing.code, 0);
  const auto notbank = dir / "not.h5";
  std::ofstream(notbank) << "this is not HDF5";
  const Outcome nb = run("list " + q(notbank));
  EXPECT_EQ(nb.code, 1);
  EXPECT_NE(nb.out.find("not.h5"), std::string::npos) << nb.out;
  const Outcome help = run("reconstitute --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--exaggerate"), std::string::npos);
}

}  // namespace
}  // namespace skinbank
