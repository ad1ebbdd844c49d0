#include "compute/landmarks/image_landmarks.h"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <optional>
#include <string>

#include "compute/landmarks/detail/lips_groove.h"
#include "compute/render/render_scene.h"
#include "compute/render/renderer.h"
#include "compute/vertex_normals.h"
#include "core/errors.h"

namespace skinbank::landmarks {
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr int kRolls = 8;  // in-plane turns of 45 degrees

// An orthographic camera: picture pixel (px, py) (centre of pixel (c, r) at c + 0.5, r + 0.5) is the
// ray through center + right * (px - size/2) * pixel + up * (size/2 - py) * pixel along forward. It is
// the renderer's camera for a focus of radius pixel * size / 2 on a square picture.
struct ViewCamera {
  Vec3f right, up, forward, center;
  float pixel = 0;
  std::uint32_t size = 0;

  Point2 project(const Vec3f& q) const {
    const float h = 0.5f * float(size);
    return {h + dot(q - center, right) / pixel, h - dot(q - center, up) / pixel};
  }
  Vec3f origin(Point2 p) const {
    const float h = 0.5f * float(size);
    return center + right * ((p.x - h) * pixel) + up * ((h - p.y) * pixel);
  }
};

ViewCamera make_camera(const Vec3f& forward, const Vec3f& up_hint, const Vec3f& center, float radius,
                       std::uint32_t size) {
  ViewCamera c;
  c.forward = normalized(forward);
  Vec3f up = up_hint - c.forward * dot(up_hint, c.forward);
  if (norm(up) < 1e-3f) up = std::abs(c.forward.y) > 0.9f ? Vec3f{0, 0, -1} : Vec3f{0, 1, 0};
  c.right = normalized(cross(c.forward, normalized(up)));
  c.up = cross(c.right, c.forward);
  c.center = center;
  c.size = size;
  c.pixel = 2.f * radius / float(size);
  return c;
}

// `samples` per pixel side: the search pictures take one (the detector needs the face's shape, not its
// edges to a fraction of a pixel), the close-ups the points are read from two.
GreyImage render_grey(const render::RenderScene& scene, const ViewCamera& cam, std::uint32_t samples) {
  render::RenderOptions o;
  o.width = o.height = cam.size;
  o.samples = samples;
  o.view.direction = cam.forward;
  o.view.up = cam.up;
  o.focus = render::Focus{cam.center, 0.5f * cam.pixel * float(cam.size)};
  o.background = {0, 0, 0, 255};
  o.surface = {210, 205, 200, 255};
  o.back_face = {90, 90, 90, 255};  // holes look dark, as in a photograph
  o.specular = 0.1f;
  const render::Image rgba = render::render(scene, o);
  GreyImage g;
  g.width = rgba.width;
  g.height = rgba.height;
  g.pixels.resize(std::size_t(g.width) * g.height);
  for (std::size_t i = 0; i < g.pixels.size(); ++i) {
    const std::uint8_t* p = &rgba.rgba[4 * i];
    g.pixels[i] = std::uint8_t((299 * p[0] + 587 * p[1] + 114 * p[2] + 500) / 1000);
  }
  return g;
}

// What the ray through picture point p (from `depth` before the picture's plane) meets first: its
// depth along the view, and whether that face is turned towards the camera.
struct ViewHit {
  bool hit = false, front = false;
  float t = INFINITY;
};
ViewHit view_hit(const render::RenderScene& scene, const ViewCamera& cam, Point2 p, float depth) {
  render::SurfaceHit hit;
  if (!scene.intersect(cam.origin(p) - cam.forward * depth, cam.forward, 0.f, 2.f * depth, hit)) return {};
  const auto vertices = scene.vertices();
  const Tri& t = scene.faces()[hit.triangle];
  const Vec3f n = cross(vertices[t[1]] - vertices[t[0]], vertices[t[2]] - vertices[t[0]]);
  return {true, dot(n, cam.forward) < 0, hit.t};
}

// Darkens the inside of an open mouth, as a photograph shows it. The detector's model was trained on
// photographs, where an open mouth's inside is dark; in a grey picture of a surface the tongue and the
// mouth's floor are lit like skin, and the model reads the lower lip on the tongue (and the ray of
// that point then meets the mouth's floor, centimetres behind the lip). A pixel lies inside an
// opening when the surface is nearer the camera than it, by a margin, in at least 6 of 8 directions
// around it within a twelfth of the picture (the rim encloses it); a cheek beside the nose has nearer
// surface on one side only, a fold on two. It is darkened in proportion to that margin, fully at a
// twenty-fifth of the picture's width (the depth `back_project` calls far behind). Only within
// `region` (picture pixels: left, top, right, bottom), the mouth's neighbourhood: eye sockets and
// nostrils keep the shading the template's calibration and the detector's bias were measured with.
void darken_openings(const render::RenderScene& scene, const ViewCamera& cam, float depth,
                     const std::array<float, 4>& region, GreyImage& g) {
  const std::uint32_t n = cam.size;
  if (g.width != n || g.height != n) return;
  auto clamped = [n](float v) { return std::uint32_t(std::clamp(v, 0.f, float(n))); };
  const std::uint32_t x0 = clamped(region[0]), y0 = clamped(region[1]), x1 = clamped(region[2]),
                      y1 = clamped(region[3]);
  if (x0 >= x1 || y0 >= y1) return;
  const int reach = std::max(4, int(n / 12));
  const std::uint32_t tx0 = x0 > std::uint32_t(reach) ? x0 - std::uint32_t(reach) : 0,
                      ty0 = y0 > std::uint32_t(reach) ? y0 - std::uint32_t(reach) : 0,
                      tx1 = std::min(n, x1 + std::uint32_t(reach)),
                      ty1 = std::min(n, y1 + std::uint32_t(reach));
  std::vector<float> t(std::size_t(n) * n, INFINITY);
  // A row's rays are parallel neighbours: cast together, in Embree's packets. They are view_hit's rays.
  tbb::parallel_for(ty0, ty1, [&](std::uint32_t y) {
    std::vector<render::Ray> rays(tx1 - tx0);
    for (std::uint32_t x = tx0; x < tx1; ++x)
      rays[x - tx0] = {cam.origin({float(x) + 0.5f, float(y) + 0.5f}) - cam.forward * depth, cam.forward, 0.f,
                       2.f * depth};
    std::vector<render::SurfaceHit> hits(rays.size());
    std::vector<std::uint8_t> met(rays.size());
    scene.intersect(rays, hits, met);
    for (std::size_t i = 0; i < rays.size(); ++i)
      if (met[i]) t[std::size_t(y) * n + tx0 + i] = hits[i].t;
  });
  const float full = float(n) * cam.pixel / 25.f;
  constexpr int kDx[8] = {1, 1, 0, -1, -1, -1, 0, 1}, kDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};
  // nearest[k] at a region pixel p: the least depth at p + r * (kDx[k], kDy[k]), r = 1..reach, within
  // the picture (INFINITY where none is met). How much nearer the surface is in direction k, the
  // largest of here - t over those pixels, is here - nearest[k]: rounding is monotonic, so the
  // difference from the least depth is the largest difference. Each direction's minima come from one
  // pass along its lines through the region (a window minimum by a monotonic queue), not reach reads
  // per pixel.
  const std::uint32_t rw = x1 - x0, rh = y1 - y0;
  std::array<std::vector<float>, 8> nearest;
  tbb::parallel_for(0, 8, [&](int k) {
    std::vector<float>& out = nearest[std::size_t(k)];
    out.assign(std::size_t(rw) * rh, INFINITY);
    const int dx = kDx[k], dy = kDy[k];
    auto in_region = [&](int x, int y) { return x >= int(x0) && x < int(x1) && y >= int(y0) && y < int(y1); };
    auto depth_at = [&](int x, int y) {
      return x < 0 || y < 0 || x >= int(n) || y >= int(n) ? INFINITY : t[std::size_t(y) * n + std::size_t(x)];
    };
    std::vector<float> line;
    std::vector<std::uint32_t> queue;  // indices into line, their depths increasing from the front
    for (std::uint32_t sy = y0; sy < y1; ++sy)
      for (std::uint32_t sx = x0; sx < x1; ++sx) {
        // A line starts at a region pixel whose neighbour behind it (against the direction) is not
        // in the region.
        if (in_region(int(sx) - dx, int(sy) - dy)) continue;
        std::uint32_t inside = 0;
        while (in_region(int(sx) + int(inside) * dx, int(sy) + int(inside) * dy)) ++inside;
        const std::uint32_t length = inside + std::uint32_t(reach);
        line.resize(length);
        for (std::uint32_t i = 0; i < length; ++i)
          line[i] = depth_at(int(sx) + int(i) * dx, int(sy) + int(i) * dy);
        // From the line's far end back: before i is read, the queue holds the window i + 1 .. i + reach.
        queue.clear();
        std::size_t front = 0;
        for (std::uint32_t i = length; i-- > 0;) {
          if (i + 1 < length) {
            while (queue.size() > front && line[queue.back()] >= line[i + 1]) queue.pop_back();
            queue.push_back(i + 1);
          }
          while (queue.size() > front && queue[front] > i + std::uint32_t(reach)) ++front;
          if (i < inside) {
            const int x = int(sx) + int(i) * dx, y = int(sy) + int(i) * dy;
            out[std::size_t(y - int(y0)) * rw + std::size_t(x - int(x0))] =
                queue.size() > front ? line[queue[front]] : INFINITY;
          }
        }
      }
  });
  std::vector<float> margin(std::size_t(n) * n, 0.f);
  tbb::parallel_for(y0, y1, [&](std::uint32_t y) {
    for (std::uint32_t x = x0; x < x1; ++x) {
      const float here = t[std::size_t(y) * n + x];
      if (!std::isfinite(here)) continue;
      std::array<float, 8> nearer{};
      for (int k = 0; k < 8; ++k)
        nearer[std::size_t(k)] =
            std::max(0.f, here - nearest[std::size_t(k)][std::size_t(y - y0) * rw + std::size_t(x - x0)]);
      std::nth_element(nearer.begin(), nearer.begin() + 2, nearer.end());
      margin[std::size_t(y) * n + x] = nearer[2];  // nearer by at least this in 6 of the 8 directions
    }
  });
  // A closed mouth's line and the corners' creases are shallow: a picture without an opening as deep
  // as `full` is left as it is.
  if (!(*std::max_element(margin.begin(), margin.end()) >= full)) return;
  for (std::uint32_t y = y0; y < y1; ++y)
    for (std::uint32_t x = x0; x < x1; ++x) {
      const float dark = std::clamp(margin[std::size_t(y) * n + x] / full, 0.f, 1.f);
      std::uint8_t& p = g.pixels[std::size_t(y) * n + x];
      p = std::uint8_t(float(p) * (1.f - 0.85f * dark) + 0.5f);
    }
}

