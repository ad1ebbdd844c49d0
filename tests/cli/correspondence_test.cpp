// The automatic correspondence end to end: non-faces are refused and leave the bank as it was, the
// landmarks used are kept with the subject and round-trip through MeshLab PickedPoints, and a subject
// stored past a failed check is flagged.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

#include "stream/landmarks.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"
#include "tests/common/test_meshes.h"

namespace skinbank {
namespace {

using testing::q;
using testing::run;

std::string bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Correspondence : public ::testing::Test {
 protected:
  testing::TempDir dir_;
  std::filesystem::path bank_ = dir_ / "bank.h5";
};

TEST_F(Correspondence, NonFacesAreRefusedAndLeaveTheBankByteForByte) {
  ASSERT_EQ(run("add " + q(bank_) + " " + q(testing::data_path("facefuns/f26.ply")) + " --id f26").code, 0);
  const std::string before = bytes(bank_);

  const Mesh ball = testing::sphere(5, 90);
  stream::write_mesh(dir_ / "sphere.ply", ball);
  stream::write_mesh(dir_ / "plane.ply", testing::plane(60, 3));
  // igea with its face cut away: every triangle in the front third of the head's depth removed.
  Mesh head = stream::read_mesh(testing::data_path("igea.ply"));
  float z0 = INFINITY, z1 = -INFINITY;
  for (const Vec3f& v : head.vertices) {
    z0 = std::min(z0, v.z);
    z1 = std::max(z1, v.z);
  }
  std::vector<Tri> kept;
  for (const Tri& t : head.faces)
    if ((head.vertices[t[0]].z + head.vertices[t[1]].z + head.vertices[t[2]].z) / 3 < z1 - (z1 - z0) / 3)
      kept.push_back(t);
  head.faces = kept;
  stream::write_mesh(dir_ / "faceless.ply", head);

  for (const std::filesystem::path& scan : {testing::data_path("stanford-bunny.obj"), dir_ / "sphere.ply",
                                            dir_ / "plane.ply", dir_ / "faceless.ply"}) {
    const testing::Outcome r = run("add " + q(bank_) + " " + q(scan) + " --id x");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_EQ(r.out.rfind("skinbank add: " + scan.string() + ": ", 0), 0u) << r.out;
    EXPECT_NE(r.out.find("--landmarks"), std::string::npos) << "the message says what to do: " << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_TRUE(bytes(bank_) == before) << scan;
  }
  // fit refuses the same way, and writes nothing.
  const testing::Outcome fit =
      run("fit " + q(testing::data_path("stanford-bunny.obj")) + " -o " + q(dir_ / "b.ply"));
  EXPECT_EQ(fit.code, 1) << fit.out;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "b.ply"));
}

TEST_F(Correspondence, LandmarksAreKeptWithTheSubjectAndRoundTripThroughPickedPoints) {
  const auto f26 = testing::data_path("facefuns/f26.ply");
  const testing::Outcome a =
      run("add " + q(bank_) + " " + q(f26) + " --id f26 --landmarks-out " + q(dir_ / "f26.pp"));
  ASSERT_EQ(a.code, 0) << a.out;
  EXPECT_NE(a.out.find("landmarks: image"), std::string::npos) << a.out;
  const std::vector<stream::NamedPoint> written = stream::read_landmarks(dir_ / "f26.pp");
  const testing::Outcome names = run("landmarks");
  ASSERT_EQ(names.code, 0) << names.out;
  EXPECT_EQ(std::size_t(std::count(names.out.begin(), names.out.end(), '\n')), written.size());

  const auto info = nlohmann::json::parse(run("info " + q(bank_) + " f26 --json").out);
  EXPECT_EQ(info["landmark_method"], "image");
  EXPECT_GE(info["fit_quality"].get<double>(), 0.5);
  EXPECT_GT(info["detection_score"].get<double>(), 0);
  EXPECT_FALSE(info["forced"].get<bool>());
  ASSERT_EQ(info["landmarks"].size(), written.size());
  for (const stream::NamedPoint& p : written) {
    const auto& stored = info["landmarks"][p.name];
    EXPECT_EQ(stored[0].get<float>(), p.position.x) << p.name;
    EXPECT_EQ(stored[2].get<float>(), p.position.z) << p.name;
  }
  // The .pp file read back fits the same face from the same points.
  const testing::Outcome b =
      run("add " + q(bank_) + " " + q(f26) + " --id again --landmarks " + q(dir_ / "f26.pp"));
  ASSERT_EQ(b.code, 0) << b.out;
  const auto again = nlohmann::json::parse(run("info " + q(bank_) + " again --json").out);
  EXPECT_EQ(again["landmark_method"], "file");
  EXPECT_EQ(again["landmarks"], info["landmarks"]);
  EXPECT_NEAR(again["fit_rms"].get<double>(), info["fit_rms"].get<double>(), 1e-9);

  // A name the template does not have is refused, and the message lists the names.
  std::ofstream(dir_ / "bad.csv") << "name,x,y,z\nnose_tipp,0,0,0\n";
  const testing::Outcome bad =
      run("add " + q(bank_) + " " + q(f26) + " --id bad --landmarks " + q(dir_ / "bad.csv"));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("'nose_tipp'"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find("nose_tip, "), std::string::npos) << bad.out;
}

