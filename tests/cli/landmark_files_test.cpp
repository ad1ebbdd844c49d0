// Landmarks as files through the skinbank command: iBUG-68 files (ICT-FaceKit's vertex indices, or
// positions) fit as the feature points their 68 points give; `landmarks SCAN -o` writes what the
// automatic landmarks find, `landmarks BANK --subject` exports what a subject was fitted with, in its
// scan frame or the normalized frame; render draws them in the frame of the picture and refuses points
// of another frame.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>

#include "store/bank.h"
#include "stream/ibug68.h"
#include "stream/landmarks.h"
#include "stream/mesh_reader.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

const stream::NamedPoint* find(const std::vector<stream::NamedPoint>& points, const std::string& name) {
  for (const stream::NamedPoint& p : points)
    if (p.name == name) return &p;
  return nullptr;
}

TEST(LandmarkFiles, AnIbug68FileOfVertexIndicesOrPositionsFitsAsTheFeaturePointsItsPointsGive) {
  testing::TempDir dir;
  const auto scan = testing::data_path("ict-facekit/identity000.obj");
  const auto ibug = testing::data_path("ict-facekit/landmarks_68.csv");
  const Outcome by_vertex = run("fit " + q(scan) + " --landmarks " + q(ibug) + " --landmarks-out " +
                                q(dir / "used.csv") + " -o " + q(dir / "base.ply"));
  ASSERT_EQ(by_vertex.code, 0) << by_vertex.out;
  EXPECT_NE(by_vertex.out.find("landmarks: file"), std::string::npos) << by_vertex.out;
  const std::vector<stream::NamedPoint> used = stream::read_landmarks(dir / "used.csv");
  // dlib's numbering: 30 the nose tip, 21 and 22 the brows' inner ends, 37-38 the right upper lid,
  // 54 the left mouth corner.
  const Mesh mesh = stream::read_mesh(scan);
  const std::array<std::uint32_t, 68> index = stream::read_ibug68(ibug)->vertices;
  const auto at = [&](int i) { return mesh.vertices[index[std::size_t(i)]]; };
  for (const auto& [name, first, second] :
       {std::tuple{"nose_tip", 30, 30}, std::tuple{"glabella", 21, 22}, std::tuple{"eye_upper_right", 37, 38},
        std::tuple{"mouth_corner_left", 54, 54}}) {
    const stream::NamedPoint* p = find(used, name);
    ASSERT_NE(p, nullptr) << name;
    EXPECT_EQ(p->position, (at(first) + at(second)) * 0.5f) << name;
  }
  // The same points as positions, numbered with a prefix, fit the same way.
  {
    std::ofstream out(dir / "positions.csv");
    out.precision(9);
    out << "point,x,y,z\n";
    for (int i = 0; i < 68; ++i)
      out << "ibug" << i << "," << at(i).x << "," << at(i).y << "," << at(i).z << "\n";
  }
  const Outcome by_position = run("fit " + q(scan) + " --landmarks " + q(dir / "positions.csv") +
                                  " --landmarks-out " + q(dir / "used2.csv") + " -o " + q(dir / "base2.ply"));
  ASSERT_EQ(by_position.code, 0) << by_position.out;
  const std::vector<stream::NamedPoint> used2 = stream::read_landmarks(dir / "used2.csv");
  ASSERT_EQ(used2.size(), used.size());
  for (std::size_t i = 0; i < used.size(); ++i)
    EXPECT_EQ(used2[i].position, used[i].position) << used[i].name;
  // Numbered from 1: refused, not fitted one point off.
  {
    std::ofstream out(dir / "one_based.csv");
    out << "point,vertex\n";
    for (int i = 1; i <= 68; ++i) out << i << "," << index[std::size_t(i - 1)] << "\n";
  }
  const Outcome shifted =
      run("fit " + q(scan) + " --landmarks " + q(dir / "one_based.csv") + " -o " + q(dir / "base3.ply"));
  EXPECT_EQ(shifted.code, 1) << shifted.out;
  EXPECT_NE(shifted.out.find("one_based.csv:"), std::string::npos) << shifted.out;
  EXPECT_NE(shifted.out.find("0-67"), std::string::npos) << shifted.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "base3.ply"));
  // A vertex index beyond the scan's vertices is named.
  {
    std::ofstream out(dir / "far.csv");
    for (int i = 0; i < 68; ++i) out << i << "," << (i == 5 ? 26719 : index[std::size_t(i)]) << "\n";
  }
  const Outcome far =
      run("fit " + q(scan) + " --landmarks " + q(dir / "far.csv") + " -o " + q(dir / "b.ply"));
  EXPECT_EQ(far.code, 1);
  EXPECT_NE(far.out.find("point 5 names vertex 26719"), std::string::npos) << far.out;
  // render draws the 68 points of the file, by vertex, on the mesh.
  const Outcome drawn =
      run("render " + q(scan) + " --landmarks " + q(ibug) + " --size 200 -o " + q(dir / "p.png"));
  EXPECT_EQ(drawn.code, 0) << drawn.out;
}