// The neighbourhood of the mouth in a picture of `cam`, from the points found so far: the outer lips'
// box, grown by 0.3 eye-mouth distances to the sides and above (but not above the nose's base, 33) and
// by 0.6 below, where an opening jaw takes the lower lip.
std::array<float, 4> mouth_region(const ViewCamera& cam, const ImageLandmarks& found) {
  std::array<float, 4> r{INFINITY, INFINITY, -INFINITY, -INFINITY};
  for (int i = 48; i < 60; ++i) {
    if (!found.hit[std::size_t(i)]) continue;
    const Point2 q = cam.project(found.points[std::size_t(i)]);
    r = {std::min(r[0], q.x), std::min(r[1], q.y), std::max(r[2], q.x), std::max(r[3], q.y)};
  }
  const float em = float(eye_mouth_distance(found.points)) / cam.pixel;
  if (!(r[0] <= r[2]) || !(em > 0)) return {0, 0, 0, 0};
  float top = r[1] - 0.3f * em;
  if (found.hit[33]) top = std::max(top, cam.project(found.points[33]).y + 0.05f * em);
  return {r[0] - 0.3f * em, top, r[2] + 0.3f * em, r[3] + 0.6f * em};
}

// Where an opening's rim lies from a point of the eyes or the inner lips that looks into it, in a
// picture of the face upright (x right, y down): up from an upper lid (37, 38, 43, 44) or the upper
// inner lip (61-63), down from a lower one (40, 41, 46, 47; the lower lip 55-59, 65-67), outwards or inwards
// along the picture's rows from a corner (36 and 45 outer, 39 and 42 inner; 60 and 64 the mouth's). (0, 0):
// the nearest rim in any direction.
Point2 rim_direction(int i) {
  if ((i >= 37 && i <= 38) || (i >= 43 && i <= 44) || (i >= 61 && i <= 63)) return {0, -1};
  if ((i >= 40 && i <= 41) || (i >= 46 && i <= 47) || (i >= 55 && i <= 59) || (i >= 65 && i <= 67))
    return {0, 1};
  if (i == 36 || i == 42 || i == 60)
    return {-1, 0};  // the picture's left: 36 is the right eye's outer corner
  if (i == 39 || i == 45 || i == 64) return {1, 0};
  return {0, 0};
}

