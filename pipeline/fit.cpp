#include "pipeline/fit.h"

#include <algorithm>
#include <cstdlib>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <set>

#include "compute/landmarks/image_landmarks.h"
#include "compute/loop_subdivision.h"
#include "compute/mouth_closure.h"
#include "compute/self_intersection.h"
#include "compute/template_fairing.h"
#include "compute/vertex_clustering.h"
#include "core/error_context.h"
#include "core/json_text.h"
#include "pipeline/detail/process.h"
#include "pipeline/detail/read_ahead.h"
#include "pipeline/operation_options.h"
#include "pipeline/scan_landmarks.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"
#include "stream/scan_extent.h"

namespace skinbank::pipeline {
namespace {

std::optional<std::size_t> feature_index(const store::TemplateRecord& tmpl, std::string_view name) {
  for (std::size_t i = 0; i < tmpl.landmark_names.size(); ++i)
    if (tmpl.landmark_names[i] == name) return i;
  return std::nullopt;
}

// The template's eye-to-mouth distance from its named feature points (the midpoint of the outer eye
// corners to the midpoint of the mouth corners), or a fifth of its diagonal when it lacks them.
double template_eye_mouth(const store::TemplateRecord& tmpl) {
  const auto a = feature_index(tmpl, "eye_outer_right"), b = feature_index(tmpl, "eye_outer_left");
  const auto c = feature_index(tmpl, "mouth_corner_right"), d = feature_index(tmpl, "mouth_corner_left");
  if (a && b && c && d) {
    const auto& v = tmpl.mesh.vertices;
    const auto& at = tmpl.landmark_vertices;
    return norm(Vec3d(v[at[*a]] + v[at[*b]]) * 0.5 - Vec3d(v[at[*c]] + v[at[*d]]) * 0.5);
  }
  Box3f box;
  for (const Vec3f& p : tmpl.mesh.vertices) box.add(p);
  return 0.2 * box.diagonal();
}

// The distance of the landmarks from the template's feature vertices after the best similarity
// (landmarks::trimmed_rms), relative to the template's eye-mouth distance at that similarity's scale.
double landmark_residual(const store::TemplateRecord& tmpl, const FeatureMatch& m) {
  std::vector<Vec3d> from, to;
  for (std::size_t i = 0; i < m.template_vertices.size(); ++i) {
    from.push_back(Vec3d(tmpl.mesh.vertices[m.template_vertices[i]]));
    to.push_back(Vec3d(m.scan_points[i]));
  }
  const SimilarityTransform t = fit_similarity(from, to);
  return landmarks::trimmed_rms(t, from, to) / (t.scale * template_eye_mouth(tmpl));
}

struct ImageFit {
  FeatureMatch matches;
  store::LandmarkRecord record;
  double residual = 0, score = 0;
  int views = 0;
  //! The last close-up was framed by the template's face surface laid onto the scan's, how far
  //! (median, in eye-mouth distances) and over what fraction of the template's points.
  bool surface_settled = false, surface_framed = false;
  double surface_distance = 0, surface_met = 0;
  //! The template's own 68 points in its frame, moved by the detector's bias as the scan's are: where
  //! the fitted template puts each point the scan's pictures gave.
  std::array<Vec3f, landmarks::kPoints> template_points{};
  //! How far the jaw was found turned open from the template's, in radians (NaN: not measured).
  double jaw_angle = NAN;
  //! How far the mouth's corners 48 and 54 were moved to the lips' groove's ends, in eye-mouth
  //! distances (ImageLandmarks::corner_moved).
  std::array<float, 2> corner_moved{};
};

// Feature points from pictures of the proxy: the points the 68 image points give directly, and the
// rest from the template aligned onto those (similarity, then trimmed ICP while it agrees with them).
// The template's side of the image landmarks (landmarks::template_reference) depends on the template
// alone (and the detector's model, one per process): found once per process for each template. The
// first call computes it on a thread; callers wait for it once they need it.
std::shared_future<landmarks::TemplateReference> template_reference(const store::TemplateRecord& tmpl,
                                                                    const landmarks::FaceDetector& detector) {
  std::string key;
  auto append = [&key](const void* p, std::size_t n) { key.append(static_cast<const char*>(p), n); };
  append(tmpl.mesh.vertices.data(), tmpl.mesh.vertices.size() * sizeof(Vec3f));
  append(tmpl.mesh.faces.data(), tmpl.mesh.faces.size() * sizeof(Tri));
  append(tmpl.landmark_vertices.data(), tmpl.landmark_vertices.size() * sizeof(std::uint32_t));
  for (const std::string& name : tmpl.landmark_names) key += name + '\n';
  static std::mutex mutex;
  static std::map<std::string, std::shared_future<landmarks::TemplateReference>> cache;
  const std::lock_guard lock(mutex);
  auto it = cache.find(key);
  if (it == cache.end())
    it = cache
             .emplace(std::move(key), std::async(std::launch::async,
                                                 [mesh = tmpl.mesh, names = tmpl.landmark_names,
                                                  vertices = tmpl.landmark_vertices, &detector] {
                                                   return landmarks::template_reference(mesh, names, vertices,
                                                                                        detector);
                                                 })
                                          .share())
             .first;
  return it->second;
}

// A similarity from the template's feature vertices `from` onto the scan points `to`, refined by ICP of
// `part` (vertices of the template) onto the scan. ICP may slide along a face whose outline the
// template does not share: it is kept only while it stays within a tenth of the eye-mouth distance of
// the points it started from.
SimilarityTransform aligned_on(const std::vector<Vec3f>& part, const TriangleScene& scene,
                               std::span<const Vec3d> from, std::span<const Vec3d> to, double eye_mouth) {
  const SimilarityTransform initial = fit_similarity(from, to);
  Mesh points;
  points.vertices = part;
  AutoLandmarkOptions icp;
  icp.icp_iterations = 20;
  const SimilarityTransform refined = icp_landmarks(points, {}, scene, initial, icp).aligned;
  double drift = 0;
  for (std::size_t i = 0; i < from.size(); ++i) drift += squared_norm(refined.apply(from[i]) - to[i]);
  drift = std::sqrt(drift / double(from.size())) / (initial.scale * eye_mouth);
  return drift <= 0.1 ? refined : initial;
}

// The feature points no image point gives (the forehead, temples, cheeks, the nose's wings and below
// its tip, the chin, the jaw and the mentolabial groove) from the template laid on the scan, for every
// feature point not `given` (the others are in `position`). The template is laid on the skull: a
// similarity from the points no expression moves much (the eyes' corners and the nose), refined by ICP
// over the template above the nose's base. Its part below the mouth and in front of the jaw's angles
// is turned with the jaw, about the axis through the jaw's angles, by the angle that takes the
// template's lower lip to the scan's (*jaw_angle). Laid as a whole on every given point instead, the
// template followed whatever moved most: an open jaw tilted it and carried the temples and cheeks over
// the skin. A template without the named points this needs is laid as a whole.
std::vector<Vec3f> unseen_features(const store::TemplateRecord& tmpl, const TriangleScene& scene,
                                   std::span<const char> given, std::span<const Vec3f> position,
                                   double* jaw_angle) {
  const std::size_t n = tmpl.landmark_names.size();
  auto vertex = [&](std::size_t k) { return Vec3d(tmpl.mesh.vertices[tmpl.landmark_vertices[k]]); };
  auto snap = [&](const Vec3d& p) {
    const ClosestPoint c = scene.closest_point(Vec3f(p), INFINITY);
    return c.found ? c.point : Vec3f(p);
  };
  const double eye_mouth = template_eye_mouth(tmpl);
  std::vector<Vec3f> out(n);
  std::vector<Vec3d> from, to;
  for (const char* name : {"eye_outer_right", "eye_inner_right", "eye_inner_left", "eye_outer_left", "nasion",
                           "nose_tip", "subnasale"})
    if (const auto k = feature_index(tmpl, name); k && given[*k]) {
      from.push_back(vertex(*k));
      to.push_back(Vec3d(position[*k]));
    }
  const auto base_of_nose = feature_index(tmpl, "subnasale"), lip = feature_index(tmpl, "lip_lower_outer");
  const auto corner_r = feature_index(tmpl, "mouth_corner_right"),
             corner_l = feature_index(tmpl, "mouth_corner_left");
  const auto angle_r = feature_index(tmpl, "jaw_right"), angle_l = feature_index(tmpl, "jaw_left");
  if (from.size() < 5 || !base_of_nose || !lip || !corner_r || !corner_l || !angle_r || !angle_l) {
    from.clear(), to.clear();
    for (std::size_t k = 0; k < n; ++k)
      if (given[k]) from.push_back(vertex(k)), to.push_back(Vec3d(position[k]));
    const SimilarityTransform whole = aligned_on(tmpl.mesh.vertices, scene, from, to, eye_mouth);
    for (std::size_t k = 0; k < n; ++k)
      if (!given[k]) out[k] = snap(whole.apply(vertex(k)));
    *jaw_angle = NAN;
    return out;
  }
  std::vector<Vec3f> upper;
  for (const Vec3f& v : tmpl.mesh.vertices)
    if (v.y >= float(vertex(*base_of_nose).y)) upper.push_back(v);
  const SimilarityTransform skull = aligned_on(upper, scene, from, to, eye_mouth);

  // The jaw turns about the line through its angles (in the template's frame: +y up, +z to the front).
  const Vec3d hinge = vertex(*angle_r), axis = normalized(vertex(*angle_l) - hinge);
  auto across_axis = [&](const Vec3d& p) {
    const Vec3d r = p - hinge;
    return r - axis * dot(axis, r);
  };
  double angle = 0;
  if (given[*lip]) {
    const Vec3d a = across_axis(vertex(*lip)), b = across_axis(skull.inverse().apply(Vec3d(position[*lip])));
    // Bounded: a lower lip read farther above or below than a jaw can turn it is not followed.
    angle = std::clamp(std::atan2(dot(axis, cross(a, b)), dot(a, b)), -10 * M_PI / 180, 40 * M_PI / 180);
  }
  const double mouth_level = 0.5 * (vertex(*corner_r).y + vertex(*corner_l).y);
  const double c = std::cos(angle), s = std::sin(angle);
  for (std::size_t k = 0; k < n; ++k) {
    if (given[k]) continue;
    Vec3d x = vertex(k);
    if (x.y < mouth_level && x.z > hinge.z) {
      const Vec3d r = x - hinge;
      x = hinge + r * c + cross(axis, r) * s + axis * (dot(axis, r) * (1 - c));
    }
    out[k] = snap(skull.apply(x));
  }
  *jaw_angle = angle;
  return out;
}

// `proxy_scene` gives the proxy's BVH; it is asked for only once the pictures are done.
std::optional<ImageFit> image_fit(const store::TemplateRecord& tmpl, const Mesh& proxy,
                                  const std::function<const TriangleScene&()>& proxy_scene,
                                  std::optional<landmarks::FaceDetector>& detector_slot,
                                  const landmarks::ImageLandmarkOptions& lo, int* views) {
  const landmarks::FaceDetector& detector = *detector_slot;
  // The template's reference is found while the scan's orientation is searched.
  const std::shared_future<landmarks::TemplateReference> pending = template_reference(tmpl, detector);
  struct Wait {  // the reference's thread uses the detector: it must end before the detector does
    const std::shared_future<landmarks::TemplateReference>& f;
    ~Wait() { f.wait(); }
  } wait{pending};
  const landmarks::ImageLandmarks found = landmarks::find_image_landmarks(
      proxy.vertices, proxy.faces, detector, [&] { return &pending.get(); }, lo);
  const landmarks::TemplateReference& reference = pending.get();
  // The pictures are read and the reference is done: the detector's models (unless another detector
  // of the process shares them) go before the proxy's BVH is built.
  detector_slot.reset();
  trim_heap();
  *views = found.views;
  if (!found.found) return std::nullopt;
  const TriangleScene& scene = proxy_scene();
  ImageFit r;
  r.score = found.score;
  r.surface_settled = found.surface_settled;
  r.surface_framed = found.surface_framed;
  r.surface_distance = found.surface_distance;
  r.surface_met = found.surface_met;
  r.corner_moved = found.corner_moved;
  std::array<Vec3f, landmarks::kPoints> corrected;
  for (int i = 0; i < landmarks::kPoints; ++i)
    corrected[std::size_t(i)] = reference.points[std::size_t(i)] + reference.offsets[std::size_t(i)];
  landmarks::fit_points(corrected, found, &r.residual);
  landmarks::FaceFrame own{
      {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, float(landmarks::eye_mouth_distance(reference.points))};
  const std::array<Vec3f, landmarks::kPoints> bias = landmarks::detector_bias(reference.points, own);
  for (int i = 0; i < landmarks::kPoints; ++i)
    r.template_points[std::size_t(i)] =
        corrected[std::size_t(i)] + (lo.correct_bias ? own.to_scan(bias[std::size_t(i)]) : Vec3f{});

  // The feature points the image points give, snapped to the surface.
  std::vector<char> given(tmpl.landmark_names.size(), 0);
  std::vector<Vec3f> position(tmpl.landmark_names.size());
  std::size_t given_count = 0;
  for (const landmarks::ImageFeature& f : landmarks::image_features()) {
    const auto k = feature_index(tmpl, f.name);
    if (!k || !found.hit[std::size_t(f.first)] || !found.hit[std::size_t(f.second)]) continue;
    const Vec3f p = (found.points[std::size_t(f.first)] + found.points[std::size_t(f.second)]) * 0.5f;
    const ClosestPoint c = scene.closest_point(p, INFINITY);
    position[*k] = c.found ? c.point : p;
    given[*k] = 1;
    ++given_count;
  }
  if (given_count < 6) return std::nullopt;
  const std::vector<Vec3f> unseen = unseen_features(tmpl, scene, given, position, &r.jaw_angle);
  for (std::size_t k = 0; k < tmpl.landmark_names.size(); ++k) {
    if (!given[k]) position[k] = unseen[k];
    r.matches.template_vertices.push_back(tmpl.landmark_vertices[k]);
    r.matches.scan_points.push_back(position[k]);
  }
  r.record.image_points.assign(found.points.begin(), found.points.end());
  r.record.image_hit.assign(found.hit.begin(), found.hit.end());
  return r;
}

// The template's faces by lip, to locate an open mouth's points on their own lip (measure_points):
// the band that closes the mouth (store::TemplateRecord::mouth_closure), and the faces above and below
// the line through the band's corners (the template's frame: +y up).
struct LipFaces {
  enum Side : std::uint8_t { Upper = 0, Lower = 1, Corner = 2, Band = 3 };
  std::vector<Side> side;  //!< per template face; Corner stands for both lips (the mouth's corners)
};

std::optional<LipFaces> lip_faces(const store::TemplateRecord& tmpl) {
  const auto u = feature_index(tmpl, "lip_upper_inner"), l = feature_index(tmpl, "lip_lower_inner");
  if (!u || !l || tmpl.mouth_closure.empty()) return std::nullopt;
  const MouthClosure band = mouth_closure_rows(tmpl.mesh.faces, tmpl.mouth_closure,
                                               tmpl.landmark_vertices[*u], tmpl.landmark_vertices[*l]);
  if (band.empty() || band.corners.size() != 2) return std::nullopt;
  const Vec3d a(tmpl.mesh.vertices[band.corners[0]]), b(tmpl.mesh.vertices[band.corners[1]]);
  const Vec3d along = normalized(b - a), middle = (a + b) * 0.5;
  const Vec3d up = normalized(Vec3d{0, 1, 0} - along * along.y);
  LipFaces out;
  out.side.assign(tmpl.mesh.faces.size(), LipFaces::Upper);
  for (std::size_t f = 0; f < tmpl.mesh.faces.size(); ++f) {
    const Tri& t = tmpl.mesh.faces[f];
    const Vec3d centre = (Vec3d(tmpl.mesh.vertices[t[0]]) + Vec3d(tmpl.mesh.vertices[t[1]]) +
                          Vec3d(tmpl.mesh.vertices[t[2]])) /
                         3.0;
    if (dot(centre - middle, up) < 0) out.side[f] = LipFaces::Lower;
  }
  for (const std::uint32_t f : band.faces) out.side[f] = LipFaces::Band;
  return out;
}

// How far the scan's inner lips stand apart beyond the template's, in eye-mouth distances: over the
// three pairs of inner lip points that face each other (61-67, 62-66, 63-65), the mean distance of the
// scan's image points less that of the template's own. NaN when a ray missed one of them.
double inner_lips_apart(const std::array<Vec3f, landmarks::kPoints>& template_points,
                        const store::LandmarkRecord& found) {
  const std::vector<Vec3f>& scan = found.image_points;
  if (scan.size() != std::size_t(landmarks::kPoints)) return NAN;
  const double scan_unit = landmarks::eye_mouth_distance(scan),
               template_unit = landmarks::eye_mouth_distance(template_points);
  if (!(scan_unit > 0) || !(template_unit > 0)) return NAN;
  double sum = 0;
  for (const auto& [i, j] : {std::pair{61, 67}, {62, 66}, {63, 65}}) {
    if (!found.image_hit[std::size_t(i)] || !found.image_hit[std::size_t(j)]) return NAN;
    sum +=
        norm(Vec3d(scan[std::size_t(i)]) - Vec3d(scan[std::size_t(j)])) / scan_unit -
        norm(Vec3d(template_points[std::size_t(i)]) - Vec3d(template_points[std::size_t(j)])) / template_unit;
  }
  return sum / 3;
}

// Where on the base model a point of the template's surface lands: `p` is located on the template's
// nearest triangle by its barycentrics, and those are carried down the base's Loop steps (face f's
// children are 4f..4f+3, corner child k holding parent corner k, the middle child the edge points:
// loop_subdivision.h) to a base triangle, whose refined corners give the point.
// A scene of some of the template's faces gives their indices in the template as `face_index`.
Vec3f on_base(const Mesh& template_mesh, const TriangleScene& template_scene, int base_levels,
              std::span<const Tri> base_faces, std::span<const Vec3f> base, const Vec3f& p,
              std::span<const std::uint32_t> face_index = {}) {
  ClosestPoint c = template_scene.closest_point(p, INFINITY);
  if (!face_index.empty()) c.triangle = face_index[c.triangle];
  const Tri& t = template_mesh.faces[c.triangle];
  const Vec3d w = barycentric(Vec3d(c.point), Vec3d(template_mesh.vertices[t[0]]),
                              Vec3d(template_mesh.vertices[t[1]]), Vec3d(template_mesh.vertices[t[2]]));
  double w0 = w.x, w1 = w.y, w2 = w.z;
  std::size_t face = c.triangle;
  for (int level = 0; level < base_levels; ++level) {
    // The middle child (m0, m1, m2) unless one corner's weight is at least a half.
    int child = 3;
    std::array<double, 3> x{w0 + w1 - w2, w1 + w2 - w0, w0 + w2 - w1};
    if (w0 >= 0.5) {
      child = 0;  // (a, m0, m2)
      x = {2 * w0 - 1, 2 * w1, 2 * w2};
    } else if (w1 >= 0.5) {
      child = 1;  // (m0, b, m1)
      x = {2 * w0, 2 * w1 - 1, 2 * w2};
    } else if (w2 >= 0.5) {
      child = 2;  // (m2, m1, c)
      x = {2 * w0, 2 * w1, 2 * w2 - 1};
    }
    face = 4 * face + std::size_t(child);
    w0 = x[0], w1 = x[1], w2 = x[2];
  }
  const Tri& b = base_faces[face];
  return Vec3f(Vec3d(base[b[0]]) * w0 + Vec3d(base[b[1]]) * w1 + Vec3d(base[b[2]]) * w2);
}

// Each inner image point against where the fitted base puts the template's own point of the same
// meaning (FitCheck::point_distance). The fit follows the feature points the image points give, but
// most of the 51 points are not among them, and the base between the feature points lies on the scan:
// a point read on the tongue, or a lip dragged there by one misread point while its neighbours stay
// on the lip, stands off the base by what no RMS over all points shows.
//
// With the mouth held open (hold_open_mouth), the template's closure band spans the opening and is
// no lip: each lip's points are located on their own lip's faces, the band left out (LipFaces).
std::array<Vec3f, landmarks::kPoints> measure_points(
    const store::TemplateRecord& tmpl, const SubdivisionHierarchy& hierarchy, const BaseFit& fit,
    const std::array<Vec3f, landmarks::kPoints>& template_points, const store::LandmarkRecord& found,
    FitCheck& check, const LipFaces* lips = nullptr) {
  std::array<Vec3f, landmarks::kPoints> expected_points{};
  if (found.image_points.size() != std::size_t(landmarks::kPoints) || fit.base.empty())
    return expected_points;
  const TriangleScene template_scene(tmpl.mesh.vertices, tmpl.mesh.faces, TriangleScene::Build::Medium);
  struct Located {
    std::vector<Tri> faces;
    std::vector<std::uint32_t> index;  // into the template's faces
    std::optional<TriangleScene> scene;
  };
  std::array<Located, 3> located;  // LipFaces::Side: the upper lip, the lower lip, the corners
  if (lips)
    for (std::uint32_t f = 0; f < tmpl.mesh.faces.size(); ++f) {
      const LipFaces::Side side = lips->side[f];
      if (side == LipFaces::Band) continue;
      for (const LipFaces::Side into : {side, LipFaces::Corner}) {
        located[into].faces.push_back(tmpl.mesh.faces[f]);
        located[into].index.push_back(f);
      }
    }
  for (Located& l : located)
    if (!l.faces.empty()) l.scene.emplace(tmpl.mesh.vertices, l.faces, TriangleScene::Build::Medium);
  const double template_unit = landmarks::eye_mouth_distance(template_points);
  const double unit = fit.to_scan.scale * template_unit;
  if (!(unit > 0)) return expected_points;
  check.eye_mouth = unit;
  check.point_distance.assign(std::size_t(landmarks::kPoints), NAN);
  for (int i = landmarks::kFirstInner; i < landmarks::kPoints; ++i) {
    if (!found.image_hit[std::size_t(i)]) continue;
    // The template's mouth is closed: its inner lips meet on one line, and a point there is located
    // on its own lip, a little above or below the line, not on the other one.
    Vec3f at = template_points[std::size_t(i)];
    if (i >= 61 && i <= 63) at.y += 0.03f * float(template_unit);
    if (i >= 65 && i <= 67) at.y -= 0.03f * float(template_unit);
    const int side = (i >= 49 && i <= 53) || (i >= 61 && i <= 63)   ? LipFaces::Upper
                     : (i >= 55 && i <= 59) || (i >= 65 && i <= 67) ? LipFaces::Lower
                     : i >= 48                                      ? LipFaces::Corner
                                                                    : -1;
    const Located* own =
        side >= 0 && located[std::size_t(side)].scene ? &located[std::size_t(side)] : nullptr;
    const Vec3f expected =
        on_base(tmpl.mesh, own ? *own->scene : template_scene, hierarchy.base_levels(),
                hierarchy.base_faces(), fit.base, at, own ? own->index : std::span<const std::uint32_t>());
    expected_points[std::size_t(i)] = expected;
    check.point_distance[std::size_t(i)] =
        norm(Vec3d(found.image_points[std::size_t(i)]) - Vec3d(expected)) / unit;
  }
  return expected_points;
}

// The two points beside inner point i on its own contour (a brow, the nose's bridge or base, an eye,
// the outer or the inner lips): its neighbours, or the next two at an open contour's end.
std::array<int, 2> contour_neighbours(int i) {
  struct Contour {
    int first, last;
    bool closed;
  };
  static constexpr Contour contours[] = {{17, 21, false}, {22, 26, false}, {27, 30, false}, {31, 35, false},
                                         {36, 41, true},  {42, 47, true},  {48, 59, true},  {60, 67, true}};
  for (const Contour& c : contours) {
    if (i < c.first || i > c.last) continue;
    const int n = c.last - c.first + 1, k = i - c.first;
    if (c.closed) return {c.first + (k + n - 1) % n, c.first + (k + 1) % n};
    if (k == 0) return {i + 1, i + 2};
    if (k == n - 1) return {i - 1, i - 2};
    return {i - 1, i + 1};
  }
  return {-1, -1};
}

// A point far from where the fitted template puts it is re-examined. When the fit never followed it
// (it gives no feature point) and the points beside it on its contour lie where the template puts
// them, the detector or its ray misread that point alone (a spike of the scan, a hair, a speck on
// the lens): the fit stands, and the point is taken from it. A point the fit was given, or one whose
// neighbours stand off too (an open mouth that the template's closed one spans), says the base is
// wrong there; it stays, and the check refuses the fit.
void reexamine_points(const std::array<Vec3f, landmarks::kPoints>& expected, store::LandmarkRecord& found,
                      FitCheck& check) {
  if (check.point_distance.empty()) return;
  std::array<bool, landmarks::kPoints> gives_feature{};
  for (const landmarks::ImageFeature& f : landmarks::image_features())
    gives_feature[std::size_t(f.first)] = gives_feature[std::size_t(f.second)] = true;
  const auto agrees = [&](int j) { return check.point_distance[std::size_t(j)] <= kAgreeingPointDistance; };
  std::vector<int> lone;
  for (int i = landmarks::kFirstInner; i < landmarks::kPoints; ++i) {
    const double d = check.point_distance[std::size_t(i)];
    if (!(d > kMaxPointDistance) || gives_feature[std::size_t(i)]) continue;
    const std::array<int, 2> beside = contour_neighbours(i);
    if (agrees(beside[0]) && agrees(beside[1])) lone.push_back(i);
  }
  // Many misread points are no longer a misreading of one point each.
  if (lone.size() <= kMaxPointsTakenFromFit)
    for (const int i : lone) {
      check.taken_from_fit.push_back({i, check.point_distance[std::size_t(i)]});
      found.image_points[std::size_t(i)] = expected[std::size_t(i)];
    }
  for (int i = landmarks::kFirstInner; i < landmarks::kPoints; ++i) {
    const double d = check.point_distance[std::size_t(i)];
    const bool taken = std::any_of(check.taken_from_fit.begin(), check.taken_from_fit.end(),
                                   [&](const FitCheck::TakenPoint& t) { return t.point == i; });
    if (taken || std::isnan(d) || d <= check.worst_distance) continue;
    check.worst_distance = d;
    check.worst_point = i;
  }
}

}  // namespace

store::TemplateRecord load_template(const std::filesystem::path& mesh,
                                    const std::filesystem::path& landmarks) {
  store::TemplateRecord t;
  t.mesh = stream::read_mesh(mesh);
  t.source = mesh.filename().string();
  for (const stream::NamedVertex& nv : stream::read_template_landmarks(landmarks)) {
    if (nv.vertex >= t.mesh.vertices.size())
      throw FormatError(landmarks.string(), "feature point '" + nv.name + "' names vertex " +
                                                std::to_string(nv.vertex) + " but the template has " +
                                                std::to_string(t.mesh.vertices.size()) + " vertices");
    t.landmark_names.push_back(nv.name);
    t.landmark_vertices.push_back(nv.vertex);
  }
  if (t.landmark_names.size() < 6)
    throw FormatError(landmarks.string(), "at least 6 template feature points are needed");
  // The band that closes the mouth is told from the lips by their heights, which the fairing below
  // flattens: it is found on the template as given, and kept with it.
  if (const auto u = feature_index(t, "lip_upper_inner"), l = feature_index(t, "lip_lower_inner"); u && l)
    t.mouth_closure = find_mouth_closure(t.mesh, t.landmark_vertices[*u], t.landmark_vertices[*l]).faces;
  // Folds of the template (a closed mouth's curled inner lips) are faired before anything is fitted
  // to it; the bank stores the template as fitted.
  fair_template_folds(t.mesh);
  return t;
}

store::TemplateRecord load_template(const TemplateFiles& files) {
  return load_template(files.mesh, files.landmarks);
}

Projection parse_projection(const std::string& text) {
  if (text == "normal") return Projection::Normal;
  if (text == "cylindrical") return Projection::Cylindrical;
  throw OptionError("projection", "must be normal or cylindrical, not '" + text + "'");
}

const char* projection_name(Projection p) { return p == Projection::Cylindrical ? "cylindrical" : "normal"; }

void validate(const FitJobOptions& o) {
  fit_options().validate(o);
  if (o.up && o.front && norm(cross(parse_axis(*o.up, "up"), parse_axis(*o.front, "front"))) < 1e-3f)
    throw OptionError("front", "must not be parallel to up");
  // The files are opened as the readers will open them, so the error is theirs.
  for (const std::filesystem::path* p : {&o.scan, o.landmarks ? &*o.landmarks : nullptr}) {
    std::error_code ec;
    if (!p) continue;
    [[maybe_unused]] const auto size = std::filesystem::file_size(*p, ec);
    if (ec) throw FormatError(p->string(), "cannot open: " + ec.message());
  }
}

namespace {
//! run_fit's work; run_fit names the scan in the errors of the geometry code.
FitJobResult fit_against_template(const store::TemplateRecord& tmpl, const SubdivisionHierarchy& hierarchy,
                                  FitJobOptions& o, Progress* progress);
}  // namespace

std::string point_region(int i) {
  struct Part {
    int last;
    const char* name;
  };
  // dlib numbers from the picture's left: 17-21 is the subject's right brow, 36-41 its right eye.
  static constexpr Part parts[] = {{16, "jaw line"},
                                   {21, "brows: right brow"},
                                   {26, "brows: left brow"},
                                   {30, "nose: bridge"},
                                   {35, "nose: base"},
                                   {41, "eyes: right eye"},
                                   {47, "eyes: left eye"},
                                   {48, "mouth: right corner"},
                                   {53, "mouth: upper lip"},
                                   {54, "mouth: left corner"},
                                   {59, "mouth: lower lip"},
                                   {60, "mouth: right inner corner"},
                                   {63, "mouth: upper inner lip"},
                                   {64, "mouth: left inner corner"},
                                   {67, "mouth: lower inner lip"}};
  for (const Part& p : parts)
    if (i <= p.last) return p.name;
  return "point " + std::to_string(i);
}

std::string describe_fit(const FitJobResult& r) {
  char text[320];
  const FitCheck& c = r.check;
  std::string method = r.landmark_method;
  if (r.landmark_method == "image") {
    std::snprintf(text, sizeof text, "image (detector score %.2f)", c.detection_score);
    method = text;
  } else if (r.landmark_method == "icp") {
    method = "ICP from the up and front hints (no face found)";
  }
  if (std::isnan(c.residual))
    std::snprintf(text, sizeof text, "; fit quality %.2f (coverage %.2f)", c.quality, c.coverage);
  else
    std::snprintf(text, sizeof text, "; fit quality %.2f (coverage %.2f, landmark residual %.3f)", c.quality,
                  c.coverage, c.residual);
  std::string line = "landmarks: " + method + text;
  for (const FitCheck::TakenPoint& t : c.taken_from_fit) {
    std::snprintf(text, sizeof text,
                  "; %s (image point %d) was read %.2f of the eye-mouth distance off and is taken from "
                  "the fit",
                  point_region(t.point).c_str(), t.point, t.distance);
    line += text;
  }
  if (const auto image = r.parameters.find("image_landmarks");
      image != r.parameters.end() && image->contains("mouth_corners_moved")) {
    const nlohmann::json& moved = (*image)["mouth_corners_moved"];
    for (std::size_t side = 0; side < 2 && side < moved.size(); ++side)
      if (const double d = moved[side].get<double>(); d > 0) {
        std::snprintf(text, sizeof text,
                      "; mouth corner (image point %d) read again where the lips' groove ends, %.2f of the "
                      "eye-mouth distance from the detector's",
                      side == 0 ? 48 : 54, d);
        line += text;
      }
  }
  if (const auto mouth = r.parameters.find("mouth");
      mouth != r.parameters.end() && mouth->value("held_open", false)) {
    std::snprintf(
        text, sizeof text,
        "; mouth held open (inner lips %.2f of the eye-mouth distance apart beyond the template's): "
        "%llu base vertices of the band that closes the template's mouth span the opening, off the scan",
        mouth->value("inner_lips_apart", 0.0),
        static_cast<unsigned long long>(mouth->value("held_base_vertices", std::uint64_t(0))));
    line += text;
  }
  if (r.forced) line += "; FORCED past the check: " + c.problem;
  return line;
}

nlohmann::json fit_check_json(const FitCheck& check, const std::string& landmark_method, bool forced) {
  nlohmann::json taken = nlohmann::json::array();
  for (const FitCheck::TakenPoint& t : check.taken_from_fit) taken.push_back(t.point);
  return {{"landmark_method", landmark_method},
          {"fit_quality", json_number(check.quality)},
          {"fit_coverage", json_number(check.coverage)},
          {"landmark_residual", json_number(check.residual)},
          {"detection_score", json_number(check.detection_score)},
          {"worst_point", check.worst_point},
          {"worst_point_distance", json_number(check.worst_distance)},
          {"points_taken_from_fit", taken},
          {"base_crossing_pairs", check.crossing_pairs},
          {"forced", forced}};
}

nlohmann::json fit_check_json(const FitJobResult& r) {
  return fit_check_json(r.check, r.landmark_method, r.forced);
}

void record_fit_check(const FitJobResult& r, store::SubjectInfo& info) {
  info.fit_quality = r.check.quality;
  info.fit_coverage = r.check.coverage;
  info.landmark_residual = r.check.residual;
  info.detection_score = r.check.detection_score;
  info.landmark_method = r.landmark_method;
  info.forced = r.forced;
}

std::uint64_t auto_proxy_triangles(std::uint64_t triangles) {
  return std::clamp<std::uint64_t>(triangles / 8, 100'000, 250'000);
}

FitJobResult run_fit(const store::TemplateRecord& tmpl, const SubdivisionHierarchy& hierarchy,
                     FitJobOptions o, Progress* progress) {
  return with_file_context(o.scan.string(),
                           [&] { return fit_against_template(tmpl, hierarchy, o, progress); });
}

namespace {

// One fit's state, shared by its stages.
struct FitRun {
  const store::TemplateRecord& tmpl;
  const SubdivisionHierarchy& hierarchy;
  FitJobOptions& o;
  Progress* progress;
  FitJobResult r{};
  landmarks::ImageLandmarkOptions image_options{};
  std::optional<landmarks::FaceDetector> detector{};
  Mesh proxy{};
  FeatureMatch matches{};
  //! Image landmarks only: the template's own 68 points (ImageFit::template_points).
  std::optional<std::array<Vec3f, landmarks::kPoints>> template_points{};
  //! Image landmarks only: how far the inner lips stand apart (inner_lips_apart), and when they are
  //! open (more than kOpenLips), the template's faces by lip (the band held off the scan).
  double lips_apart = NAN;
  std::optional<LipFaces> open_lips{};

