// Complete reconstruction end to end on the real igea head: every vertex and face comes back (detail
// correction for the holes, the outside-template parts following the base model), crop drops and renumbers,
// and exaggeration and transfer leave no holes and no spikes. With the default thresholds every igea vertex
// inside the base's coverage maps; the subject here is captured with a tight offset threshold
// (--max-offset 0.002) so that about 2,000 covered vertices in some 50 clusters are holes that detail
// correction must fill (the default capture is checked by cli_pipeline_test).
#include <gtest/gtest.h>
#include <hdf5.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <string>
#include <vector>

#include "store/bank.h"
#include "stream/mesh_reader.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

// The --json report of a command: its output from the first line that opens an object (the output
// also holds stderr, where warnings such as the exaggeration's self-intersection check go).
nlohmann::json json_of(const std::string& out) {
  if (!out.empty() && out.front() == '{') return nlohmann::json::parse(out);
  const std::size_t at = out.find("\n{");
  return nlohmann::json::parse(at == std::string::npos ? out : out.substr(at + 1));
}

using testing::Outcome;
using testing::q;
using testing::run;

double diagonal(const Mesh& m) {
  Box3f b;
  for (const Vec3f& p : m.vertices) b.add(p);
  return b.diagonal();
}

//! Largest ratio reconstituted / original edge length over the faces of `out` (same connectivity),
//! the original lengths scaled by `scale` (the frames' scale ratio for a transfer).
double worst_edge_ratio(const Mesh& original, const Mesh& out, double scale = 1) {
  double worst = 0;
  for (const Tri& t : original.faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      const double before = scale * norm(original.vertices[a] - original.vertices[b]);
      const double after = norm(out.vertices[a] - out.vertices[b]);
      if (before > 0) worst = std::max(worst, after / before);
    }
  return worst;
}

class Complete : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    bank_ = dir_->path() / "bank.h5";
    ASSERT_TRUE(testing::shared_fixture(
        "bank-igea-maxoffset-f26", dir_->path(), [](const std::filesystem::path& into) {
          return testing::add_scans(into / "bank.h5",
                                    {{"igea.ply", "igea --max-offset 0.002"}, {"facefuns/f26.ply", "f26"}});
        }));
    scan_ = new Mesh(stream::read_mesh(testing::data_path("igea.ply")));
  }
  static void TearDownTestSuite() {
    delete scan_;
    delete dir_;
  }
  static nlohmann::json reconstitute(const std::string& args, const std::filesystem::path& out) {
    const Outcome r = run("reconstitute " + q(bank_) + " " + args + " --json -o " + q(out));
    EXPECT_EQ(r.code, 0) << r.out;
    return r.code == 0 ? json_of(r.out) : nlohmann::json{};
  }
  static testing::TempDir* dir_;
  static std::filesystem::path bank_;
  static Mesh* scan_;
};
testing::TempDir* Complete::dir_ = nullptr;
std::filesystem::path Complete::bank_;
Mesh* Complete::scan_ = nullptr;

TEST_F(Complete, RoundTripReturnsEveryVertexAndFaceOfIgea) {
  const auto out = dir_->path() / "igea_follow.ply";
  const nlohmann::json j = reconstitute("--skin igea", out);
  EXPECT_TRUE(j["corrected"].get<bool>());
  const Mesh back = stream::read_mesh(out);
  ASSERT_EQ(back.vertices.size(), 134345u);
  ASSERT_EQ(back.faces.size(), 268686u);
  EXPECT_EQ(back.faces, scan_->faces);
  store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  store::SubjectReader skin = bank.open_subject("igea");
  std::vector<SkinTuple> tuples(skin.info().vertex_count);
  skin.read_skin(0, tuples);
  const double diag = diagonal(*scan_);
  double worst_mapped = 0, worst_unmapped = 0;
  std::size_t unmapped = 0;
  for (std::size_t i = 0; i < tuples.size(); ++i) {
    const double e = norm(back.vertices[i] - scan_->vertices[i]);
    if (tuples[i].mapped()) {
      worst_mapped = std::max(worst_mapped, e);
    } else {
      worst_unmapped = std::max(worst_unmapped, e);
      ++unmapped;
    }
  }
  EXPECT_GT(unmapped, 1000u);  // igea has a back of the head, ears and a neck beyond the template
  EXPECT_EQ(j["holes"].get<std::uint64_t>() + j["outside"].get<std::uint64_t>(), unmapped);
  EXPECT_GT(j["holes"].get<std::uint64_t>(), 1000u);
  EXPECT_GT(j["clusters"].get<std::uint64_t>(), 10u);
  EXPECT_LT(worst_mapped, 1e-5 * diag);
  EXPECT_LT(worst_unmapped, 1e-3 * diag);
}