// The points a ray may pass an opening's rim at: the jaw line (a silhouette, past which the ray meets
// the neck or nothing), the eyes, the lower lip and the inner lips. A lower lip point read inside an open
// mouth would meet its floor or the tongue; the upper outer lip is not asked (under the nose, the nose's
// tip is far nearer than the lip on some faces).
bool may_look_into_an_opening(int i) { return i < 17 || (i >= 36 && i <= 47) || i >= 55; }

// Carries the points of a detection in a picture of `cam` back to the surface.
// A point may look into an opening (an eye or a mouth left open, a hole of the scan): its ray misses,
// meets a back face seen through the opening, or meets a surface far behind the skin around it. It
// then takes the nearest point around it in the picture that lies on that skin, which is the
// opening's rim. "Far behind" is more than a twenty-fifth of the picture's width behind the nearest
// surface within a sixtieth of the picture's width (about 9 and 4 mm in a close-up of a face); it is
// asked of the points that can look into an opening (may_look_into_an_opening()), not of the brows,
// nose and outer lips: under the nose the nose's tip is that much nearer on some faces and not on
// others, and the point there would jump onto the nose by a hair's difference. `face_up` (a close-up, the
// face upright in the picture): a point of the eyes or the inner lips takes the rim in its own direction
// (rim_direction()), so that a point midway across an open mouth does not take the upper or the lower
// lip, nor an eye's corner the upper or the lower lid, by a hair's difference.
void back_project(const render::RenderScene& scene, const ViewCamera& cam, const FaceDetection& d,
                  float depth, ImageLandmarks& out, bool face_up = false) {
  // Depth along the view of the surface under p (front faces only), or infinity.
  auto front_depth = [&](Point2 p) {
    const ViewHit h = view_hit(scene, cam, p, depth);
    return h.front ? h.t : INFINITY;
  };
  auto ring = [](Point2 p, float r, int k, int n) {
    const float a = 2.f * kPi * float(k) / float(n);
    return Point2{p.x + r * std::cos(a), p.y + r * std::sin(a)};
  };
  const float behind = float(cam.size) * cam.pixel / 25.f;
  const float near_radius = std::max(2.f, float(cam.size) / 60.f);
  const int rings = std::max(2, int(cam.size / 20));
  for (int i = 0; i < kPoints; ++i) {
    const Point2 p = d.points[std::size_t(i)];
    const float t0 = front_depth(p);
    float skin = t0;
    for (int k = 0; k < 16; ++k) skin = std::min(skin, front_depth(ring(p, near_radius, k, 16)));
    // An inner lip point lies on its lip, whose outer edge (the middle of the outer lip's three middle
    // points' depths, so that one read off the lip does not count) is skin it is judged by too: in a
    // small opening (lips pushed into a funnel) everything within the near radius lies behind the lips,
    // and the point would be read on the back of the mouth.
    if ((i >= 61 && i <= 63) || (i >= 65 && i <= 67)) {
      std::array<float, 3> lip{};
      for (int k = 0; k < 3; ++k)
        lip[std::size_t(k)] = front_depth(d.points[std::size_t((i <= 63 ? 50 : 56) + k)]);
      std::sort(lip.begin(), lip.end());
      skin = std::min(skin, lip[1]);
    }
    Point2 at = p;
    float t = t0;
    // A ray that meets nothing, nor does any around it, is off the surface: it stays a miss.
    if ((!std::isfinite(t0) && std::isfinite(skin)) ||
        (may_look_into_an_opening(i) && !(t0 <= skin + behind))) {
      t = INFINITY;
      const Point2 toward = rim_direction(i);
      if (face_up && (toward.x != 0 || toward.y != 0))
        for (float r = 0.25f; r <= float(rings) && !std::isfinite(t); r += 0.25f) {
          const Point2 q{p.x + r * toward.x, p.y + r * toward.y};
          const float tq = front_depth(q);
          if (tq <= skin + behind) {
            t = tq;
            at = q;
          }
        }
      for (int r = 1; r <= rings && !std::isfinite(t); ++r)
        for (int k = 0, n = 8 * r; k < n; ++k) {
          const Point2 q = ring(p, float(r), k, n);
          const float tq = front_depth(q);
          if (tq <= skin + behind && tq < t) {
            t = tq;
            at = q;
          }
        }
    }
    out.hit[std::size_t(i)] = std::isfinite(t);
    if (!std::isfinite(t)) {
      out.points[std::size_t(i)] = cam.origin(at);
      continue;
    }
    // The depth of the surface under a disc of two pixels: the mean of the middle half of the depths
    // met at its centre and on two rings. Where the surface turns away from the view (under the nose,
    // at a lid) a point moved by a fraction of a pixel moves its single hit by much more, and at a
    // crease (an eye's corner) its ray may slip past the edge onto a surface far behind; the middle
    // half follows neither.
    std::array<float, 17> under{};
    int n = 0;
    under[std::size_t(n++)] = t;
    for (const float r : {1.f, 2.f})
      for (int k = 0; k < 8; ++k) {
        const float tq = front_depth(ring(at, r, k, 8));
        if (tq <= skin + behind) under[std::size_t(n++)] = tq;
      }
    std::sort(under.begin(), under.begin() + n);
    double middle = 0;
    const int drop = n / 4;
    for (int k = drop; k < n - drop; ++k) middle += under[std::size_t(k)];
    middle /= double(n - 2 * drop);
    out.points[std::size_t(i)] = cam.origin(at) + cam.forward * float(middle - depth);
  }
}

// Whether the face in `box` (of a picture of `cam`) is the surface's front: the rays through a grid
// over the middle of the box meet more faces turned towards the camera than away. A scan open at the
// back (a face mask) seen from behind shows its hollow as a face to the detector (the hollow-face
// illusion), mirrored and as sure as the true one.
bool seen_from_front(const render::RenderScene& scene, const ViewCamera& cam, const FaceDetection& box,
                     float depth) {
  int front = 0, back = 0;
  constexpr int kGrid = 5;
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      const float fx = 0.2f + 0.6f * (float(i) + 0.5f) / kGrid, fy = 0.2f + 0.6f * (float(j) + 0.5f) / kGrid;
      const Point2 p{box.left + fx * (box.right - box.left), box.top + fy * (box.bottom - box.top)};
      const ViewHit h = view_hit(scene, cam, p, depth);
      if (h.hit) ++(h.front ? front : back);
    }
  return front > back;
}

