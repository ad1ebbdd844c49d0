// The operations as library functions (pipeline/), on a real scan: add, reconstitute in its modes,
// verify, center, augment, render, export, the progress they report and the errors they give before any work.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <string>
#include <vector>

#include "pipeline/add.h"
#include "pipeline/augment.h"
#include "pipeline/bank_contents.h"
#include "pipeline/build.h"
#include "pipeline/center.h"
#include "pipeline/distributed.h"
#include "pipeline/export.h"
#include "pipeline/reconstitute.h"
#include "pipeline/render.h"
#include "pipeline/summary.h"
#include "pipeline/template_files.h"
#include "pipeline/verify.h"
#include "stream/mesh_reader.h"
#include "stream/png_writer.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

//! Records the stages and the units reported for each.
class RecordingProgress final : public pipeline::Progress {
 public:
  void set_label(const std::string& label, std::uint64_t total) override {
    std::lock_guard lock(mutex_);
    labels.push_back(label);
    totals.push_back(total);
    done.push_back(0);
  }
  void advance(std::uint64_t n) override {
    std::lock_guard lock(mutex_);
    if (!done.empty()) done.back() += n;
  }
  void warn(const std::string& message) override { warnings.push_back(message); }
  void failed(const std::string& problem) override { failures.push_back(problem); }
  std::uint64_t done_of(const std::string& label) const {
    for (std::size_t i = 0; i < labels.size(); ++i)
      if (labels[i] == label) return done[i];
    return ~std::uint64_t(0);
  }
  std::vector<std::string> labels, warnings, failures;
  std::vector<std::uint64_t> totals, done;

 private:
  std::mutex mutex_;
};

double diagonal(const std::vector<Vec3f>& v) {
  Box3f b;
  for (const Vec3f& p : v) b.add(p);
  return b.diagonal();
}

// One bank with f26 (one stage) and m56 (two stages), shared by the tests of this file (made once per
// ctest run, tests/common/shared_fixture.h).
class Pipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    bank_ = dir_->path() / "bank.h5";
    ASSERT_TRUE(testing::shared_fixture("pipeline-f26-m56-two-stage", dir_->path(),
                                        [](const std::filesystem::path& into) {
                                          pipeline::AddOptions o;
                                          o.bank = into / "bank.h5";
                                          o.scan = testing::data_path("facefuns/f26.ply");
                                          pipeline::add(o);
                                          o.scan = testing::data_path("facefuns/m56.ply");
                                          o.stages = 2;
                                          pipeline::add(o);
                                          return true;
                                        }));
  }
  static void TearDownTestSuite() { delete dir_; }
  static testing::TempDir* dir_;
  static std::filesystem::path bank_;
};
testing::TempDir* Pipeline::dir_ = nullptr;
std::filesystem::path Pipeline::bank_;

TEST(PipelineAdd, ReportsWhatItStoredAndItsStages) {
  testing::TempDir dir;
  pipeline::AddOptions o;
  o.bank = dir / "bank.h5";
  o.scan = testing::data_path("facefuns/f26.ply");
  RecordingProgress progress;
  const pipeline::AddResult r = pipeline::add(o, progress);
  const store::SubjectInfo& info = r.info;
  EXPECT_EQ(info.id, "f26");  // the scan's stem
  EXPECT_EQ(info.vertex_count, 30204u);
  EXPECT_EQ(info.triangle_count, 59697u);
  EXPECT_GT(info.mapped_count, 0.9 * double(info.covered_count));
  EXPECT_EQ(info.vertex_count - info.mapped_count, r.holes + r.outside);
  EXPECT_TRUE(r.automatic_landmarks);
  const auto j = pipeline::subject_json(o.bank, "f26");
  EXPECT_EQ(j["mapped_count"], info.mapped_count);
  EXPECT_EQ(pipeline::list_subjects(o.bank), (std::vector<std::string>{"f26"}));
  // Every scan vertex goes through the mapping stage once.
  EXPECT_EQ(progress.done_of("mapping vertices"), 30204u);
  const auto at = std::find(progress.labels.begin(), progress.labels.end(), "mapping vertices");
  ASSERT_NE(at, progress.labels.end());
  EXPECT_EQ(progress.totals[std::size_t(at - progress.labels.begin())], 30204u);
  // The fit check is held as figures and made JSON beside the result: add's JSON has the check as the
  // bank recorded it, and the worst image point, which the bank does not keep.
  const nlohmann::json added = pipeline::add_json(o, r);
  for (const char* key :
       {"landmark_method", "fit_quality", "fit_coverage", "landmark_residual", "detection_score", "forced"})
    EXPECT_EQ(added.at(key), j.at(key)) << key;
  EXPECT_EQ(added.at("landmark_method"), "image");
  ASSERT_GE(r.fit_check.worst_point, 0);
  EXPECT_EQ(added.at("worst_point"), r.fit_check.worst_point);
  EXPECT_EQ(added.at("worst_point_distance").get<double>(), r.fit_check.worst_distance);
}