TEST_F(Complete, CropDropsTheOutsidePartsAndRenumbersTheFaces) {
  const auto follow = dir_->path() / "igea_follow2.ply", crop = dir_->path() / "igea_crop.ply";
  reconstitute("--skin igea", follow);
  const nlohmann::json j = reconstitute("--skin igea --outside crop", crop);
  store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  const store::SubjectInfo info = bank.info("igea");
  const std::uint64_t outside = info.vertex_count - info.covered_count;
  EXPECT_GT(outside, 0u);
  EXPECT_EQ(j["vertices_dropped"].get<std::uint64_t>(), outside);
  const Mesh a = stream::read_mesh(follow), b = stream::read_mesh(crop);
  ASSERT_EQ(b.vertices.size(), info.vertex_count - outside);
  // The kept vertices, in order, are those of the complete result without the outside ones; every
  // face of b is a face of the scan without an outside vertex, renumbered.
  store::SubjectReader skin = bank.open_subject("igea");
  std::vector<std::uint32_t> index(skin.unmapped_count());
  std::vector<Vec3f> pos(index.size());
  skin.read_unmapped(0, index, pos);
  const std::optional<store::CorrectionRecord> c = skin.read_correction();
  ASSERT_TRUE(c.has_value());
  std::vector<bool> dropped(info.vertex_count, false);
  for (std::size_t k = 0; k < index.size(); ++k) dropped[index[k]] = !c->unmapped_covered[k];
  std::vector<std::uint32_t> renumber(info.vertex_count, 0xffffffffu);
  std::uint32_t next = 0;
  for (std::uint32_t i = 0; i < info.vertex_count; ++i)
    if (!dropped[i]) {
      ASSERT_EQ(b.vertices[next], a.vertices[i]) << "vertex " << i;
      renumber[i] = next++;
    }
  std::vector<Tri> expected;
  for (const Tri& t : scan_->faces)
    if (!dropped[t[0]] && !dropped[t[1]] && !dropped[t[2]])
      expected.push_back({renumber[t[0]], renumber[t[1]], renumber[t[2]]});
  EXPECT_EQ(b.faces, expected);
  EXPECT_EQ(j["triangles_dropped"].get<std::uint64_t>(), scan_->faces.size() - expected.size());
}

TEST_F(Complete, ExaggerationAndTransferHaveNoHolesAndNoSpikes) {
  store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  // The transfer comes out in f26's frame, whose units differ from igea's.
  const double f26_scale = bank.info("f26").to_scan.scale / bank.info("igea").to_scan.scale;
  for (const auto& [args, scale] : {std::pair{"--skin igea --exaggerate 0.75", 1.0},
                                    {"--skin igea --shape f26", f26_scale},
                                    {"--skin igea --shape f26 --kernel thin-plate", f26_scale}}) {
    const auto out = dir_->path() / "igea_changed.ply";
    const nlohmann::json j = reconstitute(args, out);
    const Mesh m = stream::read_mesh(out);
    ASSERT_EQ(m.vertices.size(), scan_->vertices.size()) << args;
    ASSERT_EQ(m.faces.size(), scan_->faces.size()) << args;
    EXPECT_GT(j["holes"].get<std::uint64_t>(), 1000u);
    EXPECT_LT(worst_edge_ratio(*scan_, m, scale), 5.0) << args;
    // Not the scan itself: the face changed.
    double moved = 0;
    for (std::size_t i = 0; i < m.vertices.size(); ++i)
      moved = std::max(moved, double(norm(m.vertices[i] - scan_->vertices[i] * float(scale))));
    EXPECT_GT(moved, 1e-3 * scale * diagonal(*scan_)) << args;
  }
}