// The camera's up turned about its axis by `roll` eighths of a turn.
Vec3f face_up(const ViewCamera& cam, int roll) {
  const float a = float(roll) * kPi / 4.f;
  return normalized(cam.up * std::cos(a) + cam.right * std::sin(a));
}

Vec3f unit(const Vec3d& v) { return Vec3f(normalized(v)); }

// The scan's main surface: its connected pieces (by shared vertices) of at least a twentieth of the
// largest one's area. Small separate parts (eyelashes, eyeballs, teeth of a model; floating noise of
// a scan) are left out of the pictures: landmarks lie on the skin, and a lash line drawn over an eye
// reads as a closed eye.
std::vector<Tri> main_surface(std::span<const Vec3f> v, std::span<const Tri> faces) {
  std::vector<std::uint32_t> parent(v.size());
  for (std::uint32_t i = 0; i < parent.size(); ++i) parent[i] = i;
  auto root = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Tri& t : faces)
    for (int k = 1; k < 3; ++k) {
      const std::uint32_t a = root(t[0]), b = root(t[std::size_t(k)]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  std::vector<double> area(v.size(), 0.0);
  for (const Tri& t : faces)
    area[root(t[0])] += 0.5 * norm(cross(Vec3d(v[t[1]] - v[t[0]]), Vec3d(v[t[2]] - v[t[0]])));
  const double largest = *std::max_element(area.begin(), area.end());
  std::vector<Tri> kept;
  for (const Tri& t : faces)
    if (area[root(t[0])] >= 0.05 * largest) kept.push_back(t);
  return kept;
}

// The template's face box carried onto a close-up by the face's similarity.
FaceDetection carried_box(const TemplateReference& reference, const SimilarityTransform& t,
                          const ViewCamera& cam, const FaceDetection& detected) {
  const Point2 a = cam.project(t.apply(reference.box[0])), b = cam.project(t.apply(reference.box[1]));
  FaceDetection box = detected;
  box.left = std::min(a.x, b.x);
  box.right = std::max(a.x, b.x);
  box.top = std::min(a.y, b.y);
  box.bottom = std::max(a.y, b.y);
  return box;
}

// The similarity that lays the template's face surface (reference.surface_points and normals) onto
// the scan's, from `t`: Gauss-Newton on the distances from each template point to the tangent plane
// of the surface its normal meets within `reach` (a front face), each weighted by 1 / (1 + (d /
// soft)^2), so that where the face differs from the template (a longer nose, an open mouth) it pulls
// little, and tapered to 0 towards the reach and towards a normal 60 degrees off the template's, so
// that a point coming into reach or turning away changes the fit by little. Its result is a function
// of the surface: from any start near it the same frame is reached (to a ten-thousandth of the face),
// where the detector's points move with the picture's sampling grid. The update is taken about the
// points' middle c: y -> k R(w) (y - c) + c + d. nullopt when under a third of the points meet the
// surface or it does not settle.
struct SurfaceFit {
  SimilarityTransform transform;
  double median_distance = 0;  //!< of the points that met the surface, in eye-mouth distances
  double met = 0;              //!< the fraction of the template's points that met it
};
std::optional<SurfaceFit> align_to_surface(const render::RenderScene& scene,
                                           const TemplateReference& reference, SimilarityTransform t,
                                           double span) {
  const std::size_t n = reference.surface_points.size();
  if (n < 12 || !(span > 0)) return std::nullopt;
  const double reach = 0.25 * span, soft = 0.1 * span;
  const auto positions = scene.vertices();
  const auto normals = scene.normals();
  const auto faces = scene.faces();
  std::vector<Vec3d> x(n), q(n), m(n);
  std::vector<double> agree(n);
  std::vector<std::uint8_t> met(n);
  double largest = INFINITY;
  for (int step = 0; step < 100 && largest >= 1e-6; ++step) {
    // Settled to a ten-thousandth of the face in 60 steps, or not settling at all (steps over a
    // hundredth): done. Between the two, it circles (on a noisy scan, points coming into reach and
    // going keep it from settling): 40 more steps, each shorter by a fifth, end it within that circle.
    if (step == 60 && (largest < 1e-4 || largest > 1e-2)) break;
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
      met[i] = 0;
      agree[i] = 0;
      x[i] = t.apply(Vec3d(reference.surface_points[i]));
      const Vec3d d = normalized(t.apply_linear(Vec3d(reference.surface_normals[i])));
      render::SurfaceHit hit;
      if (!scene.intersect(Vec3f(x[i] + d * reach), Vec3f(-d), 0.f, float(2 * reach), hit)) return;
      const Tri& f = faces[hit.triangle];
      const double u = hit.u, v = hit.v, w = 1 - u - v;
      const Vec3d normal = Vec3d(normals[f[0]]) * w + Vec3d(normals[f[1]]) * u + Vec3d(normals[f[2]]) * v;
      if (!(norm(normal) > 0)) return;
      q[i] = Vec3d(positions[f[0]]) * w + Vec3d(positions[f[1]]) * u + Vec3d(positions[f[2]]) * v;
      m[i] = normalized(normal);
      const double along = (double(hit.t) - reach) / reach;  // -1 to 1 over the ray
      agree[i] =
          std::clamp((dot(m[i], d) - 0.5) / 0.3, 0.0, 1.0) * std::pow(std::max(0.0, 1 - along * along), 2);
      met[i] = agree[i] > 0;
    });
    std::size_t count = 0;
    Vec3d c{};
    for (std::size_t i = 0; i < n; ++i)
      if (met[i]) {
        c += x[i];
        ++count;
      }
    if (3 * count < n) return std::nullopt;
    c = c / double(count);
    Eigen::Matrix<double, 7, 7> a = Eigen::Matrix<double, 7, 7>::Zero();
    Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      if (!met[i]) continue;
      const Vec3d r = (x[i] - c) / span;  // lever arm in units of the face: columns of one size
      const double d = dot(x[i] - q[i], m[i]) / span;
      const double w = agree[i] / (1.0 + (d * span / soft) * (d * span / soft));
      const Vec3d turn = cross(r, m[i]);
      Eigen::Matrix<double, 7, 1> j;
      j << turn.x, turn.y, turn.z, m[i].x, m[i].y, m[i].z, dot(r, m[i]);
      a.noalias() += w * j * j.transpose();
      b.noalias() += w * d * j;
    }
    a.diagonal().array() += 1e-9 * a.trace();
    Eigen::Matrix<double, 7, 1> e = a.ldlt().solve(-b);
    if (!e.allFinite()) return std::nullopt;
    largest = e.cwiseAbs().maxCoeff();
    if (largest > 0.1) e *= 0.1 / largest;  // at most about 6 degrees, a tenth of the face, 10% a step
    if (step >= 60) {
      e *= std::pow(0.8, step - 59);
      largest = e.cwiseAbs().maxCoeff();
    }
    const Eigen::Vector3d w(e[0], e[1], e[2]);
    const double angle = w.norm();
    const Eigen::Matrix3d turn =
        angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    SimilarityTransform u;
    u.scale = 1 + e[6];
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) u.rotation[std::size_t(3 * r + k)] = turn(r, k);
    u.translation = c + Vec3d{e[3], e[4], e[5]} * span - u.apply_linear(c);
    t = u.compose(t);
  }
  // Settled to a ten-thousandth of the face: the same frame to a hundredth of a close-up's pixel.
  if (!(largest < 1e-4)) return std::nullopt;
  SurfaceFit fit;
  fit.transform = t;
  std::vector<double> distance;
  for (std::size_t i = 0; i < n; ++i)
    if (met[i]) distance.push_back(std::abs(dot(x[i] - q[i], m[i])) / span);
  fit.met = double(distance.size()) / double(n);
  if (distance.empty()) return std::nullopt;
  std::nth_element(distance.begin(), distance.begin() + distance.size() / 2, distance.end());
  fit.median_distance = distance[distance.size() / 2];
  return fit;
}

