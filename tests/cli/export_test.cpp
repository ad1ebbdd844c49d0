// skinbank export on a bank of the 13 real scans (igea and the 12 facefuns faces; the index bank of
// tests/cli/thirteen_scans.h, made once per ctest run for this and the sharded and MPI build tests):
// base models in one connectivity with their index, and a displacement map that reproduces the skin's
// offsets.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "compute/displacement_map.h"
#include "compute/similarity.h"
#include "pipeline/displacement.h"
#include "store/bank.h"
#include "stream/exr_image.h"
#include "stream/mesh_reader.h"
#include "stream/png_writer.h"
#include "tests/cli/thirteen_scans.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

// A bank in a temporary folder, made once per test program (ctest runs each test in its own).
class BankFixture : public ::testing::Test {
 protected:
  static void make_bank(const std::string& name,
                        const std::vector<std::pair<std::string, std::string>>& scans) {
    dir_ = new testing::TempDir;
    bank_ = dir_->path() / "bank.h5";
    ASSERT_TRUE(testing::shared_fixture(name, dir_->path(), [&](const std::filesystem::path& into) {
      return testing::add_scans(into / "bank.h5", scans);
    }));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static testing::TempDir* dir_;
  static std::filesystem::path bank_;
};
testing::TempDir* BankFixture::dir_ = nullptr;
std::filesystem::path BankFixture::bank_;

// The 13 real scans, in the index bank over two shards that the sharded build tests check against
// banks holding them all (export reads a subject through the index's link as from its own bank).
class Export : public BankFixture {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    bank_ = dir_->path() / "serial.h5";
    ASSERT_TRUE(testing::thirteen_scan_banks(dir_->path()));
  }
};

// Two faces, for what needs no more.
class ExportTwo : public BankFixture {
 protected:
  static void SetUpTestSuite() {
    make_bank("bank-f26-m26", {{"facefuns/f26.ply", "f26"}, {"facefuns/m26.ply", "m26"}});
  }
};

TEST_F(Export, BasesOf13SubjectsShareTheirFacesAndAreIndexed) {
  const auto out = dir_->path() / "bases";
  const Outcome r = run("export " + q(bank_) + " --bases -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  const std::vector<std::string> ids = bank.list();
  ASSERT_EQ(ids.size(), 13u);
  std::vector<Tri> faces;
  for (const std::string& id : ids) {
    const Mesh m = stream::read_mesh(out / (id + ".ply"));
    if (faces.empty()) faces = m.faces;
    EXPECT_EQ(m.faces, faces) << id;
    // The normalized frame: the stored base (scan frame) taken back by the subject's similarity.
    const std::vector<Vec3f> scan = bank.base_vertices(id);
    ASSERT_EQ(m.vertices.size(), scan.size());
    const store::Similarity s = bank.info(id).to_scan;
    SimilarityTransform t;
    t.scale = s.scale;
    t.rotation = s.rotation;
    t.translation = {s.translation[0], s.translation[1], s.translation[2]};
    for (std::size_t i = 0; i < scan.size(); i += 97)
      EXPECT_LT(norm(t.apply(m.vertices[i]) - scan[i]), 1e-5f * s.scale) << id << " vertex " << i;
  }
  EXPECT_GT(faces.size(), 0u);
  const auto index = nlohmann::json::parse(std::ifstream(out / "index.json"));
  ASSERT_EQ(index["subjects"].size(), 13u);
  EXPECT_EQ(index["subjects"][0]["id"], ids[0]);
  EXPECT_EQ(index["subjects"][0]["source_file"], bank.info(ids[0]).source_file);
  EXPECT_GT(index["subjects"][0]["landmarks"].size(), 5u);
  std::ifstream csv(out / "index.csv");
  std::string line;
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  EXPECT_EQ(lines, 14);  // header and 13 subjects
  EXPECT_TRUE(std::filesystem::exists(out / (ids[0] + "_landmarks.csv")));

  // The scan frame and a subset as OBJ.
  const auto scan_out = dir_->path() / "bases_scan";
  const Outcome s =
      run("export " + q(bank_) + " --bases --frame scan --format obj --subjects f26,igea -o " + q(scan_out));
  ASSERT_EQ(s.code, 0) << s.out;
  const Mesh f26 = stream::read_mesh(scan_out / "f26.obj");
  EXPECT_EQ(f26.faces, faces);
  EXPECT_EQ(f26.vertices.size(), bank.base_vertices("f26").size());
  EXPECT_LT(norm(f26.vertices[10] - bank.base_vertices("f26")[10]), 1e-4f);
  EXPECT_FALSE(std::filesystem::exists(scan_out / "m26.obj"));
  const Outcome missing = run("export " + q(bank_) + " --bases --subjects nobody -o " + q(scan_out));
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.out.find("nobody"), std::string::npos) << missing.out;
}

