// Automatic correspondence on faces that move: an ICT-FaceKit identity composed with expressions of
// the model's blend shapes (its 68 annotated vertices stay the ground truth), fitted as `fit` fits a
// scan. An open mouth's lips are read on the lips, a base that cannot follow them is refused naming the
// region, and a smile keeps the dense correspondence of the same person's neutral fit.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <regex>
#include <string>

#include "benchmarks/dense_correspondence.h"
#include "benchmarks/ict_expressions.h"
#include "compute/self_intersection.h"
#include "compute/vertex_normals.h"
#include "core/errors.h"
#include "pipeline/fit.h"
#include "pipeline/template_files.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

constexpr double kMillimetres = 10;  // the model is in centimetres
constexpr const char* kIdentity = "identity004.obj";

std::vector<std::uint32_t> annotated_vertices() {
  std::ifstream in(testing::data_path("ict-facekit/landmarks_68.csv"));
  std::string line;
  std::getline(in, line);
  std::vector<std::uint32_t> v;
  while (std::getline(in, line)) v.push_back(std::uint32_t(std::stoul(line.substr(line.find(',') + 1))));
  return v;
}

struct Composed {
  std::filesystem::path path;
  Mesh mesh;
};

Composed compose(const testing::TempDir& dir, const bench::Expression& e,
                 const char* identity_file = kIdentity) {
  const std::filesystem::path identity = testing::data_path(std::string("ict-facekit/") + identity_file);
  Composed c{dir / (e.name + ".obj"), {}};
  bench::write_composed(identity, bench::compose_positions(testing::data_dir(), identity, e), c.path);
  c.mesh = stream::read_mesh(c.path);
  return c;
}

struct Fitter {
  store::TemplateRecord tmpl = pipeline::load_template(pipeline::find_template());
  SubdivisionHierarchy hierarchy{tmpl.mesh, 1, 0};
  pipeline::FitJobResult fit(const std::filesystem::path& scan, bool force) const {
    pipeline::FitJobOptions o;
    o.scan = scan;
    o.force = force;
    return pipeline::run_fit(tmpl, hierarchy, o, nullptr);
  }
};

double point_error_mm(const pipeline::FitJobResult& r, const Mesh& scan, int i) {
  static const std::vector<std::uint32_t> truth = annotated_vertices();
  return kMillimetres *
         norm(Vec3d(r.landmarks.image_points[std::size_t(i)]) - Vec3d(scan.vertices[truth[std::size_t(i)]]));
}

TEST(ExpressionFit, AnOpenMouthsLowerLipIsReadOnTheLipNotInTheMouth) {
  // In a grey picture the tongue is lit like skin, and the detector read the lower lip on it: its
  // points (55-59, 65-67) landed 24 to 60 mm off, inside the mouth.
  const testing::TempDir dir;
  const Composed open = compose(dir, {"jaw_open", {{"jawOpen", 1}}});
  const pipeline::FitJobResult r = Fitter{}.fit(open.path, /*force=*/true);
  ASSERT_EQ(r.landmark_method, "image");
  ASSERT_EQ(r.landmarks.image_points.size(), 68u);
  for (int i : {55, 56, 57, 58, 59, 65, 66, 67}) {
    ASSERT_TRUE(r.landmarks.image_hit[std::size_t(i)]) << "point " << i;
    EXPECT_LT(point_error_mm(r, open.mesh, i), 6.0) << "point " << i;
  }
  // The detector's correction follows the open mouth's shape: a mean over all faces leaves the
  // open lips millimetres off.
  double sum = 0, inner = 0;
  for (int i = 48; i < 68; ++i) sum += point_error_mm(r, open.mesh, i);
  for (int i = 17; i < 68; ++i) inner += point_error_mm(r, open.mesh, i);
  EXPECT_LT(sum / 20, 2.5) << "mean of the mouth's 20 points, mm";
  EXPECT_LT(inner / (68 - 17), 1.5) << "mean of the 51 inner points, mm";

  // The chin gets no image point: it turns with the jaw, by the angle that takes the template's lower
  // lip to the scan's (about 0 on a closed mouth: the neutral face below).
  EXPECT_GT(r.parameters["image_landmarks"].value("jaw_angle_degrees", 0.0), 10.0);
}