// Moves the points read on a close-up of `cam` to where the template's own feature points say the
// detector's points belong: each by its offset (TemplateReference::offsets) carried by the face's
// similarity, in the picture's plane.
void move_by_offsets(const TemplateReference& reference, const SimilarityTransform& t, const ViewCamera& cam,
                     FaceDetection& shape) {
  for (int i = 0; i < kPoints; ++i) {
    const Vec3f shift = Vec3f(t.apply_linear(Vec3d(reference.offsets[std::size_t(i)])));
    shape.points[std::size_t(i)].x += dot(shift, cam.right) / cam.pixel;
    shape.points[std::size_t(i)].y -= dot(shift, cam.up) / cam.pixel;
  }
}

std::array<Vec3f, 2> box_corners(const ViewCamera& cam, const FaceDetection& f) {
  return {cam.origin({f.left, f.top}), cam.origin({f.right, f.bottom})};
}

struct Candidate {
  double score = -INFINITY;
  int direction = -1;
  FaceDetection box;
};

}  // namespace

std::span<const ImageFeature> image_features() {
  // dlib's points are numbered from the picture's left: 36-41 is the subject's right eye.
  static constexpr ImageFeature table[] = {
      {"glabella", 21, 22},           {"nasion", 27, 27},
      {"nose_tip", 30, 30},           {"subnasale", 33, 33},
      {"eye_outer_right", 36, 36},    {"eye_inner_right", 39, 39},
      {"eye_upper_right", 37, 38},    {"eye_lower_right", 40, 41},
      {"eye_inner_left", 42, 42},     {"eye_outer_left", 45, 45},
      {"eye_upper_left", 43, 44},     {"eye_lower_left", 46, 47},
      {"brow_outer_right", 17, 17},   {"brow_mid_right", 19, 19},
      {"brow_inner_right", 21, 21},   {"brow_inner_left", 22, 22},
      {"brow_mid_left", 24, 24},      {"brow_outer_left", 26, 26},
      {"mouth_corner_right", 48, 48}, {"mouth_corner_left", 54, 54},
      {"lip_upper_outer", 51, 51},    {"lip_upper_inner", 62, 62},
      {"lip_lower_inner", 66, 66},    {"lip_lower_outer", 57, 57},
  };
  return table;
}

double eye_mouth_distance(std::span<const Vec3f> p) {
  const Vec3f eyes = (p[36] + p[45]) * 0.5f, mouth = (p[48] + p[54]) * 0.5f;
  return norm(eyes - mouth);
}

FaceFrame face_frame(const ImageLandmarks& found) {
  FaceFrame f;
  f.front = normalized(found.front);
  f.up = normalized(found.up - f.front * dot(found.up, f.front));
  f.right = cross(f.up, f.front);
  f.unit = float(eye_mouth_distance(found.points));
  return f;
}

std::array<double, kShapeValues> shape_descriptor(std::span<const Vec3f> points, const FaceFrame& frame) {
  Vec3d centroid;
  for (int i = kFirstInner; i < kPoints; ++i) centroid += Vec3d(points[std::size_t(i)]);
  centroid = centroid / double(kPoints - kFirstInner);
  std::array<double, kShapeValues> d{};
  for (int i = kFirstInner; i < kPoints; ++i) {
    const Vec3f local = frame.to_face(Vec3f(Vec3d(points[std::size_t(i)]) - centroid));
    const std::size_t k = std::size_t(3 * (i - kFirstInner));
    d[k] = local.x, d[k + 1] = local.y, d[k + 2] = local.z;
  }
  return d;
}

namespace {
// kBiasModes, kBiasMean, kBiasModeVectors, kBiasModeScale, kBiasModeLimit, kBiasCoefficients.
#include "compute/landmarks/detector_bias.inc"
}  // namespace

std::array<Vec3f, kPoints> detector_bias(std::span<const Vec3f> points, const FaceFrame& frame) {
  std::array<double, kBiasModes + 1> weight{};
  weight[0] = 1;
  if (frame.unit > 0) {
    const std::array<double, kShapeValues> d = shape_descriptor(points, frame);
    for (int k = 0; k < kBiasModes; ++k) {
      double c = 0;
      for (int j = 0; j < kShapeValues; ++j) c += (d[std::size_t(j)] - kBiasMean[j]) * kBiasModeVectors[k][j];
      // A shape beyond what the faces learned from spanned gets the correction of their extreme.
      weight[std::size_t(k) + 1] = std::clamp(c / kBiasModeScale[k], -kBiasModeLimit[k], kBiasModeLimit[k]);
    }
  }
  std::array<Vec3f, kPoints> bias{};
  for (int i = kFirstInner; i < kPoints; ++i) {
    Vec3d b;
    for (int k = 0; k <= kBiasModes; ++k) {
      const double* row = &kBiasCoefficients[std::size_t(k)][std::size_t(3 * i)];
      b += weight[std::size_t(k)] * Vec3d{row[0], row[1], row[2]};
    }
    bias[std::size_t(i)] = Vec3f(b);
  }
  return bias;
}