TEST_F(Pipeline, ReconstituteRebuildsTheScanInItsVertexOrder) {
  const Mesh scan = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  pipeline::ReconstituteOptions o;
  o.bank = bank_;
  o.skin = "f26";
  Mesh out;
  const pipeline::ReconstituteResult r = pipeline::reconstitute_to_mesh(o, out);
  ASSERT_EQ(out.vertices.size(), scan.vertices.size());
  EXPECT_EQ(r.vertices, scan.vertices.size());
  EXPECT_EQ(out.faces.size(), r.triangles);
  EXPECT_TRUE(r.corrected);
  const std::vector<SkinTuple> skin = pipeline::read_skin(bank_, "f26");
  ASSERT_EQ(skin.size(), scan.vertices.size());
  const double tolerance = 1e-5 * diagonal(scan.vertices);
  double worst = 0;
  for (std::size_t i = 0; i < skin.size(); ++i)
    if (skin[i].mapped()) worst = std::max(worst, double(norm(out.vertices[i] - scan.vertices[i])));
  EXPECT_LT(worst, tolerance);
}

TEST_F(Pipeline, AsStoredKeepsEveryTriangleAndTheUnmappedOriginals) {
  const Mesh scan = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  pipeline::ReconstituteOptions o;
  o.bank = bank_;
  o.skin = "f26";
  o.unmapped = pipeline::Unmapped::AsStored;
  Mesh out;
  const pipeline::ReconstituteResult r = pipeline::reconstitute_to_mesh(o, out);
  EXPECT_EQ(out.faces.size(), scan.faces.size());
  EXPECT_EQ(r.triangles_dropped, 0u);
  EXPECT_FALSE(r.corrected);
  const std::vector<SkinTuple> skin = pipeline::read_skin(bank_, "f26");
  std::size_t unmapped = 0;
  for (std::size_t i = 0; i < skin.size(); ++i)
    if (!skin[i].mapped()) {
      ++unmapped;
      EXPECT_EQ(out.vertices[i], scan.vertices[i]) << "vertex " << i;
    }
  EXPECT_GT(unmapped, 0u);
}

TEST_F(Pipeline, CropDropsTheOutsideOfATwoStageSubject) {
  pipeline::ReconstituteOptions o;
  o.bank = bank_;
  o.skin = "m56";
  Mesh follow, crop;
  const auto f = pipeline::reconstitute_to_mesh(o, follow);
  o.outside = pipeline::Outside::Crop;
  const auto c = pipeline::reconstitute_to_mesh(o, crop);
  EXPECT_EQ(f.stages, 2);
  EXPECT_EQ(f.vertices_dropped, 0u);
  EXPECT_GT(c.vertices_dropped, 0u);
  EXPECT_EQ(crop.vertices.size() + c.vertices_dropped, follow.vertices.size());
  for (const Tri& t : crop.faces)
    for (std::uint32_t i : t) ASSERT_LT(i, crop.vertices.size());
}

TEST_F(Pipeline, ExaggerationWarnsThroughTheProgressWhenTheBaseIntersectsItself) {
  pipeline::ReconstituteOptions o;
  o.bank = bank_;
  o.skin = "f26";
  o.exaggeration.factor = 20;
  RecordingProgress progress;
  Mesh out;
  const auto r = pipeline::reconstitute_to_mesh(o, out, progress);
  ASSERT_TRUE(r.exaggeration.checked);
  ASSERT_FALSE(r.exaggeration.safe.requested_ok) << r.exaggeration.safe.largest_safe;  // 20 folds the face
  ASSERT_EQ(progress.warnings.size(), 1u);
  EXPECT_NE(progress.warnings.front().find("the largest factor that does not is"), std::string::npos);
}

