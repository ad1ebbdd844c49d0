// The generators on real files: a facefuns face degraded as degrade_scan does, and dense PLY output
// written through the streaming writer as make_dense does.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "benchmarks/dense_scan.h"
#include "benchmarks/scan_degradation.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/test_data.h"

namespace skinbank::bench {
namespace {

using skinbank::testing::file_bytes;

void write_dense(const DenseScanGenerator& g, const std::filesystem::path& path) {
  const auto writer = stream::MeshWriter::open(path, g.vertex_count(), g.triangle_count());
  g.generate_vertices([&](std::span<const Vec3f> c) { writer->write_vertices(c); });
  g.generate_triangles([&](std::span<const Tri> c) { writer->write_triangles(c); });
  writer->finish();
}

TEST(DegradeScanFile, FacefunsFaceGetsTargetCountHolesAndSameResultTwice) {
  const Mesh clean = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  ASSERT_EQ(clean.faces.size(), 59697u);
  const DegradeOptions o;  // defaults: 20,000 triangles, 4 holes
  const DegradedScan a = degrade_scan(clean, o);
  EXPECT_NEAR(double(a.mesh.faces.size()), 20000.0, 2000.0);
  EXPECT_EQ(a.report.holes.size(), std::size_t(o.holes));
  EXPECT_EQ(count_boundary_loops(a.mesh), count_boundary_loops(clean) + a.report.holes.size());
  const DegradedScan b = degrade_scan(clean, o);
  EXPECT_EQ(a.mesh.vertices, b.mesh.vertices);
  EXPECT_EQ(a.mesh.faces, b.mesh.faces);

  // Written and read back: the PLY holds exactly the degraded mesh.
  testing::TempDir dir;
  stream::write_mesh(dir / "low.ply", a.mesh);
  const Mesh back = stream::read_mesh(dir / "low.ply");
  EXPECT_EQ(back.vertices, a.mesh.vertices);
  EXPECT_EQ(back.faces, a.mesh.faces);
}

TEST(DenseScanFile, SameBytesTwiceAndReadsBackWithTheRightCounts) {
  Mesh face = stream::read_mesh(testing::data_path("canonical_face_model.obj"));
  DenseOptions o;
  o.levels = 2;
  o.chunk = 1000;
  const DenseScanGenerator g(std::move(face), o);
  testing::TempDir dir;
  write_dense(g, dir / "a.ply");
  write_dense(g, dir / "b.ply");
  const std::string a = file_bytes(dir / "a.ply");
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, file_bytes(dir / "b.ply"));
  const Mesh back = stream::read_mesh(dir / "a.ply");
  EXPECT_EQ(back.vertices.size(), g.vertex_count());
  EXPECT_EQ(back.faces.size(), g.triangle_count());
  EXPECT_EQ(back.faces.size(), 898u * 16u);
}

}  // namespace
}  // namespace skinbank::bench
