// stream/scan_extent.h: a vertex far outside the rest of a scan is named; real scans pass.
#include "stream/scan_extent.h"

#include <gtest/gtest.h>

#include <vector>

#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"
#include "tests/stream/mesh_test_util.h"

namespace skinbank::stream {
namespace {

using skinbank::testing::TempDir;

//! Runs the extent check over a mesh file the way the fit's bounds pass does.
void check_file(const std::filesystem::path& path) {
  auto reader = MeshReader::open(path);
  ScanExtent extent(reader->info().vertex_count);
  Box3f box;
  std::vector<Vec3f> buf(1000);
  while (const std::size_t n = reader->read_vertices(buf)) {
    for (std::size_t i = 0; i < n; ++i) box.add(buf[i]);
    extent.add(std::span<const Vec3f>(buf.data(), n));
  }
  extent.check(box, *reader);
}

std::string ascii_ply(const std::vector<Vec3f>& v) {
  std::string s = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(v.size()) +
                  "\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
                  "property list uchar int vertex_indices\nend_header\n";
  for (const Vec3f& p : v)
    s += std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + "\n";
  return s + "3 0 1 2\n";
}

TEST(ScanExtent, TheSharedScansPass) {
  for (const char* name :
       {"igea.ply", "facefuns/f26.ply", "facefuns/m66.ply", "stanford-bunny.obj", "canonical_face_model.obj"})
    EXPECT_NO_THROW(check_file(skinbank::testing::data_path(name))) << name;
}

TEST(ScanExtent, AFarVertexIsNamedWithItsIndex) {
  TempDir dir;
  std::vector<Vec3f> grid;
  for (int i = 0; i < 40; ++i) grid.push_back({float(i % 7), float(i / 7), float(i % 3) * 0.1f});
  for (const float far : {1e10f, 1e20f, 3e38f, -500.f}) {
    std::vector<Vec3f> v = grid;
    v[23].y = far;
    skinbank::testing::write_bytes(dir / "s.ply", ascii_ply(v));
    try {
      check_file(dir / "s.ply");
      ADD_FAILURE() << far;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("s.ply: vertex 23 at ("), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("lies far outside the rest of the scan"), std::string::npos)
          << e.what();
    }
  }
  // Stray points a few diagonals out, and tiny scans, are not absurd.
  std::vector<Vec3f> v = grid;
  v[5] = {30, 20, 5};
  skinbank::testing::write_bytes(dir / "s.ply", ascii_ply(v));
  EXPECT_NO_THROW(check_file(dir / "s.ply"));
  skinbank::testing::write_bytes(dir / "t.ply", ascii_ply({{0, 0, 0}, {1, 0, 0}, {1e30f, 1, 0}}));
  EXPECT_NO_THROW(check_file(dir / "t.ply"));
}

TEST(ScanExtent, LandmarksFarFromTheMeshAreRefused) {
  Box3f box{{0, 0, 0}, {1, 1, 1}};
  EXPECT_NO_THROW(check_landmark_near("l.csv", "nose_tip", {0.5f, 1.3f, 0.5f}, box));
  try {
    check_landmark_near("l.csv", "nose_tip", {1e6f, 0, 0}, box);
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("l.csv: landmark 'nose_tip' at (1e+06, 0, 0) is far from the mesh"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace skinbank::stream