TEST_F(Pipeline, VerifyRoundTripsEverySubject) {
  const pipeline::VerifyResult v = pipeline::verify(bank_);
  EXPECT_TRUE(v.report.ok());
  EXPECT_EQ(v.reconstituted, 2u);
}

TEST_F(Pipeline, CenterOfOneSubjectIsItsNormalizedBase) {
  pipeline::CenterOptions o;
  o.bank = bank_;
  o.output = dir_->path() / "center.ply";
  o.subjects = {"f26"};
  o.frame = "f26";
  const pipeline::CenterResult r = pipeline::center(o);
  const Mesh base = pipeline::read_base(bank_, "f26");
  EXPECT_EQ(r.vertices, base.vertices.size());
  const Mesh written = stream::read_mesh(o.output);
  ASSERT_EQ(written.vertices.size(), base.vertices.size());
  for (std::size_t i = 0; i < base.vertices.size(); ++i)
    ASSERT_LT(norm(written.vertices[i] - base.vertices[i]), 1e-4 * diagonal(base.vertices));
}

TEST_F(Pipeline, AugmentPutsASkinOnAFreshFit) {
  pipeline::AugmentOptions o;
  o.bank = bank_;
  const pipeline::Augmenter augmenter(o);
  pipeline::AugmentJob job;
  job.input = testing::data_path("facefuns/m56.ply");
  job.skins = {"f26"};
  job.output = (dir_->path() / "aug_{skin}.ply").string();
  const pipeline::AugmentResult follow = augmenter.run(job);
  ASSERT_EQ(follow.outputs.size(), 1u);
  EXPECT_EQ(follow.outputs[0], dir_->path() / "aug_f26.ply");
  EXPECT_EQ(stream::read_mesh(follow.outputs[0]).vertices.size(), 30204u);

  o.outside = pipeline::Outside::Crop;
  const pipeline::Augmenter cropping(o);
  job.output = (dir_->path() / "crop_{skin}.ply").string();
  const pipeline::AugmentResult crop = cropping.run(job);
  EXPECT_LT(stream::read_mesh(crop.outputs[0]).vertices.size(), 30204u);
  EXPECT_LT(crop.triangles, follow.triangles);
}

TEST_F(Pipeline, AnUnknownSkinFailsBeforeTheFit) {
  pipeline::AugmentOptions o;
  o.bank = bank_;
  const pipeline::Augmenter augmenter(o);
  pipeline::AugmentJob job;
  job.input = dir_->path() / "no-such-scan.ply";  // never opened: the skin is checked first
  job.skins = {"nobody"};
  job.output = (dir_->path() / "x.ply").string();
  EXPECT_THROW(augmenter.run(job), StoreError);
}

TEST_F(Pipeline, ManifestsTellEachFailedRowToTheProgressAndGoOn) {
  testing::TempDir dir;
  {
    std::ofstream csv(dir / "scans.csv");
    csv << "id,scan\nlost,missing.ply\nbad name," << testing::data_path("facefuns/f26.ply").string() << "\n";
  }
  pipeline::BuildOptions b;
  b.bank = dir / "built.h5";
  b.manifest = dir / "scans.csv";
  RecordingProgress building;
  const pipeline::BuildResult built = pipeline::build(b, building);
  EXPECT_EQ(built.failed, 2u);
  ASSERT_EQ(building.failures.size(), 2u);
  EXPECT_EQ(building.failures[0].rfind("row 2 (id lost): ", 0), 0u) << building.failures[0];
  EXPECT_EQ(building.failures[1].rfind("row 3 (id bad name): ", 0), 0u) << building.failures[1];

  {
    std::ofstream csv(dir / "jobs.csv");
    csv << "input,skins\n" << testing::data_path("facefuns/m56.ply").string() << ",nobody\n,f26\n";
  }
  pipeline::AugmentOptions a;
  a.bank = bank_;
  pipeline::Augmenter augmenter(a);
  RecordingProgress augmenting;
  const pipeline::AugmentManifestResult jobs =
      pipeline::augment_manifest(augmenter, dir / "jobs.csv", dir / "out", {}, augmenting);
  EXPECT_EQ(jobs.failed, 2u);
  ASSERT_EQ(augmenting.failures.size(), 2u);
  EXPECT_EQ(augmenting.failures[0].rfind("jobs.csv line 2: ", 0), 0u) << augmenting.failures[0];
  EXPECT_NE(augmenting.failures[0].find("nobody"), std::string::npos) << augmenting.failures[0];
  EXPECT_EQ(augmenting.failures[1], "jobs.csv line 3: empty input");
}