TEST(ExpressionFit, ABaseThatMissesAPointIsRefusedNamingItsRegionAndForceMarksIt) {
  // The template's closed mouth cannot follow a jaw opened all the way: held open, its band spans the
  // opening, but its lower lip lies on the tongue or off the scan while the lip is read a jaw's drop
  // below. No RMS over the 51 points shows it; the point check does.
  const testing::TempDir dir;
  const Composed open = compose(dir, {"jaw_open", {{"jawOpen", 1}}});
  const Fitter fitter;
  try {
    fitter.fit(open.path, /*force=*/false);
    FAIL() << "an open mouth the base cannot follow was accepted";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("mouth: lower"), std::string::npos) << what;
    EXPECT_NE(what.find("from where the fitted template puts it"), std::string::npos) << what;
    EXPECT_NE(what.find(open.path.string()), std::string::npos) << what;
  }
  const pipeline::FitJobResult forced = fitter.fit(open.path, /*force=*/true);
  EXPECT_TRUE(forced.forced);
  EXPECT_FALSE(forced.check.passed);
  EXPECT_GT(forced.check.worst_distance, pipeline::kMaxPointDistance);
  EXPECT_TRUE((forced.check.worst_point >= 55 && forced.check.worst_point <= 59) ||
              forced.check.worst_point >= 65)
      << "a lower lip point, not " << forced.check.worst_point;
  EXPECT_NE(pipeline::describe_fit(forced).find("FORCED"), std::string::npos);
}

TEST(ExpressionFit, AMouthOpenedToTalkIsHeldOpenAndItsLipsAreCheckedOnTheirOwnLip) {
  // With the jaw half open the template's closed mouth spans the opening: the band between its inner
  // lips has no skin to lie on. Held at its RBF place, it stays off the tongue, and each lip's points
  // are measured on their own lip. Measured as a closed mouth, the lower inner lip is located on the
  // band across the opening and the fit is refused.
  const testing::TempDir dir;
  const Composed talk = compose(
      dir,
      {"talk", {{"jawOpen", 0.45}, {"mouthStretch_L", 0.4}, {"mouthStretch_R", 0.4}, {"browDown_L", 0.5}}});
  const Fitter fitter;
  // The default template's mouth is closed by a band of 18 faces, found before its folds are faired.
  ASSERT_EQ(fitter.tmpl.mouth_closure.size(), 18u);
  const pipeline::FitJobResult r = fitter.fit(talk.path, /*force=*/false);
  ASSERT_EQ(r.landmark_method, "image");
  const nlohmann::json mouth = r.parameters["mouth"];
  EXPECT_TRUE(mouth["held_open"].get<bool>()) << mouth.dump();
  EXPECT_GT(mouth["inner_lips_apart"].get<double>(), pipeline::kOpenLips);
  EXPECT_GT(r.fit.held, 0u);
  EXPECT_EQ(mouth["held_base_vertices"].get<std::size_t>(), r.fit.held);
  EXPECT_NE(pipeline::describe_fit(r).find("mouth held open"), std::string::npos)
      << pipeline::describe_fit(r);
  EXPECT_LT(r.check.worst_distance, pipeline::kMaxPointDistance);
  for (int i : {61, 62, 63, 65, 66, 67})
    EXPECT_LT(r.check.point_distance[std::size_t(i)], 0.12) << "inner lip point " << i;
  for (int i = 48; i < 68; ++i) EXPECT_LT(point_error_mm(r, talk.mesh, i), 4.0) << "lip point " << i;
  // The held vertices are the band's own, not on the scan: the coverage leaves them out.
  std::size_t off = 0;
  for (const char on : r.fit.on_scan) off += on ? 0 : 1;
  EXPECT_GE(off, r.fit.held);
  EXPECT_NEAR(r.check.coverage, double(r.fit.projected) / double(r.fit.base.size() - r.fit.held), 1e-12);

  pipeline::FitJobOptions closed;
  closed.scan = talk.path;
  closed.open_mouths = false;
  try {
    pipeline::run_fit(fitter.tmpl, fitter.hierarchy, closed, nullptr);
    FAIL() << "measured as a closed mouth, the fit was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("lower inner lip (image point 66)"), std::string::npos) << e.what();
  }
}

TEST(ExpressionFit, AFunnelsUpperInnerLipIsReadOnTheLipNotOnTheBackOfTheMouth) {
  // Lips pushed into a funnel leave a small opening: everything around the upper inner lip's point in
  // the picture lies behind the lips, and its ray was taken on the back of the mouth, 15 mm from the
  // annotated vertex. Judged by the outer lip's depth, it takes the lip's rim.
  const testing::TempDir dir;
  const Composed funnel = compose(
      dir,
      {"mix5",
       {{"mouthShrugUpper", 0.90}, {"mouthDimple_R", 0.65}, {"mouthFunnel", 0.89}, {"noseSneer_L", 0.36}}});
  const pipeline::FitJobResult r = Fitter{}.fit(funnel.path, /*force=*/true);
  ASSERT_EQ(r.landmark_method, "image");
  for (int i : {61, 62, 63})
    EXPECT_LT(point_error_mm(r, funnel.mesh, i), 6.0) << "upper inner lip point " << i;
}