TEST_F(ExportTwo, ADisplacementMapGivesBackTheSkinOffsets) {
  const auto png = dir_->path() / "f26.png";
  const Outcome r = run("export " + q(bank_) + " --subject f26 --displacement-map 1024 -o " + q(png));
  ASSERT_EQ(r.code, 0) << r.out;
  const stream::Gray16Image image = stream::read_png_gray16(png);
  ASSERT_EQ(image.width, 1024u);
  const auto sidecar = nlohmann::json::parse(std::ifstream(dir_->path() / "f26.png.json"));
  bool found = false;
  for (const auto& [key, text] : image.texts)
    if (key == "skinbank") {
      found = true;
      EXPECT_EQ(nlohmann::json::parse(text)["scale"], sidecar["scale"]);
    }
  EXPECT_TRUE(found);
  QuantizedMap qmap;
  qmap.size = image.width;
  qmap.values = image.gray;
  qmap.offset = sidecar["offset"];
  qmap.scale = sidecar["scale"];
  const DisplacementMap map = dequantize(qmap);
  // Sampled at each mapped vertex's foot, the map gives its offset back to within the relief a texel
  // smooths away: much less than the offsets themselves (a flipped or shifted map would not).
  const store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  const pipeline::SkinTexture skin =
      pipeline::read_skin_texture(bank, "f26",
                                  pipeline::bank_template_texcoords(
                                      bank.read_template(), testing::data_path("canonical_face_model.obj")));
  double err = 0, size = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < skin.tuples.size(); ++i) {
    if (!skin.tuples[i].mapped()) continue;
    const double dm = map.sample(skin.uv[i][0], skin.uv[i][1]);
    err += (dm - skin.d[i]) * (dm - skin.d[i]);
    size += double(skin.d[i]) * skin.d[i];
    ++n;
  }
  ASSERT_GT(n, 10000u);
  EXPECT_LT(std::sqrt(err / n), 0.2 * std::sqrt(size / n))
      << std::sqrt(err / n) << " of " << std::sqrt(size / n);
  // The OpenEXR map holds the same offsets at full precision (within a 16-bit step of the PNG's).
  const auto exr = dir_->path() / "f26.exr";
  const Outcome e = run("export " + q(bank_) + " --subject f26 --displacement-map 1024 -o " + q(exr));
  ASSERT_EQ(e.code, 0) << e.out;
  const stream::ExrFloatImage fine = stream::read_exr_float(exr);
  ASSERT_EQ(fine.values.size(), map.d.size());
  for (std::size_t k = 0; k < map.d.size(); ++k) ASSERT_NEAR(fine.values[k], map.d[k], qmap.scale) << k;
  // The normal map: the scan's normals in the base's tangent frames mostly face out of the surface.
  const auto normals = dir_->path() / "f26_normals.png";
  const Outcome nm = run("export " + q(bank_) + " --subject f26 --displacement-map 256 -o " +
                         q(dir_->path() / "f26_256.png") + " --normal-map " + q(normals));
  ASSERT_EQ(nm.code, 0) << nm.out;
  EXPECT_TRUE(std::filesystem::exists(normals));
  const DisplacementMap with_normals = pipeline::bake_displacement(bank, "f26", skin, 256, 4, true);
  double z = 0;
  std::size_t texels = 0;
  for (std::size_t k = 0; k < with_normals.d.size(); ++k)
    if (!std::isnan(with_normals.d[k])) {
      z += with_normals.normals[k][2];
      ++texels;
    }
  ASSERT_GT(texels, 1000u);
  EXPECT_GT(z / double(texels), 0.9);  // the skin is a small relief over the base
  // A wrong template and the bank as the output are refused with a message.
  const Outcome bad = run("export " + q(bank_) + " --subject f26 --displacement-map 64 -o " + q(png) +
                          " --template " + q(testing::data_path("stanford-bunny.obj")));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("not the bank's template"), std::string::npos) << bad.out;
  const Outcome self = run("export " + q(bank_) + " --subject f26 --displacement-map 64 -o " + q(bank_));
  EXPECT_EQ(self.code, 1);
}

TEST_F(ExportTwo, JsonSummariesNameWhatWasWritten) {
  const auto out = dir_->path() / "bases_json";
  const Outcome r = run("export " + q(bank_) + " --bases --json -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["subjects"], (std::vector<std::string>{"f26", "m26"}));
  EXPECT_GT(j["triangle_count"].get<int>(), 1000);
  const auto png = dir_->path() / "f26_json.png";
  const Outcome m = run("export " + q(bank_) + " --subject f26 --displacement-map 64 --json -o " + q(png));
  ASSERT_EQ(m.code, 0) << m.out;
  const auto k = nlohmann::json::parse(m.out);
  EXPECT_EQ(k["size"], 64);
  EXPECT_GT(k["covered_texels"].get<int>(), 0);
  EXPECT_LT(k["d_min"].get<double>(), k["d_max"].get<double>());
}

TEST_F(ExportTwo, PrintAllWritesOnePrintablePartPerSubject) {
  const auto out = dir_->path() / "prints";
  const Outcome r =
      run("print " + q(bank_) + " --all --exaggerate 0.5 -o " + q(out) + " --height 40mm --voxel 0.5mm");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* id : {"f26", "m26"}) {
    const Mesh m = stream::read_mesh(out / (std::string(id) + ".stl"));
    Box3f b;
    for (const Vec3f& p : m.vertices) b.add(p);
    EXPECT_NEAR(b.hi.y - b.lo.y, 40.0, 0.5) << id;
    EXPECT_FALSE(std::filesystem::exists(out / (std::string(id) + ".stl.source.ply")));
  }
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(out), std::filesystem::directory_iterator{}),
            2);
  EXPECT_NE(r.out.find("printed 2 subjects"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace skinbank