//! The transport of a run with one worker, worker 0: no one else to ask, gather from or tell.
class OneWorker final : public pipeline::WorkerTransport {
 public:
  unsigned worker() const override { return 0; }
  unsigned workers() const override { return 1; }
  std::vector<bool> gather_flags(bool mine) override { return {mine}; }
  void broadcast(std::vector<std::uint64_t>&) override {}
  void broadcast(std::string&) override {}
  std::vector<std::string> gather(const std::string& text) override { return {text}; }
  std::uint64_t ask_position() override { throw std::logic_error("worker 0 asks no one"); }
  unsigned wait_for_ask() override { throw std::logic_error("no other worker"); }
  void give_position(unsigned, std::uint64_t) override { throw std::logic_error("no other worker"); }
};

TEST_F(Pipeline, DistributedRunsTellEachFailedRowToTheProgress) {
  testing::TempDir dir;
  {
    std::ofstream csv(dir / "scans.csv");
    csv << "id,scan\nlost,missing.ply\n";
    std::ofstream jobs(dir / "jobs.csv");
    jobs << "input,skins\n" << testing::data_path("facefuns/m56.ply").string() << ",nobody\n";
  }
  OneWorker transport;
  std::vector<std::string> problems;
  const pipeline::WorkerProblems report = [&](std::optional<unsigned>, const std::string& p) {
    problems.push_back(p);
  };
  pipeline::BuildOptions b;
  b.bank = dir / "index.h5";
  b.manifest = dir / "scans.csv";
  RecordingProgress building;
  const auto built = pipeline::distributed_build(b, transport, report, building);
  ASSERT_TRUE(built.has_value());
  EXPECT_EQ(built->build.failed, 1u);
  ASSERT_EQ(building.failures.size(), 1u);
  EXPECT_EQ(building.failures[0].rfind("row 2 (id lost): ", 0), 0u) << building.failures[0];

  pipeline::DistributedAugmentOptions a;
  a.augment.bank = bank_;
  a.manifest = dir / "jobs.csv";
  a.output = dir / "out";
  RecordingProgress augmenting;
  const auto augmented = pipeline::distributed_augment(a, transport, report, augmenting);
  ASSERT_TRUE(augmented.has_value());
  EXPECT_EQ(augmented->failed, 1u);
  ASSERT_EQ(augmenting.failures.size(), 1u);
  EXPECT_EQ(augmenting.failures[0].rfind("jobs.csv line 2: ", 0), 0u) << augmenting.failures[0];
  EXPECT_TRUE(problems.empty()) << problems.front();  // every step went well: only rows failed
}

// The width and height a PNG file's header (IHDR) declares.
std::pair<std::uint32_t, std::uint32_t> png_size(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char head[24] = {};
  in.read(reinterpret_cast<char*>(head), sizeof head);
  auto be32 = [&](int at) {
    return std::uint32_t(head[at]) << 24 | std::uint32_t(head[at + 1]) << 16 |
           std::uint32_t(head[at + 2]) << 8 | std::uint32_t(head[at + 3]);
  };
  return {be32(16), be32(20)};
}

TEST_F(Pipeline, ExportBasesWritesEveryBaseModelWithTheSameFaces) {
  pipeline::ExportBasesOptions o;
  o.bank = bank_;
  o.output = dir_->path() / "bases";
  o.frame = pipeline::BaseFrame::Scan;
  const pipeline::ExportBasesResult r = pipeline::export_bases(o);
  ASSERT_EQ(r.subjects, (std::vector<std::string>{"f26", "m56"}));
  const Mesh f26 = stream::read_mesh(o.output / "f26.ply"), m56 = stream::read_mesh(o.output / "m56.ply");
  EXPECT_EQ(f26.faces.size(), r.triangles);
  EXPECT_EQ(f26.faces, m56.faces);
  // The scan frame: the stored base model, vertex for vertex.
  EXPECT_EQ(f26.vertices, pipeline::read_base(bank_, "f26").vertices);
  std::ifstream csv(o.output / "index.csv");
  std::size_t lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_EQ(lines, 3u);  // the header and one line per subject
  EXPECT_TRUE(std::filesystem::exists(o.output / "index.json"));
  o.subjects = {"f26", "nobody"};
  EXPECT_THROW(pipeline::export_bases(o), InvalidInput);
}