double trimmed_rms(const SimilarityTransform& t, std::span<const Vec3d> from, std::span<const Vec3d> to) {
  std::vector<double> d(from.size());
  for (std::size_t i = 0; i < from.size(); ++i) d[i] = squared_norm(t.apply(from[i]) - to[i]);
  std::sort(d.begin(), d.end());
  const std::size_t kept = std::max<std::size_t>(1, (d.size() * 3 + 3) / 4);
  double sum = 0;
  for (std::size_t i = 0; i < kept; ++i) sum += d[i];
  return std::sqrt(sum / double(kept));
}

SimilarityTransform fit_points(std::span<const Vec3f> reference, const ImageLandmarks& found, double* rms) {
  if (reference.size() != std::size_t(kPoints))
    throw InvalidInput("image landmarks: the template's points must be 68");
  std::vector<Vec3d> from, to;
  for (int i = kFirstInner; i < kPoints; ++i)
    if (found.hit[std::size_t(i)]) {
      from.push_back(Vec3d(reference[std::size_t(i)]));
      to.push_back(Vec3d(found.points[std::size_t(i)]));
    }
  if (from.size() < 6) throw SolverError("image landmarks: fewer than 6 points of the face met the surface");
  const SimilarityTransform t = fit_similarity(from, to);
  if (rms) *rms = trimmed_rms(t, from, to) / (t.scale * eye_mouth_distance(reference));
  return t;
}

ImageLandmarks find_image_landmarks(std::span<const Vec3f> vertices, std::span<const Tri> faces,
                                    const FaceDetector& detector, const TemplateReference* reference,
                                    const ImageLandmarkOptions& o) {
  return find_image_landmarks(
      vertices, faces, detector, [reference] { return reference; }, o);
}