TEST(ExpressionFit, NeutralPassesThePointCheckAndASmileKeepsItsDenseCorrespondence) {
  const testing::TempDir dir;
  const Fitter fitter;
  const Composed neutral = compose(dir, {"neutral", {}});
  const Composed smile = compose(
      dir,
      {"smile", {{"mouthSmile_L", 1}, {"mouthSmile_R", 1}, {"cheekSquint_L", 0.4}, {"cheekSquint_R", 0.4}}});
  const pipeline::FitJobResult n = fitter.fit(neutral.path, false), s = fitter.fit(smile.path, true);
  EXPECT_TRUE(n.check.passed) << n.check.problem;
  EXPECT_LT(n.check.worst_distance, 0.7 * pipeline::kMaxPointDistance);
  ASSERT_EQ(n.check.point_distance.size(), 68u);
  for (int i = 17; i < 68; ++i) EXPECT_FALSE(std::isnan(n.check.point_distance[std::size_t(i)])) << i;
  EXPECT_LT(std::abs(n.parameters["image_landmarks"].value("jaw_angle_degrees", 90.0)), 5.0);
  EXPECT_EQ(n.parameters["image_landmarks"]["mouth_corners_moved"], nlohmann::json::array({0.0, 0.0}));
  EXPECT_EQ(s.parameters["image_landmarks"]["mouth_corners_moved"], nlohmann::json::array({0.0, 0.0}));

  constexpr float kOnSurface = 0.05f;  // 0.5 mm
  const TriangleScene ns(neutral.mesh.vertices, neutral.mesh.faces),
      ss(smile.mesh.vertices, smile.mesh.faces);
  // Mean and p95 of the dense correspondence in mm: where the base vertices of the smile's fit lie on
  // the skin against where those of the neutral fit do.
  const auto drift = [&](const pipeline::FitJobResult& neutral_fit, const pipeline::FitJobResult& smile_fit) {
    const bench::FittedScan from = bench::fitted_scan(neutral.mesh, ns, neutral_fit.fit.base, kOnSurface),
                            to = bench::fitted_scan(smile.mesh, ss, smile_fit.fit.base, kOnSurface);
    std::vector<double> d = bench::correspondence_distances(from, to, kOnSurface);
    EXPECT_GT(d.size(), neutral_fit.fit.base.size() / 2);
    if (d.empty()) return std::pair<double, double>{NAN, NAN};
    std::sort(d.begin(), d.end());
    double sum = 0;
    for (double x : d) sum += x;
    return std::pair{kMillimetres * sum / double(d.size()), kMillimetres * d[d.size() * 95 / 100]};
  };
  const auto [mean, p95] = drift(n, s);
  EXPECT_LT(mean, 1.6) << "mm";  // 1.51 measured
  EXPECT_LT(p95, 4.0) << "mm";   // 3.72
  // The RBF with the papers' stiffness (twice the default's) slides the cheeks' base vertices farther
  // over the skin: 1.64 / 4.07 mm.
  pipeline::FitJobOptions papers;
  papers.fit.rbf.stiffness_scale = 1;
  papers.scan = neutral.path;
  const pipeline::FitJobResult np = pipeline::run_fit(fitter.tmpl, fitter.hierarchy, papers, nullptr);
  papers.scan = smile.path;
  papers.force = true;
  const pipeline::FitJobResult sp = pipeline::run_fit(fitter.tmpl, fitter.hierarchy, papers, nullptr);
  EXPECT_LT(mean, drift(np, sp).first - 0.05) << "mm";

  // The feature points no image point gives come from the template laid on the skull: a smile moves
  // the mouth, not the temples, cheeks and forehead. Laid on all the points, the template tilted with
  // the smile and carried them 3 mm over the skin.
  for (const char* name : {"forehead_top", "temple_right", "temple_left", "cheek_right", "cheek_left"}) {
    const auto at = [name](const pipeline::FitJobResult& r) {
      for (const stream::NamedPoint& p : r.landmarks_used)
        if (p.name == name) return p.position;
      ADD_FAILURE() << "no " << name;
      return Vec3f{};
    };
    const bench::SurfacePlace p = bench::locate(ns, neutral.mesh, at(n), kOnSurface);
    ASSERT_TRUE(p.found) << name;
    EXPECT_LT(kMillimetres * norm(bench::position(smile.mesh, p) - Vec3d(at(s))), 2.0) << name << ", mm";
  }
}