TEST_F(Pipeline, DisplacementMapOfAOneStageSubjectCoversTexels) {
  pipeline::DisplacementMapOptions o;
  o.bank = bank_;
  o.output = dir_->path() / "f26_map.png";
  o.subject = "f26";
  o.size = 64;
  const pipeline::DisplacementMapResult r = pipeline::export_displacement_map(o);
  EXPECT_EQ(r.size, 64u);
  EXPECT_FALSE(r.exr);
  EXPECT_GT(r.covered, 64u * 64u / 10);
  EXPECT_LT(r.min, 0);
  EXPECT_GT(r.max, 0);
  EXPECT_EQ(r.sidecar, dir_->path() / "f26_map.png.json");  // named after the whole map name
  const stream::Gray16Image png = stream::read_png_gray16(o.output);
  EXPECT_EQ(png.width, 64u);
  o.subject = "m56";  // two stages: its skin is on its simplified model, not on the base
  o.output = dir_->path() / "m56_map.png";
  EXPECT_THROW(pipeline::export_displacement_map(o), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(o.output));
}

TEST_F(Pipeline, RenderOfAMeshIsAPictureOfTheAskedSize) {
  pipeline::RenderPictureOptions o;
  o.inputs = {testing::data_path("facefuns/f26.ply")};
  o.output = dir_->path() / "f26.png";
  o.picture.width = 120;
  o.picture.height = 80;
  o.picture.samples = 1;
  const pipeline::RenderPictureResult one = pipeline::render_picture(o);
  EXPECT_EQ(one.pictures, 1u);
  EXPECT_EQ(std::pair(one.width, one.height), std::pair(120u, 80u));
  EXPECT_EQ(png_size(o.output), std::pair(120u, 80u));
  EXPECT_TRUE(one.chunked.empty());
  // Two views, rendered from chunks: a sheet of two pictures side by side.
  o.views = pipeline::parse_views("front,left");
  o.chunk_triangles = 20000;
  const pipeline::RenderPictureResult two = pipeline::render_picture(o);
  EXPECT_EQ(two.pictures, 2u);
  EXPECT_GT(two.width, 2 * 120u);
  ASSERT_EQ(two.chunked.size(), 1u);
  EXPECT_EQ(two.chunked[0].chunks, 3u);  // 59697 triangles
  EXPECT_EQ(png_size(o.output), std::pair(two.width, two.height));
}

TEST_F(Pipeline, RenderOfABankChecksItsSubjectsAndWhatIsDrawn) {
  pipeline::RenderPictureOptions o;
  o.inputs = {bank_};
  o.output = dir_->path() / "bank.png";
  o.picture.width = o.picture.height = 64;
  o.picture.samples = 1;
  o.subjects = {"f26", "m56"};
  o.what = pipeline::SubjectPicture::Mapping;
  const pipeline::RenderPictureResult r = pipeline::render_picture(o);
  EXPECT_EQ(r.pictures, 2u);
  o.picture.heat.min = 0.f;
  o.picture.heat.max = 1.f;
  try {
    pipeline::render_picture(o);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "`range` does not apply to `what` mapping (two classes)");
  }
  o.subjects = {"nobody"};
  o.what = pipeline::SubjectPicture::Base;
  EXPECT_THROW(pipeline::render_picture(o), InvalidInput);
  o.inputs = {testing::data_path("facefuns/f26.ply")};  // a mesh file: no subjects
  EXPECT_THROW(pipeline::render_picture(o), InvalidInput);
}

