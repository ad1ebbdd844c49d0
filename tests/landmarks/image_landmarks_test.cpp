#include "compute/landmarks/image_landmarks.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "benchmarks/ict_expressions.h"
#include "core/errors.h"
#include "stream/landmarks.h"
#include "stream/mesh_reader.h"
#include "tests/common/test_data.h"
#include "tests/common/test_meshes.h"

namespace skinbank::landmarks {
namespace {

// The model takes a second or more to load: one for the whole test program.
const FaceDetector& detector() {
  static const FaceDetector d;
  return d;
}

struct Template {
  Mesh mesh;
  std::vector<std::string> names;
  std::vector<std::uint32_t> vertices;
  std::uint32_t vertex(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return vertices[i];
    ADD_FAILURE() << "no feature point " << name;
    return 0;
  }
};

const Template& face_template() {
  static const Template t = [] {
    Template r;
    r.mesh = stream::read_mesh(testing::data_path("canonical_face_model.obj"));
    for (const auto& v :
         stream::read_template_landmarks(testing::data_path("canonical_face_landmarks.csv"))) {
      r.names.push_back(v.name);
      r.vertices.push_back(v.vertex);
    }
    return r;
  }();
  return t;
}

const TemplateReference& reference() {
  static const TemplateReference r =
      template_reference(face_template().mesh, face_template().names, face_template().vertices, detector());
  return r;
}

// x -> scale * R x + t, R a rotation by `degrees` about `axis`.
struct Pose {
  Vec3d axis{0, 0, 1};
  double degrees = 0, scale = 1;
  Vec3d move{};
  Vec3d rotate(const Vec3d& x) const {
    const Vec3d k = normalized(axis);
    const double a = degrees * 3.14159265358979 / 180, c = std::cos(a), s = std::sin(a);
    return x * c + cross(k, x) * s + k * (dot(k, x) * (1 - c));  // Rodrigues
  }
  Vec3f apply(const Vec3f& x) const { return Vec3f(rotate(Vec3d(x)) * scale + move); }
  Vec3f undo(const Vec3f& y) const {
    Pose back = *this;
    back.degrees = -degrees;
    return Vec3f(back.rotate((Vec3d(y) - move) / scale));
  }
};

Mesh posed(const Mesh& m, const Pose& p) {
  Mesh out = m;
  for (Vec3f& v : out.vertices) v = p.apply(v);
  return out;
}

TEST(ImageLandmarks, TheTemplatesOwnPicturesGiveItsFeaturePoints) {
  const Template& t = face_template();
  const TemplateReference& r = reference();
  const double span = eye_mouth_distance(r.points);
  ASSERT_GT(span, 0);
  // The points whose meaning the shape defines land on the template's feature point of that meaning.
  for (const ImageFeature& f : image_features()) {
    const Vec3f found = (r.points[std::size_t(f.first)] + r.points[std::size_t(f.second)]) * 0.5f;
    const Vec3f offset = (r.offsets[std::size_t(f.first)] + r.offsets[std::size_t(f.second)]) * 0.5f;
    const Vec3f truth = t.mesh.vertices[t.vertex(std::string(f.name))];
    EXPECT_LT(norm(found + offset - truth), 0.12 * span) << f.name;
  }
  // The calibrated points (brows, eyelids) carry the template's own feature points exactly.
  for (const char* name : {"brow_mid_right", "eye_outer_left", "eye_inner_right"}) {
    int index = -1;
    for (const ImageFeature& f : image_features())
      if (f.name == name) index = f.first;
    ASSERT_GE(index, 0);
    EXPECT_LT(
        norm(r.points[std::size_t(index)] + r.offsets[std::size_t(index)] - t.mesh.vertices[t.vertex(name)]),
        1e-5 * span)
        << name;
  }
  // Mirror symmetry of the template: right and left outer eye corners at opposite x.
  EXPECT_NEAR(r.points[36].x, -r.points[45].x, 0.05 * span);
}

// Finds `face` as stored and in two poses, and checks that the same 51 inner points come back.
// `mm`: millimetres per unit of the mesh.
void expect_the_same_points_in_any_pose(const Mesh& face, double mm, const std::string& name) {
  const ImageLandmarks plain = find_image_landmarks(face.vertices, face.faces, detector(), &reference());
  ASSERT_TRUE(plain.found) << name;
  EXPECT_GT(dot(plain.front, Vec3f{0, 0, 1}), 0.95f) << name;
  EXPECT_GT(dot(plain.up, Vec3f{0, 1, 0}), 0.95f) << name;
  for (int i = kFirstInner; i < kPoints; ++i) EXPECT_TRUE(plain.hit[std::size_t(i)]) << name << " " << i;
  // +z up and facing +x, a thousandth of the size, far from the origin; then a turn about no axis of
  // the file, ten times larger.
  const std::vector<Pose> poses = {
      {{1, 1, 1}, 120, 0.001, {3, -2, 7}},          // a frame of the 24: x->y, y->z, z->x
      {{0.3, -0.8, 0.5}, 71, 10, {-500, 20, 1e4}},  // an arbitrary turn
  };
  for (const Pose& p : poses) {
    const Mesh m = posed(face, p);
    const ImageLandmarks found = find_image_landmarks(m.vertices, m.faces, detector(), &reference());
    ASSERT_TRUE(found.found) << name << ", " << p.degrees;
    // The last close-up is framed by the template's surface laid onto the scan's, the same frame in
    // every pose (its face box comes back within a hundredth of a millimetre): the detector sees the
    // same picture, and all 51 inner points come back within a millimetre.
    ASSERT_TRUE(plain.surface_framed && found.surface_framed) << name << ", " << p.degrees;
    for (int c = 0; c < 2; ++c)
      EXPECT_LT(mm * norm(p.undo(found.box[std::size_t(c)]) - plain.box[std::size_t(c)]), 0.01)
          << name << ": mm, face box corner " << c << ", pose of " << p.degrees << " degrees";
    double worst = 0;
    int worst_point = -1;
    for (int i = kFirstInner; i < kPoints; ++i) {
      const double d = mm * norm(p.undo(found.points[std::size_t(i)]) - plain.points[std::size_t(i)]);
      if (d > worst) worst = d, worst_point = i;
    }
    EXPECT_LT(worst, 1.0) << name << ": mm, point " << worst_point << ", pose of " << p.degrees << " degrees";
  }
}

TEST(ImageLandmarks, AFaceIsFoundTheSameWayInAnyOrientationScaleAndPlace) {
  expect_the_same_points_in_any_pose(stream::read_mesh(testing::data_path("facefuns/f26.ply")), 1, "f26");
  // Centimetres; its teeth, gums and eyeballs are separate parts, left out of the pictures, so the
  // inner lips and the eyes look into openings and take their rim (taken in any direction, the upper
  // inner lip's point 62 took the lower lip in one of these poses).
  expect_the_same_points_in_any_pose(stream::read_mesh(testing::data_path("ict-facekit/identity000.obj")), 10,
                                     "ICT identity000");
}

TEST(ImageLandmarks, ANoisyScanIsStillFramedByItsSurfaceAndItsPointsStayPut) {
  // m46 with every vertex moved at random by half an edge's length (standard deviation): the
  // template's surface, laid onto a rough one, circles instead of settling (with this seed it did not
  // settle in 60 steps), and must still be laid; a noisy face is not refused as no face.
  const Mesh clean = stream::read_mesh(testing::data_path("facefuns/m46.ply"));  // millimetres
  double edge = 0;
  for (const Tri& t : clean.faces) edge += norm(Vec3d(clean.vertices[t[1]] - clean.vertices[t[0]]));
  edge /= double(clean.faces.size());
  Mesh noisy = clean;
  std::mt19937 random(1);
  std::normal_distribution<float> normal(0.f, float(0.5 * edge));
  for (Vec3f& v : noisy.vertices) v += Vec3f{normal(random), normal(random), normal(random)};
  const ImageLandmarks a = find_image_landmarks(clean.vertices, clean.faces, detector(), &reference());
  const ImageLandmarks b = find_image_landmarks(noisy.vertices, noisy.faces, detector(), &reference());
  ASSERT_TRUE(a.found && b.found);
  EXPECT_TRUE(b.surface_framed);
  double sum = 0;
  for (int i = kFirstInner; i < kPoints; ++i)
    sum += norm(Vec3d(b.points[std::size_t(i)] - a.points[std::size_t(i)]));
  EXPECT_LT(sum / (kPoints - kFirstInner), 2.0) << "mm, the mean move of the 51 inner points";
}

// The annotated 68 points of the ICT-FaceKit identities: vertex indices, dlib's numbering.
std::vector<std::uint32_t> ict_annotation() {
  std::ifstream in(testing::data_path("ict-facekit/landmarks_68.csv"));
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::uint32_t> v;
  while (std::getline(in, line)) v.push_back(std::uint32_t(std::stoul(line.substr(line.find(',') + 1))));
  return v;
}

TEST(ImageLandmarks, TheDetectorsBiasIsCorrectedOnAnAnnotatedFace) {
  const std::vector<std::uint32_t> truth = ict_annotation();
  ASSERT_EQ(truth.size(), 68u);
  for (const char* name : {"identity003.obj", "identity008.obj"}) {
    const Mesh m = stream::read_mesh(testing::data_path(std::string("ict-facekit/") + name));  // cm
    ImageLandmarkOptions raw_options;
    raw_options.correct_bias = false;
    const ImageLandmarks raw =
        find_image_landmarks(m.vertices, m.faces, detector(), &reference(), raw_options);
    ImageLandmarkOptions options;
    options.reread_mouth_corners = false;  // the bias alone
    const ImageLandmarks found = find_image_landmarks(m.vertices, m.faces, detector(), &reference(), options);
    ASSERT_TRUE(raw.found && found.found) << name;
    // Correcting only moves the points, by the table in the face's frame.
    const FaceFrame frame = face_frame(raw);
    const std::array<Vec3f, kPoints> bias = detector_bias(raw.points, frame);
    for (int i = kFirstInner; i < kPoints; ++i)
      EXPECT_LT(norm(found.points[std::size_t(i)] - raw.points[std::size_t(i)] -
                     frame.to_scan(bias[std::size_t(i)])),
                1e-4f)
          << name << " point " << i;
    double sum = 0, worst = 0, raw_sum = 0;
    for (int i = kFirstInner; i < kPoints; ++i) {
      const Vec3f q = m.vertices[truth[std::size_t(i)]];
      const double e = 10 * norm(Vec3d(found.points[std::size_t(i)] - q));  // mm
      sum += e;
      worst = std::max(worst, e);
      raw_sum += 10 * norm(Vec3d(raw.points[std::size_t(i)] - q));
    }
    const int n = kPoints - kFirstInner;
    EXPECT_LT(sum / n, 2.5) << name << ": mean error in mm of the 51 inner points";
    EXPECT_LT(worst, 8.0) << name << ": largest error in mm";
    EXPECT_LT(sum, 0.5 * raw_sum) << name << ": the correction at least halves the error";
  }
}

TEST(ImageLandmarks, AMouthDrawnToOneSideHasItsCornersReadWhereTheLipsGrooveEnds) {
  // A smile drawn to the subject's right (mix 4 of expression_correspondence's seed 2): the detector
  // reads the right corner (48, and 60 inside it) short of where the mouth went; the lips' groove
  // ends at the corner. The neutral face's corners are left where they were read.
  const std::vector<std::uint32_t> truth = ict_annotation();
  ASSERT_EQ(truth.size(), 68u);
  const std::filesystem::path identity = testing::data_path("ict-facekit/identity004.obj");
  const bench::Expression drawn{"mix4", {{"mouthSmile_R", 0.71}, {"mouthRight", 0.80}}};
  Mesh m = stream::read_mesh(identity);  // cm
  const Mesh neutral = m;
  const std::vector<Vec3d> moved = bench::compose_positions(testing::data_dir(), identity, drawn);
  ASSERT_EQ(moved.size(), m.vertices.size());
  for (std::size_t i = 0; i < moved.size(); ++i) m.vertices[i] = Vec3f(moved[i]);
  ImageLandmarkOptions as_read;
  as_read.reread_mouth_corners = false;
  const ImageLandmarks read = find_image_landmarks(m.vertices, m.faces, detector(), &reference(), as_read);
  const ImageLandmarks found = find_image_landmarks(m.vertices, m.faces, detector(), &reference());
  ASSERT_TRUE(read.found && found.found);
  const auto error = [&](const ImageLandmarks& l, int i) {  // mm
    return 10 * norm(Vec3d(l.points[std::size_t(i)] - m.vertices[truth[std::size_t(i)]]));
  };
  EXPECT_GT(error(read, 48), 4.5) << "mm: the corner as the detector reads it";
  EXPECT_GT(found.corner_moved[0], 0.f);
  EXPECT_LT(error(found, 48), 2.0) << "mm: the corner at the groove's end";  // 8.2 as read, 0.75 here
  EXPECT_LT(error(found, 60), 2.5) << "mm: the inner corner moved with it";  // 9.1, 1.15
  EXPECT_LT(error(found, 54), std::max(2.5, error(read, 54) + 0.5)) << "mm: the other corner";
  for (int i = 0; i < 48; ++i)
    EXPECT_EQ(found.points[std::size_t(i)], read.points[std::size_t(i)]) << "point " << i;
  // The lips' other points on that side move with the corner; as read, their mean error was more.
  double lip = 0, lip_read = 0;
  for (const int i : {49, 59, 61, 67}) lip += error(found, i), lip_read += error(read, i);
  EXPECT_LT(lip, lip_read) << "mm, sum of 49, 59, 61 and 67";
  const ImageLandmarks still =
      find_image_landmarks(neutral.vertices, neutral.faces, detector(), &reference());
  ASSERT_TRUE(still.found);
  EXPECT_EQ(still.corner_moved[0], 0.f);
  EXPECT_EQ(still.corner_moved[1], 0.f);
}

TEST(ImageLandmarks, AFaceMaskUpsideDownIsFoundFromTheFrontNotItsHollowFromBehind) {
  // Seen from behind, a scan open at the back shows its hollow as a face (mirrored, scored as high as
  // the front): the search must keep the view that sees the surface's front.
  const Mesh face = stream::read_mesh(testing::data_path("facefuns/f26.ply"));  // faces +z, +y up
  const Pose upside_down{{0, 0, 1}, 180, 1, {0, 0, 0}};
  const Mesh m = posed(face, upside_down);
  const ImageLandmarks found = find_image_landmarks(m.vertices, m.faces, detector(), &reference());
  ASSERT_TRUE(found.found);
  EXPECT_GT(dot(found.front, Vec3f{0, 0, 1}), 0.95f);
  EXPECT_GT(dot(found.up, Vec3f{0, -1, 0}), 0.95f);
  for (int i = kFirstInner; i < kPoints; ++i) EXPECT_TRUE(found.hit[std::size_t(i)]) << i;
}

TEST(ImageLandmarks, AFaceInTheUsualPoseEndsTheSearchAfterItsFirstView) {
  // f26 faces +z with +y up: the first view tried looks at it along -z with +y up, the detector is
  // sure of the face there, and no other view is rendered (the close-ups are the other views counted).
  const Mesh face = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  const ImageLandmarks found = find_image_landmarks(face.vertices, face.faces, detector(), &reference());
  ASSERT_TRUE(found.found);
  EXPECT_GE(found.search_score, 1.0);
  EXPECT_EQ(found.views - found.refinements, 1);
  EXPECT_GT(dot(found.front, Vec3f{0, 0, 1}), 0.95f);
  EXPECT_GT(dot(found.up, Vec3f{0, 1, 0}), 0.95f);
}

TEST(ImageLandmarks, AFaceTheFirstViewIsNotSureOfGoesOnInBatchesOfFour) {
  // f26 turned a quarter about the view axis: the first view (along -z, +y up) sees it on its side,
  // which the frontal detector is not sure of, so the search goes on in batches of four views after
  // that one, and the view found holds the face upright (+x up).
  const Mesh face = stream::read_mesh(testing::data_path("facefuns/f26.ply"));
  const Pose quarter{{0, 0, 1}, 90, 1, {0, 0, 0}};
  const Mesh m = posed(face, quarter);
  const ImageLandmarks found = find_image_landmarks(m.vertices, m.faces, detector(), &reference());
  ASSERT_TRUE(found.found);
  EXPECT_EQ((found.views - found.refinements - 1) % 4, 0) << found.views << " " << found.refinements;
  EXPECT_GT(found.views - found.refinements, 1);
  EXPECT_GT(dot(found.front, Vec3f{0, 0, 1}), 0.95f);
  EXPECT_GT(std::abs(dot(found.up, Vec3f{1, 0, 0})), 0.95f);
}

TEST(ImageLandmarks, NoFaceIsFoundOnTheBunnyASphereOrAPlane) {
  const Mesh bunny = stream::read_mesh(testing::data_path("stanford-bunny.obj"));
  EXPECT_FALSE(find_image_landmarks(bunny.vertices, bunny.faces, detector(), &reference()).found);
  const Mesh ball = testing::sphere(5);
  EXPECT_FALSE(find_image_landmarks(ball.vertices, ball.faces, detector(), &reference()).found);
  const Mesh plane = testing::plane(40, 1);
  const ImageLandmarks flat = find_image_landmarks(plane.vertices, plane.faces, detector(), &reference());
  EXPECT_FALSE(flat.found);
  EXPECT_GT(flat.views, 100);  // every orientation was searched
}

}  // namespace
}  // namespace skinbank::landmarks