TEST(ExpressionFit, AMouthDrawnToOneSideIsFittedToItsCornerWhereTheLipsGrooveEnds) {
  // The detector reads the corner a one-sided smile went to short of where it is, 8 mm off on this
  // face; the fit follows the corner (a feature point), so no check saw it. Read again on the surface.
  const testing::TempDir dir;
  const Composed drawn = compose(dir, {"mix4", {{"mouthSmile_R", 0.71}, {"mouthRight", 0.80}}});
  const pipeline::FitJobResult r = Fitter{}.fit(drawn.path, /*force=*/false);
  ASSERT_EQ(r.landmark_method, "image");
  const nlohmann::json moved = r.parameters["image_landmarks"]["mouth_corners_moved"];
  ASSERT_EQ(moved.size(), 2u);
  EXPECT_GT(moved[0].get<double>(), 0.05) << "eye-mouth distances";
  EXPECT_NE(
      pipeline::describe_fit(r).find("mouth corner (image point 48) read again where the lips' groove ends"),
      std::string::npos)
      << pipeline::describe_fit(r);
  EXPECT_LT(point_error_mm(r, drawn.mesh, 48), 2.5) << "mm";
  EXPECT_LT(point_error_mm(r, drawn.mesh, 60), 2.5) << "mm";
  // The named corner the fit followed lies there too.
  static const std::vector<std::uint32_t> truth = annotated_vertices();
  bool named = false;
  for (const stream::NamedPoint& p : r.landmarks_used)
    if (p.name == "mouth_corner_right") {
      named = true;
      EXPECT_LT(kMillimetres * norm(Vec3d(p.position) - Vec3d(drawn.mesh.vertices[truth[48]])), 2.5) << "mm";
    }
  EXPECT_TRUE(named);
}

TEST(ExpressionFit, TheLipsPointsCarriedWithACornerStayOnTheLips) {
  // identity009 with mix 4's weights rounded: carried with the corner and taken onto the surface
  // below, the lower inner lip fell between the lips into the mouth, 27.5 mm off, and the point check
  // refused the scan. It keeps its depth there now.
  const testing::TempDir dir;
  const Composed drawn =
      compose(dir, {"mix4", {{"mouthSmile_R", 0.71}, {"mouthRight", 0.80}}}, "identity009.obj");
  const pipeline::FitJobResult r = Fitter{}.fit(drawn.path, /*force=*/false);
  EXPECT_GT(r.parameters["image_landmarks"]["mouth_corners_moved"][0].get<double>(), 0.05);
  for (int i = 60; i < 68; ++i) EXPECT_LT(point_error_mm(r, drawn.mesh, i), 4.0) << "inner lip point " << i;
}

TEST(PointCheck, APointMisreadAloneIsTakenFromTheFitWhileItsContourStaysOnTheBase) {
  // A scanner's spike under one brow point (f26, mm): its ray meets the spike's top, 17 mm in front of
  // the brow, while the points beside it on the brow and the base stay on the skin. The point check
  // refused the scan; the point is re-examined instead: it gives no feature point and its neighbours
  // lie where the template puts them, so it is taken from the fit.
  const testing::TempDir dir;
  const Fitter fitter;
  const std::filesystem::path clean_path = testing::data_path("facefuns/f26.ply");
  const pipeline::FitJobResult clean = fitter.fit(clean_path, false);
  ASSERT_TRUE(clean.check.passed) << clean.check.problem;
  EXPECT_TRUE(clean.check.taken_from_fit.empty());
  constexpr int kPoint = 20;  // the right brow, between brow_mid_right (19) and brow_inner_right (21)
  const Vec3f at = clean.landmarks.image_points[kPoint];

  Mesh spiked = stream::read_mesh(clean_path);
  const std::vector<Vec3f> normals = area_weighted_normals(spiked.vertices, spiked.faces);
  constexpr float kRadius = 3, kHeight = 40;  // mm
  std::size_t moved = 0;
  for (std::size_t v = 0; v < spiked.vertices.size(); ++v) {
    const float d = norm(spiked.vertices[v] - at) / kRadius;
    if (d >= 1) continue;
    spiked.vertices[v] = spiked.vertices[v] + normals[v] * (kHeight * (1 - d * d * d * d));
    ++moved;
  }
  ASSERT_GE(moved, 5u);
  const std::filesystem::path spiked_path = dir / "f26_spiked.ply";
  stream::write_mesh(spiked_path, spiked);

  const pipeline::FitJobResult r = fitter.fit(spiked_path, false);
  EXPECT_TRUE(r.check.passed) << r.check.problem;
  ASSERT_EQ(r.check.taken_from_fit.size(), 1u);
  EXPECT_EQ(r.check.taken_from_fit[0].point, kPoint);
  EXPECT_GT(r.check.taken_from_fit[0].distance, pipeline::kMaxPointDistance) << "the spike's top was read";
  EXPECT_LE(r.check.worst_distance, pipeline::kMaxPointDistance);
  // The point taken from the fit lies on the brow, where the clean scan's was read.
  const double eye_mouth = r.check.eye_mouth;
  EXPECT_LT(norm(Vec3d(r.landmarks.image_points[kPoint]) - Vec3d(at)), 0.1 * eye_mouth);
  EXPECT_EQ(r.parameters["point_check"]["taken_from_fit"][0]["point"], kPoint);
  EXPECT_NE(pipeline::describe_fit(r).find("brows: right brow (image point 20) was read"), std::string::npos)
      << pipeline::describe_fit(r);
}