ImageLandmarks find_image_landmarks(std::span<const Vec3f> vertices, std::span<const Tri> faces,
                                    const FaceDetector& detector,
                                    const std::function<const TemplateReference*()>& get_reference,
                                    const ImageLandmarkOptions& o) {
  if (o.search_size < 64 || o.search_size > 4096 || o.detail_size < 64 || o.detail_size > 4096)
    throw InvalidInput("image landmarks: picture sizes must be between 64 and 4096 pixels");
  if (!(o.detail_radius > 0.5f) || o.refinements < 1)
    throw InvalidInput("image landmarks: the close-up radius must exceed 0.5 and refinements be at least 1");
  if (faces.empty()) throw InvalidInput("image landmarks: the scan has no faces");
  // The search runs while the detector's models are resident, so its scene takes the compact BVH.
  const render::RenderScene scene(std::vector<Vec3f>(vertices.begin(), vertices.end()),
                                  main_surface(vertices, faces), render::SceneOptions{.compact = true});
  const Box3f& box = scene.bounds();
  const Vec3f middle = box.center();
  const float radius = 0.5f * box.diagonal();
  const float depth = 2.f * box.diagonal() + 1e-20f;

  // The search views: directions the camera looks along (the cube's 6 faces first, then its 12 edges
  // and 8 corners), each with the rolls the hints allow.
  const bool has_front = o.front.has_value(), has_up = o.up.has_value();
  const Vec3f front = has_front ? normalized(*o.front) : Vec3f{0, 0, 1};
  const Vec3f up = has_up ? normalized(*o.up) : Vec3f{0, 1, 0};
  const Vec3f camera_up = up;
  const float near = std::cos(50.f * kPi / 180.f);
  std::vector<ViewCamera> cameras;
  std::vector<int> axis_count;
  for (int ones = 1; ones <= 3; ++ones)
    for (int x = -1; x <= 1; ++x)
      for (int y = -1; y <= 1; ++y)
        for (int z = -1; z <= 1; ++z) {
          if (std::abs(x) + std::abs(y) + std::abs(z) != ones) continue;
          const Vec3f d = normalized(Vec3f{float(x), float(y), float(z)});
          if (has_front && dot(-d, front) < near) continue;
          if (has_up && std::abs(dot(d, up)) > std::sin(50.f * kPi / 180.f)) continue;
          cameras.push_back(make_camera(d, camera_up, middle, radius, o.search_size));
          axis_count.push_back(ones);
        }
  if (has_front && cameras.empty()) {
    cameras.push_back(make_camera(-front, camera_up, middle, radius, o.search_size));
    axis_count.push_back(1);
  }
  // Stages: the 24 axis-aligned frames (face directions, quarter turns); the other directions,
  // quarter turns; every direction at the eighth turns between. The search stops after a stage that
  // found a face the detector is sure of.
  // Each view is rendered with the camera turned, not the picture: the lights are fixed to the camera,
  // so a turned picture would light the face from another side (from below, for a face upside down in
  // the file), which the detector reads less surely than the same face lit from above.
  std::vector<ViewCamera> views;
  std::vector<std::vector<std::size_t>> stages(3);
  for (std::size_t k = 0; k < cameras.size(); ++k)
    for (int roll = 0; roll < kRolls; ++roll) {
      if (has_up && dot(face_up(cameras[k], roll), up) < near) continue;
      stages[roll % 2 ? 2 : (axis_count[k] == 1 ? 0 : 1)].push_back(views.size());
      views.push_back(
          make_camera(cameras[k].forward, face_up(cameras[k], roll), middle, radius, o.search_size));
    }
  ImageLandmarks out;
  const auto start = std::chrono::steady_clock::now();
  auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  std::vector<GreyImage> pictures(views.size());
  std::vector<std::once_flag> rendered(views.size());
  auto picture = [&](std::size_t k) -> const GreyImage& {
    std::call_once(rendered[k], [&] { pictures[k] = render_grey(scene, views[k], 1); });
    return pictures[k];
  };
  // Within a stage the views are tried in batches of a fixed size (so that where the search stops does
  // not depend on the cores), those nearest the pose scans usually come in first (+y up, the face
  // towards +z; or the hints'), and the search stops after the batch that found a face the detector
  // is sure of. The first batch is that nearest view alone: a scan in that pose needs one picture, not
  // a batch or the whole stage.
  auto usual = [&](std::size_t k) { return dot(views[k].forward, -front) + dot(views[k].up, up); };
  for (std::vector<std::size_t>& stage : stages)
    std::stable_sort(stage.begin(), stage.end(),
                     [&](std::size_t a, std::size_t b) { return usual(a) > usual(b); });
  constexpr std::size_t kBatch = 4;
  Candidate pick;
  bool first_view = true;
  for (const std::vector<std::size_t>& stage : stages) {
    for (std::size_t first = 0, count = 0; first < stage.size() && !(pick.score >= o.sure_score);
         first += count) {
      count = std::min(first_view ? std::size_t(1) : kBatch, stage.size() - first);
      first_view = false;
      std::vector<Candidate> found(count);
      tbb::parallel_for(std::size_t(0), count, [&](std::size_t i) {
        const std::size_t view = stage[first + i];
        const std::vector<FaceDetection> detections = detector.find_faces(picture(view), o.min_score);
        for (const FaceDetection& d : detections)  // best first
          if (seen_from_front(scene, views[view], d, depth)) {
            found[i] = {d.score, int(view), d};
            break;
          }
      });
      out.views += int(count);
      for (const Candidate& c : found)
        if (c.score > pick.score) pick = c;
    }
    if (pick.score >= o.sure_score) break;
  }
  out.search_seconds = seconds();
  if (pick.direction < 0) return out;
  out.search_score = pick.score;
  const TemplateReference* reference = get_reference();

  // First reading, from the search picture.
  const ViewCamera& first = views[std::size_t(pick.direction)];
  back_project(scene, first, detector.landmarks(picture(std::size_t(pick.direction)), pick.box), depth, out);
  out.front = -first.forward;
  out.up = first.up;
  out.score = pick.score;
  std::array<Vec3f, kPoints> corrected{};
  if (reference)
    for (int i = 0; i < kPoints; ++i)
      corrected[std::size_t(i)] = reference->points[std::size_t(i)] + reference->offsets[std::size_t(i)];

  // Close-ups straight on, each framed by the points of the one before, until the frame settles.
  for (int pass = 0; pass < o.refinements; ++pass) {
    Vec3f center{};
    int n = 0;
    for (int i = kFirstInner; i < kPoints; ++i)
      if (out.hit[std::size_t(i)]) {
        center += out.points[std::size_t(i)];
        ++n;
      }
    if (n < 6) break;  // too few points on the surface to frame a close-up: no face
    Vec3f new_front = out.front, new_up = out.up;
    SimilarityTransform t;
    if (reference) {
      t = fit_points(
          pass == 0 ? std::span<const Vec3f>(reference->points) : std::span<const Vec3f>(corrected), out);
      new_front = unit(t.apply_linear({0, 0, 1}));
      new_up = unit(t.apply_linear({0, 1, 0}));
    }
    center = center / float(n);
    const float span = float(eye_mouth_distance(out.points));
    if (!(span > 0)) break;
    const ViewCamera cam = make_camera(-new_front, new_up, center, o.detail_radius * span, o.detail_size);
    GreyImage close_up = render_grey(scene, cam, 2);
    darken_openings(scene, cam, depth, mouth_region(cam, out), close_up);
    ++out.views;
    // The first close-up finds the face again (the search picture framed the whole scan); later
    // ones read the points in the template's box carried over by the face's similarity.
    FaceDetection face;
    if (pass > 0 && reference) {
      FaceDetection scored;
      scored.score = out.score;
      face = carried_box(*reference, t, cam, scored);
    } else {
      const std::vector<FaceDetection> detections = detector.find_faces(close_up, o.min_score - 0.5);
      if (detections.empty()) break;
      // The face nearest the picture's centre: other faces (a second person, a face-like fold) are off it.
      const float h = 0.5f * float(o.detail_size);
      auto off_centre = [&](const FaceDetection& f) {
        return std::hypot(0.5f * (f.left + f.right) - h, 0.5f * (f.top + f.bottom) - h);
      };
      face = *std::min_element(
          detections.begin(), detections.end(),
          [&](const FaceDetection& a, const FaceDetection& b) { return off_centre(a) < off_centre(b); });
    }
    FaceDetection shape = detector.landmarks(close_up, face);
    out.box = box_corners(cam, face);
    if (reference) move_by_offsets(*reference, t, cam, shape);
    const Vec3f old_front = out.front;
    back_project(scene, cam, shape, depth, out, true);
    out.front = new_front;
    out.up = new_up;
    out.score = face.score;
    out.refinements = pass + 1;
    out.found = true;
    Vec3f moved{};
    n = 0;
    for (int i = kFirstInner; i < kPoints; ++i)
      if (out.hit[std::size_t(i)]) {
        moved += out.points[std::size_t(i)];
        ++n;
      }
    if (n == 0) break;
    moved = moved / float(n);
    if (pass > 1 && dot(old_front, new_front) > std::cos(0.2f * kPi / 180.f) &&
        norm(moved - center) < 0.005f * span)
      break;
    // With a surface-framed close-up to come, two passes are enough: they give it its start, and it
    // ends where the surface puts it.
    if (pass >= 1 && reference && o.surface_frame && !reference->surface_points.empty()) break;
  }
  // A last close-up framed by the template's surface laid onto the scan's, from the frame the points
  // gave. It is kept when it stays near that frame (within 10 degrees, 15% of the eye-mouth distance
  // and 20% of the size; the surface's size comes out 5 to 10% smaller than the points' on the shared
  // faces, more on noisy scans): further, the surfaces did not match and the points' frame stays.
  if (out.found && reference && o.surface_frame) {
    const SimilarityTransform from_points = fit_points(corrected, out);
    const std::optional<SurfaceFit> fitted =
        align_to_surface(scene, *reference, from_points, from_points.scale * eye_mouth_distance(corrected));
    const std::optional<SimilarityTransform> laid =
        fitted ? std::optional<SimilarityTransform>(fitted->transform) : std::nullopt;
    Vec3f middle_ref{};
    for (int i = kFirstInner; i < kPoints; ++i) middle_ref += corrected[std::size_t(i)];
    middle_ref = middle_ref / float(kPoints - kFirstInner);
    out.surface_settled = laid.has_value();
    if (laid) {
      const double span = laid->scale * eye_mouth_distance(corrected);
      const Vec3f new_front = unit(laid->apply_linear({0, 0, 1})),
                  new_up = unit(laid->apply_linear({0, 1, 0}));
      const Vec3f center = laid->apply(middle_ref);
      const bool close =
          dot(new_front, unit(from_points.apply_linear({0, 0, 1}))) > std::cos(10.f * kPi / 180.f) &&
          dot(new_up, unit(from_points.apply_linear({0, 1, 0}))) > std::cos(10.f * kPi / 180.f) &&
          norm(center - from_points.apply(middle_ref)) < 0.15 * span &&
          std::abs(std::log(laid->scale / from_points.scale)) < std::log(1.2);
      if (close) {
        const ViewCamera cam =
            make_camera(-new_front, new_up, center, o.detail_radius * float(span), o.detail_size);
        GreyImage close_up = render_grey(scene, cam, 2);
        darken_openings(scene, cam, depth, mouth_region(cam, out), close_up);
        ++out.views;
        FaceDetection scored;
        scored.score = out.score;
        const FaceDetection face = carried_box(*reference, *laid, cam, scored);
        FaceDetection shape = detector.landmarks(close_up, face, o.final_readings);
        out.box = box_corners(cam, face);
        move_by_offsets(*reference, *laid, cam, shape);
        back_project(scene, cam, shape, depth, out, true);
        out.front = new_front;
        out.up = new_up;
        ++out.refinements;
        out.surface_framed = true;
        out.surface_distance = fitted->median_distance;
        out.surface_met = fitted->met;
      }
    }
  }
  if (out.found && reference && o.correct_bias) {
    const FaceFrame frame = face_frame(out);
    const std::array<Vec3f, kPoints> bias = detector_bias(out.points, frame);
    if (frame.unit > 0)
      for (int i = 0; i < kPoints; ++i)
        if (out.hit[std::size_t(i)]) out.points[std::size_t(i)] += frame.to_scan(bias[std::size_t(i)]);
  }
  if (out.found && reference && o.reread_mouth_corners) {
    const detail::HeightRays cast = [&](std::span<const Vec3f> origins, const Vec3f& direction, float reach,
                                        std::span<float> t) {
      std::vector<render::Ray> batch(origins.size());
      for (std::size_t k = 0; k < origins.size(); ++k) batch[k] = {origins[k], direction, 0.f, reach};
      std::vector<render::SurfaceHit> hits(batch.size());
      std::vector<std::uint8_t> met(batch.size());
      scene.intersect(batch, hits, met);
      for (std::size_t k = 0; k < batch.size(); ++k) t[k] = met[k] ? hits[k].t : NAN;
    };
    const detail::LipsGroove groove =
        detail::reread_mouth_corners(out.points, out.hit, face_frame(out), cast);
    for (int side = 0; side < 2; ++side)
      if (groove.corners[std::size_t(side)].moved)
        out.corner_moved[std::size_t(side)] = groove.corners[std::size_t(side)].distance;
  }
  out.seconds = seconds();
  return out;
}