TEST(LandmarkFiles, FoundExportedAndDrawnInTheFrameOfThePicture) {
  testing::TempDir dir;
  const auto f26 = testing::data_path("facefuns/f26.ply");
  const Outcome usage = run("landmarks " + q(f26));
  EXPECT_EQ(usage.code, 2) << usage.out;
  const Outcome found = run("landmarks " + q(f26) + " -o " + q(dir / "f26.pp"));
  ASSERT_EQ(found.code, 0) << found.out;
  EXPECT_NE(found.out.find("landmarks: image"), std::string::npos) << found.out;
  const std::vector<stream::NamedPoint> points = stream::read_landmarks(dir / "f26.pp");
  EXPECT_EQ(points.size(), 40u);

  const auto bank = dir / "bank.h5";
  ASSERT_EQ(run("add " + q(bank) + " " + q(f26)).code,
            0);  // automatic landmarks: the 68 image points kept too
  // Exported as stored: the points the subject was fitted with, bit for bit.
  const Outcome exported = run("landmarks " + q(bank) + " --subject f26 -o " + q(dir / "scan.csv"));
  ASSERT_EQ(exported.code, 0) << exported.out;
  const std::vector<stream::NamedPoint> stored = stream::read_landmarks(dir / "scan.csv");
  const auto info = nlohmann::json::parse(run("info " + q(bank) + " f26 --json").out);
  ASSERT_EQ(stored.size(), info["landmarks"].size());
  for (const stream::NamedPoint& p : stored)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(p.position[k], info["landmarks"][p.name][k].get<float>()) << p.name;
  // In the normalized frame: to_scan undone.
  ASSERT_EQ(run("landmarks " + q(bank) + " --subject f26 --frame normalized -o " + q(dir / "n.csv")).code, 0);
  const double s = info["to_scan"]["scale"];
  const auto& r = info["to_scan"]["rotation"];
  const auto& t = info["to_scan"]["translation"];
  const std::vector<stream::NamedPoint> normalized = stream::read_landmarks(dir / "n.csv");
  ASSERT_EQ(normalized.size(), stored.size());
  for (std::size_t i = 0; i < stored.size(); ++i) {
    const Vec3f& n = normalized[i].position;
    for (int row = 0; row < 3; ++row) {
      const double scan =
          s * (double(r[row][0]) * n.x + double(r[row][1]) * n.y + double(r[row][2]) * n.z) + double(t[row]);
      EXPECT_NEAR(scan, stored[i].position[row], 1e-3) << stored[i].name;
    }
  }
  // Printed without -o.
  const Outcome printed = run("landmarks " + q(bank) + " --subject f26");
  EXPECT_EQ(std::count(printed.out.begin(), printed.out.end(), '\n'), 41) << printed.out;

  // render: the subject's frame accepts its scan-frame points and refuses the normalized ones.
  const std::string picture = " --subject f26 --what base --size 200 -o " + q(dir / "p.png");
  EXPECT_EQ(run("render " + q(bank) + picture + " --landmarks " + q(dir / "scan.csv")).code, 0);
  EXPECT_EQ(run("render " + q(bank) + picture + " --stored-landmarks").code, 0);
  const Outcome other = run("render " + q(bank) + picture + " --landmarks " + q(dir / "n.csv"));
  EXPECT_EQ(other.code, 1) << other.out;
  EXPECT_NE(other.out.find("n.csv: the landmarks are not in the scan frame of subject 'f26'"),
            std::string::npos)
      << other.out;
  EXPECT_NE(other.out.find("normalized frame"), std::string::npos) << other.out;
  EXPECT_NE(run("render " + q(f26) + " --stored-landmarks -o " + q(dir / "m.png")).code, 0);
  // An iBUG-68 file is checked against the 68 points found in the subject's pictures, by number.
  const store::LandmarkRecord record = store::Bank::open(bank, store::OpenMode::ReadOnly).landmarks("f26");
  ASSERT_EQ(record.image_points.size(), 68u);
  std::vector<stream::NamedPoint> ibug_scan, ibug_normalized;
  for (std::size_t i = 0; i < 68; ++i) {
    const Vec3f p = record.image_points[i];
    ibug_scan.push_back({std::to_string(i), p});
    Vec3f n;  // the inverse of to_scan: R^T (p - t) / s
    for (int col = 0; col < 3; ++col) {
      double v = 0;
      for (int row = 0; row < 3; ++row) v += double(r[row][col]) * (double(p[row]) - double(t[row]));
      n[col] = float(v / s);
    }
    ibug_normalized.push_back({std::to_string(i), n});
  }
  stream::write_landmarks_csv(dir / "ibug_scan.csv", ibug_scan);
  stream::write_landmarks_csv(dir / "ibug_normalized.csv", ibug_normalized);
  EXPECT_EQ(run("render " + q(bank) + picture + " --landmarks " + q(dir / "ibug_scan.csv")).code, 0);
  const Outcome ibug_other =
      run("render " + q(bank) + picture + " --landmarks " + q(dir / "ibug_normalized.csv"));
  EXPECT_EQ(ibug_other.code, 1) << ibug_other.out;
  EXPECT_NE(ibug_other.out.find("normalized frame"), std::string::npos) << ibug_other.out;
}

}  // namespace
}  // namespace skinbank