  void label(const char* text) const {
    if (progress) progress->set_label(text);
  }
};

void read_hints(FitRun& f) {
  FitJobOptions& o = f.o;
  if (o.up) f.image_options.up = o.auto_landmarks.up = parse_axis(*o.up, "`up`");
  if (o.front) f.image_options.front = o.auto_landmarks.front = parse_axis(*o.front, "`front`");
  if (o.up && o.front && norm(cross(o.auto_landmarks.up, o.auto_landmarks.front)) < 1e-3f)
    throw InvalidInput("`up` and `front` must not be parallel");
}

// Refinement casts rays against a proxy of the scan, never the scan itself: one streaming pass gives
// the bounds and counts, a second feeds the out-of-core vertex clustering (Lindstrom 2000). A scan of
// at most proxy_triangles triangles is its own proxy, exactly.
void read_proxy(FitRun& f) {
  const FitJobOptions& o = f.o;
  FitJobResult& r = f.r;
  auto reader = stream::MeshReader::open(o.scan);
  if (const std::string ignored = stream::ignored_attributes_message(reader->info(), o.attributes);
      !ignored.empty())
    (f.progress ? *f.progress : quiet_progress()).warn(ignored);
  const std::uint64_t nv = reader->info().vertex_count;
  if (nv == 0) throw FormatError(o.scan.string(), "the scan has no vertices");
  f.label("reading scan (bounds)");
  std::uint64_t nt = 0;
  {  // the buffers of this pass are freed before the clustering's
    std::vector<Vec3f> vbuf(1 << 16);
    std::uint64_t done = 0;
    stream::ScanExtent extent(nv);
    while (std::size_t n = reader->read_vertices(vbuf)) {
      for (std::size_t i = 0; i < n; ++i) r.scan_box.add(vbuf[i]);
      extent.add(std::span<const Vec3f>(vbuf.data(), n));
      done += n;
    }
    if (done != nv) throw FormatError(o.scan.string(), "fewer vertices than the header declares");
    extent.check(r.scan_box, *reader);
    std::vector<Tri> tbuf;
    while (true) {
      tbuf.clear();
      const std::size_t n = reader->read_triangles(tbuf, 1 << 16);
      if (n == 0) break;
      nt += n;
    }
  }
  if (nt == 0) throw FormatError(o.scan.string(), "the scan has no triangles");
  r.scan_vertices = nv;
  r.scan_triangles = nt;
  f.label("simplifying scan into the refinement proxy");
  const std::uint64_t target = o.proxy_triangles > 0 ? o.proxy_triangles : auto_proxy_triangles(nt);
  VertexClustering clustering(r.scan_box, nv, nt, ClusteringOptions{target});
  reader->rewind_vertices();
  reader->rewind_triangles();
  // Parsing the next chunk overlaps clustering this one.
  read_ahead<std::vector<Vec3f>>(
      [&](std::vector<Vec3f>& chunk) {
        chunk.resize(std::size_t(1) << 14);
        chunk.resize(reader->read_vertices(chunk));
        return !chunk.empty();
      },
      [&](const std::vector<Vec3f>& chunk) { clustering.add_vertices(chunk); });
  read_ahead<std::vector<Tri>>(
      [&](std::vector<Tri>& chunk) { return reader->read_triangles(chunk, std::size_t(1) << 14) > 0; },
      [&](const std::vector<Tri>& chunk) { clustering.add_triangles(chunk); });
  f.proxy = clustering.extract();
  r.proxy_triangles = f.proxy.faces.size();
  r.scan_diagonal = r.scan_box.diagonal();
}

void file_landmarks(FitRun& f) {
  const FitJobOptions& o = f.o;
  FitJobResult& r = f.r;
  std::map<std::string, std::uint32_t> by_name;
  for (std::size_t i = 0; i < f.tmpl.landmark_names.size(); ++i)
    by_name[f.tmpl.landmark_names[i]] = f.tmpl.landmark_vertices[i];
  for (const stream::NamedPoint& p : read_scan_landmarks(*o.landmarks, o.scan)) {
    stream::check_landmark_near(o.landmarks->string(), p.name, p.position, r.scan_box);
    auto it = by_name.find(p.name);
    if (it == by_name.end()) {
      std::string names;
      for (const std::string& n : f.tmpl.landmark_names) names += (names.empty() ? "" : ", ") + n;
      throw InvalidInput(o.landmarks->string() + ": landmark '" + p.name +
                         "' is not a feature point of the template (" + f.tmpl.source +
                         "); its names are: " + names);
    }
    f.matches.template_vertices.push_back(it->second);
    f.matches.scan_points.push_back(p.position);
    r.landmarks_used.push_back(p);
  }
  if (f.matches.template_vertices.size() < 6)
    throw InvalidInput(o.landmarks->string() + ": " + std::to_string(f.matches.template_vertices.size()) +
                       " landmarks match the template's feature points; at least 6 are needed");
  r.landmark_method = "file";
  r.check.residual = landmark_residual(f.tmpl, f.matches);
}

void take_image_landmarks(FitRun& f, ImageFit& image, int views) {
  FitJobResult& r = f.r;
  r.landmark_method = "image";
  f.matches = std::move(image.matches);
  r.landmarks = std::move(image.record);
  r.check.residual = image.residual;
  r.check.detection_score = image.score;
  f.template_points = image.template_points;
  r.parameters["image_landmarks"] = {{"views", views},
                                     {"score", image.score},
                                     {"surface_settled", image.surface_settled},
                                     {"surface_framed", image.surface_framed},
                                     {"surface_distance", image.surface_distance},
                                     {"surface_met", image.surface_met},
                                     {"jaw_angle_degrees", image.jaw_angle * 180 / M_PI},
                                     {"mouth_corners_moved", image.corner_moved}};
  // On a face, the template's face surface settles on the scan from where the points put it; where it
  // finds no place to rest, the detector took something else for a face (docs/design-notes.md).
  if (!image.surface_settled) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "the template's face surface finds no place on the scan where the face was found "
                  "(detector score %.2f)",
                  image.score);
    r.check.problem = text;
  }
}

void automatic_landmarks(FitRun& f, const std::function<const TriangleScene&()>& scene) {
  const FitJobOptions& o = f.o;
  FitJobResult& r = f.r;
  r.automatic = true;
  f.label("finding the face (image landmarks)");
  int views = 0;
  std::optional<ImageFit> image = image_fit(f.tmpl, f.proxy, scene, f.detector, f.image_options, &views);
  f.detector.reset();  // the shape model (about 90 MB) is not needed after this
  if (image) {
    take_image_landmarks(f, *image, views);
  } else if (o.force) {
    f.label("estimating landmarks (ICP)");
    const AutoLandmarks a = estimate_landmarks(f.tmpl.mesh, f.tmpl.landmark_vertices, f.proxy.vertices,
                                               scene(), o.auto_landmarks);
    r.landmark_method = "icp";
    f.matches.template_vertices = f.tmpl.landmark_vertices;
    f.matches.scan_points = a.points;
    r.check.residual = NAN;  // ICP's points are the template's own, moved: no evidence of a face
    r.check.problem = "no face found in " + std::to_string(views) + " pictures of the scan";
    r.parameters["auto_landmarks"] = {{"icp_iterations", a.iterations}, {"icp_rms", a.icp_rms}};
  } else {
    throw FitRefused(o.scan.string() + ": no face found in " + std::to_string(views) +
                     " pictures of the scan (every orientation" +
                     std::string(o.up || o.front ? " the `up`/`front` hints allow" : "") +
                     "): give its landmarks with `landmarks` (a CSV name,x,y,z or MeshLab .pp file; "
                     "`skinbank landmarks` lists the names), or `force` to fit by ICP from `up`/`front`");
  }
  for (std::size_t i = 0; i < f.matches.scan_points.size(); ++i)
    r.landmarks_used.push_back({f.tmpl.landmark_names[i], f.matches.scan_points[i]});
}

// Whether the fitted base crosses itself (FitCheck::crossing_pairs): the fold guard keeps each face
// from turning over against its RBF shape, but two sheets of the base can still pass through each
// other, a closed template's lips where the scan's lips roll into the mouth. Such a base looks right
// in an RMS and is not a surface; every transfer onto it and exaggeration of it carries the fold.
void find_crossings(FitRun& f) {
  FitCheck& check = f.r.check;
  const std::vector<Tri>& faces = f.hierarchy.base_faces();
  const SelfIntersections crossing = find_self_intersections(f.r.fit.base, faces, 1);
  check.crossing_pairs = crossing.pairs;
  if (crossing.examples.empty() || f.tmpl.landmark_names.empty()) return;
  // The first pair's first face, on the template.
  const std::size_t parent = ancestor_face(crossing.examples.front().first, f.hierarchy.base_levels());
  const Tri& t = f.tmpl.mesh.faces[parent];
  const Vec3d middle = (Vec3d(f.tmpl.mesh.vertices[t[0]]) + Vec3d(f.tmpl.mesh.vertices[t[1]]) +
                        Vec3d(f.tmpl.mesh.vertices[t[2]])) /
                       3.0;
  double nearest = INFINITY;
  for (std::size_t k = 0; k < f.tmpl.landmark_names.size(); ++k) {
    const double d = squared_norm(Vec3d(f.tmpl.mesh.vertices[f.tmpl.landmark_vertices[k]]) - middle);
    if (d < nearest) nearest = d, check.crossing_near = f.tmpl.landmark_names[k];
  }
}

// A closed template's mouth is a band of faces between its inner lips. On a scan whose mouth is open
// the RBF stretches the band across the opening (its rows follow the inner lips' feature points), and
// projected onto the scan it would land on the teeth, the tongue or the back of the mouth, and drag the
// lips' rims in with it. So when the inner lips stand apart (more than kOpenLips beyond the template's)
// the band's own base vertices keep their RBF place across the opening (FeatureMatch::held_faces), and
// the point check locates each lip's points on their own lip (measure_points).
void hold_open_mouth(FitRun& f) {
  if (!f.template_points || !f.o.open_mouths) return;
  f.lips_apart = inner_lips_apart(*f.template_points, f.r.landmarks);
  if (!(f.lips_apart > kOpenLips)) return;
  f.open_lips = lip_faces(f.tmpl);
  if (f.open_lips) f.matches.held_faces = f.tmpl.mouth_closure;
}

// The fit-quality check: the base must lie on the scan, the landmarks must have a face's proportions
// (a similarity cannot absorb a misplaced or mirrored point), each image point must lie where the
// fitted template puts it, and the base must not cross itself.
void judge_fit(FitRun& f) {
  FitJobResult& r = f.r;
  FitCheck& check = r.check;
  find_crossings(f);
  // Held vertices (an open mouth's band) are off the scan by design, not for want of a surface.
  check.coverage =
      r.fit.base.size() <= r.fit.held ? 0 : double(r.fit.projected) / double(r.fit.base.size() - r.fit.held);
  // ICP's landmarks are the template's own points moved: no evidence of a face, so no quality either
  // (a single triangle under the template "covers" most of it).
  check.quality = r.landmark_method == "icp" ? 0.0
                  : std::isnan(check.residual)
                      ? check.coverage
                      : std::min(check.coverage, 1 - check.residual / kResidualScale);
  check.quality = std::max(check.quality, 0.0);
  if (check.problem.empty() && check.quality < kMinFitQuality) {
    char text[256];
    if (check.coverage < kMinFitQuality)
      std::snprintf(text, sizeof text,
                    "fit quality %.2f < %.2f: only %.0f%% of the base model lies on the scan", check.quality,
                    kMinFitQuality, 100 * check.coverage);
    else
      std::snprintf(
          text, sizeof text,
          "fit quality %.2f < %.2f: the landmarks are %.0f%% of the eye-mouth distance off a face's "
          "proportions",
          check.quality, kMinFitQuality, 100 * check.residual);
    check.problem = text;
  }
  if (check.problem.empty() && check.worst_distance > kMaxPointDistance) {
    char length[64], text[320];
    const double distance = check.worst_distance * check.eye_mouth;
    if (std::isfinite(f.o.millimetres_per_unit))
      std::snprintf(length, sizeof length, "%.1f mm", distance * f.o.millimetres_per_unit);
    else
      std::snprintf(length, sizeof length, "%.3g in the scan's units", distance);
    std::snprintf(text, sizeof text,
                  "%s (image point %d) is %.2f of the eye-mouth distance (%s) from where the fitted "
                  "template puts it, more than %.2f",
                  point_region(check.worst_point).c_str(), check.worst_point, check.worst_distance, length,
                  kMaxPointDistance);
    check.problem = text;
  }
  if (check.problem.empty() && check.crossing_pairs > 0) {
    char text[256];
    std::snprintf(text, sizeof text, "the base model crosses itself: %llu pairs of its faces meet, near %s",
                  static_cast<unsigned long long>(check.crossing_pairs), check.crossing_near.c_str());
    check.problem = text;
  }
  check.passed = check.problem.empty();
  if (!check.passed) {
    if (!f.o.force)
      throw FitRefused(f.o.scan.string() + ": the fit is not trustworthy (" + check.problem +
                       "): check the scan, give its landmarks with `landmarks`, or `force` to keep it");
    r.forced = true;
  }
}

void record_parameters(FitRun& f) {
  const FitJobOptions& o = f.o;
  FitJobResult& r = f.r;
  if (!r.check.point_distance.empty()) {
    nlohmann::json taken = nlohmann::json::array();
    for (const FitCheck::TakenPoint& t : r.check.taken_from_fit)
      taken.push_back({{"point", t.point}, {"distance", t.distance}});
    r.parameters["point_check"] = {{"worst_point", r.check.worst_point},
                                   {"worst_distance", r.check.worst_distance},
                                   {"max_distance", kMaxPointDistance},
                                   {"taken_from_fit", taken}};
  }
  if (f.template_points)
    r.parameters["mouth"] = {{"inner_lips_apart", f.lips_apart},
                             {"held_open", f.open_lips.has_value()},
                             {"held_base_vertices", r.fit.held}};
  r.parameters["base_crossing_pairs"] = r.check.crossing_pairs;
  r.parameters["landmarks"] = o.landmarks ? o.landmarks->filename().string() : std::string("automatic");
  r.parameters["landmark_method"] = r.landmark_method;
  r.parameters["up"] = o.up.value_or("searched");
  r.parameters["front"] = o.front.value_or("searched");
  r.parameters["projection"] = projection_name(o.projection);
  r.parameters["max_projection"] = o.fit.max_projection;
  r.parameters["normal_agreement"] = o.fit.min_normal_agreement;
  r.parameters["footprint"] = o.fit.footprint;
  r.parameters["rbf_kernel"] = "multiquadric";
  r.parameters["rbf_stiffness_scale"] = o.fit.rbf.stiffness_scale;  // of the nearest-centre distance
  r.parameters["base_levels"] = f.hierarchy.base_levels();
  r.parameters["proxy_triangles"] = r.proxy_triangles;
  r.parameters["refined_vertices"] = r.fit.projected;
  r.parameters["kept_rbf_vertices"] = r.fit.kept;
  r.parameters["unfolded_vertices"] = r.fit.unfolded;    // stepped back by the fold guard (of the kept ones)
  r.parameters["uncrossed_vertices"] = r.fit.uncrossed;  // and by the crossing guard
  r.parameters["min_feature_spacing"] = o.fit.min_feature_spacing;
  r.parameters["spread_feature_points"] = r.fit.spread_features;  // RBF targets moved apart
}

FitJobResult fit_against_template(const store::TemplateRecord& tmpl, const SubdivisionHierarchy& hierarchy,
                                  FitJobOptions& o, Progress* progress) {
  FitRun f{tmpl, hierarchy, o, progress};
  o.fit.projection = o.projection;
  read_hints(f);
  // The face model is large (about 100 MB): it loads while the scan is read.
  if (!o.landmarks)
    f.detector.emplace(landmarks::default_shape_model(), landmarks::FaceDetector::Loading::Background);
  read_proxy(f);
  trim_heap();  // the clustering's buffers
  // Refinement casts about a hundred thousand rays: a fast (medium-quality) build. It is built once
  // the landmarks' pictures are done, so that it is not held beside their own scene of the proxy.
  std::optional<TriangleScene> proxy_scene;
  const auto built_scene = [&]() -> const TriangleScene& {
    if (!proxy_scene) {
      f.label("building proxy BVH");
      proxy_scene.emplace(f.proxy.vertices, f.proxy.faces, TriangleScene::Build::Medium);
    }
    return *proxy_scene;
  };

  FitJobResult& r = f.r;
  if (o.landmarks)
    file_landmarks(f);
  else
    automatic_landmarks(f, built_scene);
  const TriangleScene& scene = built_scene();
  for (const stream::NamedPoint& p : r.landmarks_used) {
    r.landmarks.names.push_back(p.name);
    r.landmarks.positions.push_back(p.position);
  }
  if (o.landmarks_out) stream::write_landmarks(*o.landmarks_out, r.landmarks_used);

  f.label("fitting base model");
  hold_open_mouth(f);
  r.fit = fit_base_model(tmpl.mesh, f.matches, hierarchy, scene, o.fit);
  r.distances = distances_to_scan(r.fit.base, scene);
  if (f.template_points) {
    const auto expected = measure_points(tmpl, hierarchy, r.fit, *f.template_points, r.landmarks, r.check,
                                         f.open_lips ? &*f.open_lips : nullptr);
    reexamine_points(expected, r.landmarks, r.check);
  }
  judge_fit(f);
  record_parameters(f);
  // Moving keeps the buffers the scene points into alive until the scene is gone.
  if (o.keep_proxy) r.proxy = std::move(f.proxy);
  return std::move(r);
}

}  // namespace

FitScanResult fit_scan(const FitScanOptions& o, Progress& progress) {
  validate(o.fit);
  if (o.output) stream::format_from_extension(*o.output);  // a bad output name fails before the fit
  stream::InputFiles inputs{{o.fit.scan, "scan"},
                            {o.template_files.mesh, "template"},
                            {o.template_files.landmarks, "template landmark file"}};
  if (o.fit.landmarks) inputs.add(*o.fit.landmarks, "landmark file");
  if (o.output) inputs.check_output(*o.output, "-o");
  if (o.fit.landmarks_out) inputs.check_output(*o.fit.landmarks_out, "`landmarks_out`");
  const store::TemplateRecord tmpl = load_template(o.template_files);
  const SubdivisionHierarchy hierarchy(tmpl.mesh, o.fit.base_levels, 0);
  progress.set_label("fitting");
  FitScanResult r;
  r.fit = run_fit(tmpl, hierarchy, o.fit, &progress);
  r.base_faces = hierarchy.base_faces();
  if (o.output) stream::write_mesh(*o.output, Mesh{r.fit.fit.base, r.base_faces});
  return r;
}

}  // namespace skinbank::pipeline