TEST(RenderOptions, TextsParseIntoTheirValues) {
  const pipeline::Zoom named = pipeline::parse_zoom("nose_tip,5");
  EXPECT_EQ(named.landmark, "nose_tip");
  EXPECT_EQ(named.radius, 5.f);
  const pipeline::Zoom point = pipeline::parse_zoom("1,2,3");
  EXPECT_EQ(point.center, (Vec3f{1, 2, 3}));
  EXPECT_FALSE(point.radius);
  EXPECT_EQ(pipeline::parse_picture_size("12x34", "--size"), std::pair(12u, 34u));
  EXPECT_EQ(pipeline::parse_picture_size("7", "--size"), std::pair(7u, 7u));
  EXPECT_THROW(pipeline::parse_picture_size("0x3", "--size"), InvalidInput);
  EXPECT_EQ(pipeline::parse_views("0,0,-1").size(), 1u);
  EXPECT_EQ(pipeline::parse_subject_picture("skin-offset"), pipeline::SubjectPicture::SkinOffset);
  EXPECT_THROW(pipeline::parse_range("2,1"), InvalidInput);
  EXPECT_EQ(pipeline::parse_background("#102030").g, 0x20);
  EXPECT_EQ(pipeline::parse_base_frame("scan"), pipeline::BaseFrame::Scan);
  EXPECT_THROW(pipeline::parse_mesh_format("stl"), InvalidInput);
}

TEST(PipelineOptions, BadOptionsFailNamingTheOption) {
  try {
    pipeline::parse_outside("inside");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "outside: must be follow or crop, not 'inside'");
  }
  EXPECT_THROW(pipeline::parse_kernel("gaussian"), InvalidInput);
  EXPECT_THROW(pipeline::parse_projection("spherical"), InvalidInput);
  pipeline::ReconstituteOptions r;  // no skin
  EXPECT_THROW(pipeline::reconstitute_to_mesh(r, *std::make_unique<Mesh>()), InvalidInput);
  testing::TempDir dir;
  pipeline::AddOptions a;
  a.bank = dir / "bank.h5";
  a.scan = testing::data_path("facefuns/f26.ply");
  a.stages = 3;
  EXPECT_THROW(pipeline::add(a), InvalidInput);
  a.stages = 1;
  a.fit.up = "sideways";
  EXPECT_THROW(pipeline::add(a), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(a.bank));  // nothing created
}

TEST(TemplateFiles, GivenFilesWinAndAMissingOneIsNamed) {
  const std::filesystem::path mesh = testing::data_path(pipeline::kTemplateMeshName);
  const pipeline::TemplateFiles t = pipeline::find_template(mesh);
  EXPECT_EQ(t.mesh, mesh);
  EXPECT_EQ(t.landmarks, mesh.parent_path() / pipeline::kTemplateLandmarksName);
  try {
    pipeline::find_template(mesh, std::filesystem::path("/nonexistent/landmarks.csv"));
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/landmarks.csv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("`template_landmarks`"), std::string::npos) << e.what();
  }
}

TEST(TemplateFiles, EnvironmentComesBeforeTheBuildDefault) {
  testing::TempDir dir;
  const std::filesystem::path copy = dir / "my_template.obj";
  std::filesystem::copy_file(testing::data_path(pipeline::kTemplateMeshName), copy);
  std::filesystem::copy_file(testing::data_path(pipeline::kTemplateLandmarksName),
                             dir / pipeline::kTemplateLandmarksName);
  ::setenv("SKINBANK_TEMPLATE", copy.c_str(), 1);
  const pipeline::TemplateFiles t = pipeline::find_template();
  EXPECT_EQ(t.mesh, copy);
  ::setenv("SKINBANK_TEMPLATE", (dir / "missing.obj").c_str(), 1);
  try {
    pipeline::find_template();
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("missing.obj"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("SKINBANK_TEMPLATE"), std::string::npos) << e.what();
  }
  ::unsetenv("SKINBANK_TEMPLATE");
  // A data folder without the template: the search goes on to the installation and the source tree.
  const char* old = std::getenv("SKINBANK_DATA");
  const std::string saved = old ? old : "";
  ::setenv("SKINBANK_DATA", (dir / "empty").c_str(), 1);
  const std::vector<std::filesystem::path> path = pipeline::template_search_path();
  ASSERT_FALSE(path.empty());
  EXPECT_EQ(path.front(), dir / "empty");
  if (old)
    ::setenv("SKINBANK_DATA", saved.c_str(), 1);
  else
    ::unsetenv("SKINBANK_DATA");
}

}  // namespace
}  // namespace skinbank
