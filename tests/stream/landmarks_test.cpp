#include "stream/landmarks.h"

#include <fstream>

#include "stream/ibug68.h"
#include "tests/common/test_data.h"
#include "tests/stream/mesh_test_util.h"

namespace skinbank::testing {
namespace {

using stream::NamedPoint;

TEST(Landmarks, CanonicalTemplateCsvHasFortyNamedVertices) {
  const auto lm = stream::read_template_landmarks(data_path("canonical_face_landmarks.csv"));
  ASSERT_EQ(lm.size(), 40u);
  EXPECT_EQ(lm[0].name, "forehead_top");
  EXPECT_EQ(lm[0].vertex, 10u);
  EXPECT_EQ(lm[3].name, "nose_tip");
  EXPECT_EQ(lm[3].vertex, 4u);
  for (const auto& l : lm) EXPECT_LT(l.vertex, 468u) << l.name;
}

TEST(Landmarks, TemplateCsvErrorsNameFileAndLine) {
  TempDir dir;
  const auto p = dir / "t.csv";
  write_bytes(p, "name,vertex\na,1\na,2\n");
  EXPECT_NE(expect_format_error([&] { stream::read_template_landmarks(p); }, p).find("line 3"),
            std::string::npos);
  write_bytes(p, "# c\na,-1\n");
  EXPECT_NE(expect_format_error([&] { stream::read_template_landmarks(p); }, p).find("line 2"),
            std::string::npos);
  write_bytes(p, "a,1,2\n");
  expect_format_error([&] { stream::read_template_landmarks(p); }, p);
  write_bytes(p, "a\n");
  expect_format_error([&] { stream::read_template_landmarks(p); }, p);
  write_bytes(p, "a,x1\n");
  expect_format_error([&] { stream::read_template_landmarks(p); }, p);
  write_bytes(p, ",3\n");
  expect_format_error([&] { stream::read_template_landmarks(p); }, p);
  expect_format_error([&] { stream::read_template_landmarks(dir / "missing.csv"); }, dir / "missing.csv");
}

TEST(Landmarks, ScanCsvWithAndWithoutHeader) {
  TempDir dir;
  write_bytes(dir / "a.csv", "# scan landmarks\nname,x,y,z\nnose_tip, 1.5,-2,3e-2\r\nchin,0,0,0\n\n");
  write_bytes(dir / "b.csv", "nose_tip,1.5,-2,0.03\nchin,0,0,0");
  for (const char* f : {"a.csv", "b.csv"}) {
    const auto lm = stream::read_landmarks(dir / f);
    ASSERT_EQ(lm.size(), 2u) << f;
    EXPECT_EQ(lm[0].name, "nose_tip");
    EXPECT_EQ(lm[0].position, (Vec3f{1.5f, -2.f, 0.03f}));
    EXPECT_EQ(lm[1].name, "chin");
  }
}

TEST(Landmarks, ScanCsvWithAByteOrderMarkAndQuotedFieldsAsSpreadsheetsWriteThem) {
  TempDir dir;
  const auto p = dir / "s.csv";
  write_bytes(
      p, "\xEF\xBB\xBF\"name\",\"x\",\"y\",\"z\"\r\n\"nose_tip\",1,2,3\r\n\"say \"\"hi\"\"\",\"4\",5,6\r\n");
  const auto lm = stream::read_landmarks(p);
  ASSERT_EQ(lm.size(), 2u);
  EXPECT_EQ(lm[0].name, "nose_tip");
  EXPECT_EQ(lm[0].position.z, 3.f);
  EXPECT_EQ(lm[1].name, "say \"hi\"");
  EXPECT_EQ(lm[1].position.x, 4.f);
  write_bytes(p,
              "\xEF\xBB\xBF"
              "chin,4\n");
  EXPECT_EQ(stream::read_template_landmarks(p).at(0).name, "chin");
}

TEST(Landmarks, ScanCsvRejectsNanDuplicatesAndMissingFields) {
  TempDir dir;
  const auto p = dir / "bad.csv";
  for (const char* text : {"a,1,2,nan\n", "a,1,2,inf\n", "a,1,2,1e99\n", "a,1,2,3\na,4,5,6\n", "a,1,2\n",
                           "a,1,,3\n", "a,1,2,3,4\n", ",1,2,3\n", "a,1,2,3x\n"}) {
    SCOPED_TRACE(text);
    write_bytes(p, text);
    expect_format_error([&] { stream::read_landmarks(p); }, p);
  }
}

TEST(Landmarks, PickedPointsAttributesInAnyOrderAndInactiveSkipped) {
  TempDir dir;
  write_bytes(
      dir / "s.pp",
      "<!DOCTYPE PickedPoints>\n<PickedPoints>\n <DocumentData>\n  <DataFileName name=\"scan.ply\"/>\n"
      " </DocumentData>\n <!-- <point x=\"9\" y=\"9\" z=\"9\" name=\"commented\"/> -->\n"
      " <point x=\"1.5\" y=\"2\" z=\"-3\" active=\"1\" name=\"nose_tip\"/>\n"
      " <point name='chin &amp; jaw' active = \"1\"\n    z=\"0.25\" y=\"0\" x=\"-1e-3\" />\n"
      " <point active=\"0\" x=\"0\" y=\"0\" z=\"0\" name=\"off\"/>\n"
      " <point x=\"4\" y=\"5\" z=\"6\" name=\"no_active\"></point>\n"
      "</PickedPoints>\n");
  const auto lm = stream::read_landmarks(dir / "s.pp");
  ASSERT_EQ(lm.size(), 3u);
  EXPECT_EQ(lm[0].name, "nose_tip");
  EXPECT_EQ(lm[0].position, (Vec3f{1.5f, 2.f, -3.f}));
  EXPECT_EQ(lm[1].name, "chin & jaw");
  EXPECT_EQ(lm[1].position, (Vec3f{-1e-3f, 0.f, 0.25f}));
  EXPECT_EQ(lm[2].name, "no_active");
}

TEST(Landmarks, PickedPointsErrors) {
  TempDir dir;
  const auto p = dir / "bad.pp";
  for (const char* text :
       {"<point x=\"1\" y=\"2\" name=\"a\"/>", "<point x=\"1\" y=\"2\" z=\"nan\" name=\"a\"/>",
        "<point x=\"1\" y=\"2\" z=\"3\" name=\"a\"/><point x=\"1\" y=\"2\" z=\"3\" name=\"a\"/>",
        "<point x=1 y=\"2\" z=\"3\" name=\"a\"/>", "<point x=\"1\" y=\"2\" z=\"3\" name=\"a",
        "<point x=\"1\" y=\"2\" z=\"3\"", "<!-- <point"}) {
    SCOPED_TRACE(text);
    write_bytes(p, text);
    expect_format_error([&] { stream::read_landmarks(p); }, p);
  }
}

TEST(Landmarks, CsvWriterRoundTripsExactly) {
  TempDir dir;
  const std::vector<NamedPoint> pts = {{"a", {0.1f, -2.5e-7f, 3.14159274f}}, {"b b", {1e30f, -0.f, 7.f}}};
  stream::write_landmarks_csv(dir / "o.csv", pts);
  EXPECT_FALSE(std::filesystem::exists(dir / "o.csv.partial"));
  const auto back = stream::read_landmarks(dir / "o.csv");
  ASSERT_EQ(back.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(back[i].name, pts[i].name);
    EXPECT_EQ(back[i].position, pts[i].position);
  }
  EXPECT_THROW(stream::write_landmarks_csv(dir / "x.csv", {{"a,b", {}}}), InvalidInput);
  EXPECT_THROW(stream::write_landmarks_csv(dir / "x.csv", {{"a", {}}, {"a", {}}}), InvalidInput);
  EXPECT_THROW(stream::write_landmarks_csv(dir / "x.csv", {{"a", {NAN, 0, 0}}}), InvalidInput);
}

TEST(Ibug68, VertexIndicesAsIctFaceKitGivesThem) {
  const auto ibug = stream::read_ibug68(data_path("ict-facekit/landmarks_68.csv"));
  ASSERT_TRUE(ibug.has_value());
  EXPECT_TRUE(ibug->by_vertex);
  EXPECT_EQ(ibug->vertices[0], 1225u);  // the file's first row, "0,1225"
  EXPECT_EQ(ibug->vertices[3], 367u);
  // The template's named feature points are not an iBUG-68 file.
  EXPECT_FALSE(stream::read_ibug68(data_path("canonical_face_landmarks.csv")).has_value());
}

TEST(Ibug68, NamedOrNumberedPositionsInCsvAndPickedPoints) {
  TempDir dir;
  std::vector<NamedPoint> points;
  for (int i = 67; i >= 0; --i)
    points.push_back({"ibug_" + std::to_string(i), {float(i), 0.5f * float(i), -1.f}});
  stream::write_landmarks_csv(dir / "named.csv", points);
  stream::write_picked_points(dir / "named.pp", points);
  {
    std::ofstream out(dir / "numbered.csv");
    out << "point,x,y,z\n";
    for (int i = 0; i < 68; ++i) out << i << "," << i << "," << 0.5f * float(i) << ",-1\n";
  }
  for (const char* file : {"named.csv", "named.pp", "numbered.csv"}) {
    SCOPED_TRACE(file);
    const auto ibug = stream::read_ibug68(dir / file);
    ASSERT_TRUE(ibug.has_value());
    EXPECT_FALSE(ibug->by_vertex);
    for (int i = 0; i < 68; ++i)
      EXPECT_EQ(ibug->positions[std::size_t(i)], (Vec3f{float(i), 0.5f * float(i), -1.f}));
  }
}

TEST(Ibug68, NumberedFilesThatAreNotSixtyEightPointsNumberedFromZeroAreRefused) {
  TempDir dir;
  const auto p = dir / "bad.csv";
  const auto rows = [](int from, int to, const char* rest) {
    std::string text = "point,vertex\n";
    for (int i = from; i <= to; ++i) text += std::to_string(i) + rest + "\n";
    return text;
  };
  for (const std::string& text :
       {rows(1, 68, ",5"), rows(0, 66, ",5"), rows(0, 67, ",5") + "3,5\n", rows(0, 66, ",5") + "67,1,2,3\n",
        rows(0, 66, ",5") + "67,-4\n", rows(0, 66, ",1,2,3") + "67,1,nan,3\n"}) {
    SCOPED_TRACE(text.substr(text.size() - 12));
    write_bytes(p, text);
    expect_format_error([&] { stream::read_ibug68(p); }, p);
  }
  write_bytes(p, rows(1, 68, ",5"));
  EXPECT_NE(expect_format_error([&] { stream::read_ibug68(p); }, p).find("0-67"), std::string::npos);
}

TEST(Ibug68, EveryTruncationOfAFileIsReadOrRefusedByName) {
  TempDir dir;
  const std::string whole = file_bytes(data_path("ict-facekit/landmarks_68.csv"));
  const auto p = dir / "cut.csv";
  for (std::size_t n = 0; n < whole.size(); ++n) {
    write_bytes(p, whole.substr(0, n));
    try {
      const auto ibug = stream::read_ibug68(p);
      // Only a cut that leaves all 68 rows (inside the last number) reads, and then as 68 points.
      if (ibug) {
        EXPECT_GT(n, whole.rfind('\n', whole.size() - 2)) << n;
      }
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace skinbank::testing