TEST_F(Complete, SubjectWithoutCorrectionDataReconstitutesAsBefore) {
  // A bank written before correction data existed has no correction group: unlink it in a copy.
  const auto old = dir_->path() / "old.h5";
  std::filesystem::copy_file(bank_, old);
  {
    const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_file_locking(fapl, false, true);
    const hid_t file = H5Fopen(old.c_str(), H5F_ACC_RDWR, fapl);
    ASSERT_GE(file, 0);
    EXPECT_GE(H5Ldelete(file, "/subjects/igea/correction", H5P_DEFAULT), 0);
    H5Fclose(file);
    H5Pclose(fapl);
  }
  const auto out = dir_->path() / "igea_old.ply";
  const Outcome r = run("reconstitute " + q(old) + " --skin igea --json -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json j = json_of(r.out);
  EXPECT_FALSE(j["corrected"].get<bool>());
  const Mesh back = stream::read_mesh(out);
  ASSERT_EQ(back.vertices.size(), scan_->vertices.size());
  EXPECT_LT(back.faces.size(), scan_->faces.size());
  EXPECT_EQ(j["triangles_dropped"].get<std::uint64_t>(), scan_->faces.size() - back.faces.size());
}

}  // namespace
}  // namespace skinbank

namespace skinbank {
namespace {

// Two-stage parameterization (--stages 2) in one process (one capture): the choice is stored with
// the subject, reconstitution follows it without being told, and the figures of the one-stage
// tests hold too.
TEST(TwoStage, IgeaComesBackWholeExaggeratedAndTransferred) {
  testing::TempDir dir;
  const auto bank = dir / "bank.h5";
  ASSERT_EQ(run("add " + q(bank) + " " + q(testing::data_path("facefuns/f26.ply")) + " --id f26").code, 0);
  const Outcome add =
      run("add " + q(bank) + " " + q(testing::data_path("igea.ply")) + " --id igea --stages 2 --json");
  ASSERT_EQ(add.code, 0) << add.out;
  const nlohmann::json a = json_of(add.out);
  EXPECT_EQ(a["stages"], 2);
  EXPECT_GT(a["simplified_triangles"].get<std::uint64_t>(), 1000u);
  EXPECT_LE(a["simplified_triangles"].get<std::uint64_t>(), 2000u);
  EXPECT_GT(a["simplified_mapped"].get<std::uint64_t>(), 50u);
  // The simplified model is a whole head: nearly every scan vertex maps onto it.
  EXPECT_GT(a["mapped_fraction"].get<double>(), 0.99);

  const Mesh scan = stream::read_mesh(testing::data_path("igea.ply"));
  const double diag = diagonal(scan);
  store::Bank b = store::Bank::open(bank, store::OpenMode::ReadOnly);
  EXPECT_EQ(nlohmann::json::parse(b.info("igea").parameters_json)["stages"], 2);
  const double f26_scale = b.info("f26").to_scan.scale / b.info("igea").to_scan.scale;
  for (const auto& [args, scale] :
       {std::pair{"", 1.0}, {"--exaggerate 0.75", 1.0}, {"--shape f26", f26_scale}}) {
    const auto out = dir / "out.ply";
    const Outcome r = run("reconstitute " + q(bank) + " --skin igea " + args + " --json -o " + q(out));
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(json_of(r.out)["stages"], 2) << args;
    const Mesh m = stream::read_mesh(out);
    ASSERT_EQ(m.vertices.size(), 134345u) << args;
    ASSERT_EQ(m.faces, scan.faces) << args;
    double worst = 0;
    for (std::size_t i = 0; i < m.vertices.size(); ++i)
      worst = std::max(worst, double(norm(m.vertices[i] - scan.vertices[i] * float(scale))));
    if (std::string(args).empty())
      EXPECT_LT(worst, 1e-5 * diag);  // the round trip is exact through both stages
    else
      EXPECT_GT(worst, 1e-3 * scale * diag) << args;
    EXPECT_LT(worst_edge_ratio(scan, m, scale), 5.0) << args;
  }
  // Crop keeps the part of the head on simplified-model faces inside the template's coverage.
  const auto crop = dir / "crop.ply";
  const Outcome c = run("reconstitute " + q(bank) + " --skin igea --outside crop --json -o " + q(crop));
  ASSERT_EQ(c.code, 0) << c.out;
  const nlohmann::json cj = json_of(c.out);
  const Mesh m = stream::read_mesh(crop);
  const std::uint64_t dropped = cj["vertices_dropped"].get<std::uint64_t>();
  EXPECT_GT(dropped, 50000u);  // the back of the head, ears and neck
  EXPECT_LT(dropped, 134345u - 10000u);
  EXPECT_EQ(m.vertices.size(), 134345u - dropped);
  EXPECT_EQ(m.faces.size(), cj["triangle_count"].get<std::uint64_t>());
  for (const Tri& t : m.faces)
    for (std::uint32_t i : t) ASSERT_LT(i, m.vertices.size());
}

}  // namespace
}  // namespace skinbank