TEST(ExpressionFit, LipsRolledIntoTheMouthLeaveNoBaseThatCrossesItselfAndOneThatDoesIsRefused) {
  // Lips pressed, shrugged and puckered (the benchmark's mix 3: mouthDimple_L, mouthPress_L,
  // mouthShrugLower, mouthPucker) roll into the mouth, and each of the template's closed lips was
  // projected onto the other's skin: 26 pairs of base faces crossed (with the papers' RBF stiffness),
  // while every image point lay where the base puts it. The crossing guard takes those faces' corners
  // back towards their RBF positions.
  const testing::TempDir dir;
  const Fitter fitter;
  const bench::Expression pressed = bench::random_expressions(testing::data_dir(), 2, 4).at(3);
  ASSERT_EQ(pressed.mix.size(), 4u);
  const Composed scan = compose(dir, pressed, "identity000.obj");
  const pipeline::FitJobResult d = fitter.fit(scan.path, /*force=*/false);
  EXPECT_TRUE(d.check.passed) << d.check.problem;
  EXPECT_EQ(d.check.crossing_pairs, 0u);
  EXPECT_EQ(d.parameters["base_crossing_pairs"], 0);

  // The RBF with the papers' stiffness (twice the default's) carries the lips' feature points farther
  // into the lips, and the projection crosses them: the guard takes them back.
  pipeline::FitJobOptions o;
  o.scan = scan.path;
  o.fit.rbf.stiffness_scale = 1;
  const pipeline::FitJobResult r = pipeline::run_fit(fitter.tmpl, fitter.hierarchy, o, nullptr);
  EXPECT_TRUE(r.check.passed) << r.check.problem;
  EXPECT_EQ(r.check.crossing_pairs, 0u);
  EXPECT_EQ(find_self_intersections(r.fit.base, fitter.hierarchy.base_faces()).pairs, 0u);
  EXPECT_GT(r.fit.uncrossed, 0u) << "the guard had work to do here";
  EXPECT_LT(r.fit.uncrossed, r.fit.base.size() / 50) << "only the lips' vertices";
  EXPECT_EQ(r.parameters["base_crossing_pairs"], 0);

  // Without the guards the same base crosses itself (at the lips and, folded, at the eyes), and the
  // check refuses it naming the place.
  o.fit.fold_guard = false;
  try {
    pipeline::run_fit(fitter.tmpl, fitter.hierarchy, o, nullptr);
    FAIL() << "a base that crosses itself was accepted";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("the base model crosses itself"), std::string::npos) << what;
    EXPECT_TRUE(std::regex_search(what, std::regex(R"(\d+ pairs of its faces meet, near [a-z_]+\))")))
        << what;
  }
  o.force = true;
  const pipeline::FitJobResult forced = pipeline::run_fit(fitter.tmpl, fitter.hierarchy, o, nullptr);
  EXPECT_TRUE(forced.forced);
  EXPECT_GT(forced.check.crossing_pairs, 0u);
  EXPECT_EQ(forced.parameters["base_crossing_pairs"], forced.check.crossing_pairs);
}

}  // namespace
}  // namespace skinbank