TEST_F(Correspondence, WrongLandmarksFailTheCheckAndForcedSubjectsAreFlagged) {
  const auto f26 = testing::data_path("facefuns/f26.ply");
  ASSERT_EQ(run("add " + q(bank_) + " " + q(f26) + " --id f26 --landmarks-out " + q(dir_ / "f26.csv")).code,
            0);
  // Left and right swapped on every pair: a similarity cannot absorb a mirror.
  std::vector<stream::NamedPoint> points = stream::read_landmarks(dir_ / "f26.csv");
  for (stream::NamedPoint& p : points) {
    for (auto [a, b] : {std::pair{"_right", "_left"}, std::pair{"_left", "_right"}})
      if (const auto at = p.name.find(a);
          at != std::string::npos && at + std::string(a).size() == p.name.size()) {
        p.name = p.name.substr(0, at) + b;
        break;
      }
  }
  stream::write_landmarks(dir_ / "mirrored.csv", points);
  const std::string before = bytes(bank_);
  const testing::Outcome r =
      run("add " + q(bank_) + " " + q(f26) + " --id m --landmarks " + q(dir_ / "mirrored.csv"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("not trustworthy"), std::string::npos) << r.out;
  EXPECT_TRUE(bytes(bank_) == before);

  const testing::Outcome forced =
      run("add " + q(bank_) + " " + q(f26) + " --id m --force --landmarks " + q(dir_ / "mirrored.csv"));
  ASSERT_EQ(forced.code, 0) << forced.out;
  EXPECT_NE(forced.out.find("FORCED"), std::string::npos) << forced.out;
  const testing::Outcome list = run("list " + q(bank_));
  EXPECT_NE(list.out.find("forced"), std::string::npos) << list.out;
  const testing::Outcome verify = run("verify " + q(bank_) + " --json");
  ASSERT_EQ(verify.code, 0) << verify.out;
  EXPECT_EQ(nlohmann::json::parse(verify.out)["forced"], nlohmann::json::array({"m"}));
}

TEST_F(Correspondence, AForcedFitWithoutAFaceIsStoredWithQualityZero) {
  // One triangle: no face in any picture, so --force fits by ICP; the base's vertices near the
  // triangle's plane "lie on the scan", a coverage of most of the base that says nothing of a face.
  const auto tri = dir_ / "triangle.ply";
  std::ofstream(tri) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                        "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                        "end_header\n-100 -100 0\n100 -100 0\n0 100 0\n3 0 1 2\n";
  const testing::Outcome r = run("add " + q(bank_) + " " + q(tri) + " --id tri --force --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const testing::Outcome info = run("info " + q(bank_) + " tri --json");
  ASSERT_EQ(info.code, 0) << info.out;
  const nlohmann::json j = nlohmann::json::parse(info.out);
  EXPECT_EQ(j.at("landmark_method"), "icp") << info.out;
  EXPECT_EQ(j.at("fit_quality"), 0.0) << info.out;
  EXPECT_EQ(j.at("forced"), true) << info.out;
}

}  // namespace
}  // namespace skinbank