TemplateReference template_reference(const Mesh& template_mesh, std::span<const std::string> names,
                                     std::span<const std::uint32_t> vertices, const FaceDetector& detector) {
  if (names.size() != vertices.size())
    throw InvalidInput("image landmarks: template names and vertices differ in count");
  ImageLandmarkOptions o;
  o.up = Vec3f{0, 1, 0};
  o.front = Vec3f{0, 0, 1};
  const ImageLandmarks found = find_image_landmarks(template_mesh.vertices, template_mesh.faces, detector,
                                                    static_cast<const TemplateReference*>(nullptr), o);
  if (!found.found) throw SolverError("image landmarks: no face found on the template's own picture");
  for (int i = kFirstInner; i < kPoints; ++i)
    if (!found.hit[std::size_t(i)])
      throw SolverError("image landmarks: point " + std::to_string(i) + " of the template's face misses it");
  TemplateReference r;
  r.points = found.points;
  r.box = found.box;
  {  // the face's surface for align_to_surface(): vertices and triangle middles near the face, turned front
    Vec3f middle{};
    for (int i = kFirstInner; i < kPoints; ++i) middle += found.points[std::size_t(i)];
    middle = middle / float(kPoints - kFirstInner);
    const float within = 1.3f * float(eye_mouth_distance(found.points));
    const std::vector<Vec3f> normals = area_weighted_normals(template_mesh.vertices, template_mesh.faces);
    auto take = [&](const Vec3f& p, const Vec3f& normal) {
      if (norm(p - middle) > within || !(norm(normal) > 0)) return;
      const Vec3f unit_normal = normalized(normal);
      if (unit_normal.z < 0.3f) return;
      r.surface_points.push_back(p);
      r.surface_normals.push_back(unit_normal);
    };
    for (std::size_t v = 0; v < template_mesh.vertices.size(); ++v)
      take(template_mesh.vertices[v], normals[v]);
    for (const Tri& f : template_mesh.faces)
      take((template_mesh.vertices[f[0]] + template_mesh.vertices[f[1]] + template_mesh.vertices[f[2]]) / 3.f,
           normals[f[0]] + normals[f[1]] + normals[f[2]]);
  }
  // Offsets for the points that colour defines (the brows' hair, the eyelids' margins): on pictures
  // without colour the detector guesses them from the shape, with a bias the template shows. Points
  // the shape defines (nose, lips, jaw) keep theirs at zero. An offset is where a named feature point
  // marks the same anatomical point: one point, or a pair whose mean it is (the middle of an eyelid);
  // points between them on a brow take the mean of their neighbours'.
  struct Calibration {
    std::string_view name;
    int first, second;
  };
  static constexpr Calibration table[] = {
      {"brow_outer_right", 17, 17}, {"brow_mid_right", 19, 19},  {"brow_inner_right", 21, 21},
      {"brow_inner_left", 22, 22},  {"brow_mid_left", 24, 24},   {"brow_outer_left", 26, 26},
      {"eye_outer_right", 36, 36},  {"eye_upper_right", 37, 38}, {"eye_inner_right", 39, 39},
      {"eye_lower_right", 40, 41},  {"eye_inner_left", 42, 42},  {"eye_upper_left", 43, 44},
      {"eye_outer_left", 45, 45},   {"eye_lower_left", 46, 47},
  };
  std::array<bool, kPoints> known{};
  for (const Calibration& c : table) {
    const auto it = std::find(names.begin(), names.end(), c.name);
    if (it == names.end()) continue;
    const std::uint32_t v = vertices[std::size_t(it - names.begin())];
    if (v >= template_mesh.vertices.size())
      throw InvalidInput("image landmarks: a feature vertex is out of range");
    const Vec3f mean = (found.points[std::size_t(c.first)] + found.points[std::size_t(c.second)]) * 0.5f;
    for (int i : {c.first, c.second}) {
      r.offsets[std::size_t(i)] = template_mesh.vertices[v] - mean;
      known[std::size_t(i)] = true;
    }
  }
  for (const auto [i, a, b] :
       {std::array{18, 17, 19}, std::array{20, 19, 21}, std::array{23, 22, 24}, std::array{25, 24, 26}})
    if (!known[std::size_t(i)] && known[std::size_t(a)] && known[std::size_t(b)])
      r.offsets[std::size_t(i)] = (r.offsets[std::size_t(a)] + r.offsets[std::size_t(b)]) * 0.5f;
  return r;
}

}  // namespace skinbank::landmarks
