// The mouth's corners read again where the groove between the lips ends (detail/lips_groove.h).
#include "compute/landmarks/detail/lips_groove.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace skinbank::landmarks::detail {
namespace {

constexpr float kCell = 0.01f;        // grid step, eye-mouth distances
constexpr int kHalfX = 90;            // the grid reaches 0.9 to each side of the mouth's middle
constexpr int kHalfY = 45;            // and 0.45 above and below it
constexpr float kAbove = 1.0f;        // the rays start this far in front of the mouth's middle
constexpr int kScales[] = {2, 4, 6};  // cells above and below a cell its depth is measured against
constexpr float kMiddle = 0.15f;      // the groove's depth at the middle: its median within this
constexpr float kEndDepth = 0.3f;     // the groove ends where it stays under this of the middle's depth
constexpr int kEndRun = 3;            // for this many columns
constexpr float kOffset = 0.04f;      // how far beyond or short of the corner the groove must end
constexpr float kDeepBeyond = 0.6f;   // inside the lips: the groove beyond the corner at least this deep
constexpr float kNoGroove = 0.1f;     // beyond them: under the corner less than this
constexpr float kShort = 0.1f;        // a groove ending this far short of the inner corner says nothing
constexpr float kMinDepth = 0.01f;    // no groove at the middle of the mouth (eye-mouth distances)
// Pressed lips show a shallow groove, and a dimple or a fold beside them reads deeper than it: a
// corner is read again only where the middle's groove is at least this deep (eye-mouth distances;
// closed lips' is 0.03 to 0.08 on the shared and the ICT faces, pressed ones' 0.014 to 0.021), and
// a groove that goes on beyond the corner deeper than kDeepest of the middle's is not the lips'.
constexpr float kFirmDepth = 0.025f;
constexpr float kDeepest = 1.5f;
// A rough surface (scanner noise) is full of small grooves, and the trace follows them: the corners
// are read again only where the groove at the middle is at least this many times deeper than the
// surface's roughness, the upper quartile of every cell's depth (its median is 0 on a smooth face,
// which is as often convex as hollow there). 17 to 100 times on the shared and ICT faces; 2.7 on m46
// with every vertex moved by half an edge at random.
constexpr float kAboveRoughness = 8.f;
constexpr float kCarriedDepth = 0.03f;  // how far a point carried with a corner may go onto the surface
// A ray between parted lips goes into the mouth, or through it where the scan has no inside: a
// groove is counted no deeper than this, about the depth of closed lips' groove.
constexpr float kMaxDepth = 0.08f;

struct Cell {
  int ix = 0, iy = 0;
  float depth = 0;
};

}  // namespace

LipsGroove reread_mouth_corners(std::array<Vec3f, kPoints>& points, std::span<const std::uint8_t> hit,
                                const FaceFrame& frame, const HeightRays& rays) {
  LipsGroove out;
  if (hit.size() < std::size_t(kPoints) || !(frame.unit > 0)) return out;
  for (const int i : {36, 45, 48, 54, 60, 62, 64, 66})
    if (!hit[std::size_t(i)]) return out;
  const Vec3f middle = (points[62] + points[66]) * 0.5f;
  constexpr int nx = 2 * kHalfX + 1, ny = 2 * kHalfY + 1;
  std::vector<Vec3f> origins(std::size_t(nx) * ny);
  for (int iy = 0; iy < ny; ++iy)
    for (int ix = 0; ix < nx; ++ix)
      origins[std::size_t(iy) * nx + std::size_t(ix)] =
          middle + frame.to_scan({float(ix - kHalfX) * kCell, float(iy - kHalfY) * kCell, kAbove});
  std::vector<float> t(origins.size(), NAN);
  rays(origins, -frame.front, 2 * kAbove * frame.unit, t);
  // Heights towards the front, eye-mouth distances; NaN where the surface is not met.
  std::vector<float> height(origins.size());
  for (std::size_t k = 0; k < t.size(); ++k)
    height[k] = std::isfinite(t[k]) ? kAbove - t[k] / frame.unit : NAN;
  constexpr float kNone = -std::numeric_limits<float>::infinity();
  std::vector<float> depth(origins.size(), kNone);
  for (int iy = 0; iy < ny; ++iy)
    for (int ix = 0; ix < nx; ++ix) {
      const float h = height[std::size_t(iy) * nx + std::size_t(ix)];
      if (std::isnan(h)) continue;
      float best = kNone;
      for (const int s : kScales) {
        if (iy - s < 0 || iy + s >= ny) continue;
        const float a = height[std::size_t(iy - s) * nx + std::size_t(ix)],
                    b = height[std::size_t(iy + s) * nx + std::size_t(ix)];
        if (std::isnan(a) || std::isnan(b)) continue;
        best = std::max(best, 0.5f * (a + b) - h);
      }
      depth[std::size_t(iy) * nx + std::size_t(ix)] = std::min(best, kMaxDepth);
    }
  const auto at = [&](int ix, int iy) { return depth[std::size_t(iy) * nx + std::size_t(ix)]; };
  // The groove's row at the middle: its deepest cell within 0.05 of the inner lips' middle.
  int start = kHalfY;
  for (int iy = kHalfY - 5; iy <= kHalfY + 5; ++iy)
    if (at(kHalfX, iy) > at(kHalfX, start)) start = iy;
  if (!(at(kHalfX, start) > kMinDepth)) return out;

  out.measured = true;
  std::vector<float> cells;
  cells.reserve(depth.size());
  for (const float d : depth)
    if (d > kNone) cells.push_back(d);
  const auto quartile = cells.begin() + std::ptrdiff_t(cells.size() * 3 / 4);
  std::nth_element(cells.begin(), quartile, cells.end());
  out.roughness = *quartile;
  for (int side = 0; side < 2; ++side) {
    const int sgn = side == 0 ? -1 : 1;  // the subject's right corner (48) lies towards -right
    CornerReread& r = out.corners[std::size_t(side)];
    r.point = side == 0 ? 48 : 54;
    const int inner = side == 0 ? 60 : 64;
    std::vector<Cell> path;
    int iy = start;
    for (int ix = kHalfX; ix >= 0 && ix < nx; ix += sgn) {
      const int lo = std::max(0, iy - 2), hi = std::min(ny - 1, iy + 2);
      int best = lo;
      for (int y = lo + 1; y <= hi; ++y)
        if (at(ix, y) > at(ix, best)) best = y;
      iy = best;
      path.push_back({ix, iy, at(ix, iy)});
    }
    std::vector<float> mid;
    for (const Cell& c : path)
      if (float(std::abs(c.ix - kHalfX)) * kCell < kMiddle && std::isfinite(c.depth)) mid.push_back(c.depth);
    if (mid.empty()) continue;
    std::nth_element(mid.begin(), mid.begin() + std::ptrdiff_t(mid.size() / 2), mid.end());
    const float ref = mid[mid.size() / 2];
    if (!(ref > kMinDepth)) continue;
    std::size_t end = path.size() - 1;
    for (std::size_t j = 0, run = 0; j < path.size(); ++j) {
      run = path[j].depth < kEndDepth * ref ? run + 1 : 0;
      if (run >= std::size_t(kEndRun)) {
        end = j - std::size_t(kEndRun);
        break;
      }
    }
    const Vec3f corner = frame.to_face(points[std::size_t(r.point)] - middle),
                inner_corner = frame.to_face(points[std::size_t(inner)] - middle);
    const long j = std::lround(float(sgn) * corner.x / kCell);
    if (float(sgn) * corner.x < kOffset || j >= long(path.size())) continue;
    const float end_x = float(path[end].ix - kHalfX) * kCell;
    r.end_offset = float(sgn) * (end_x - corner.x);
    const auto relative = [&](float d) { return std::isfinite(d) ? d / ref : 0.f; };
    r.depth_at = relative(path[std::size_t(j)].depth);
    float sum = 0;
    int count = 0;
    for (long k = j; k < long(path.size()) && float(k - j) * kCell <= kOffset + 1e-4f; ++k, ++count)
      sum += relative(path[std::size_t(k)].depth);
    r.depth_beyond = count > 0 ? sum / float(count) : 0.f;
    const float end_to_inner = float(sgn) * (end_x - inner_corner.x);
    const bool short_groove = end_to_inner < -kShort;
    const bool inside =
        r.end_offset >= kOffset && r.depth_beyond >= kDeepBeyond && r.depth_beyond <= kDeepest;
    // Beyond: the inner corner lies beyond the groove's end too. Between parted lips the groove is the
    // opening, which ends at the inner corners: an outer corner beyond it is where it should be.
    const bool beyond =
        r.end_offset <= -kOffset && r.depth_at < kNoGroove && end_to_inner < 0 && !short_groove;
    if (!(ref >= kFirmDepth) || !(ref >= kAboveRoughness * out.roughness) || (!inside && !beyond)) continue;
    const std::size_t cell = std::size_t(path[end].iy) * nx + std::size_t(path[end].ix);
    if (!std::isfinite(t[cell])) continue;
    const Vec3f target = origins[cell] - frame.front * t[cell];
    const Vec3f delta = target - points[std::size_t(r.point)];
    points[std::size_t(r.point)] = target;
    // The inner corner moves with the corner, and the lips' other points with them in part, each onto
    // the surface below where it goes. A corner read short of the groove's end belongs to a mouth
    // drawn out on that side (a one-sided smile), read drawn in towards its middle: the points on its
    // side move by the share of the corner's distance from the middle they lie at. A corner read
    // beyond the end belongs to a mouth moved sideways, read nearer the face's middle as a whole: the
    // points move by their share of the way from the other corner, which stays.
    std::vector<int> carried;
    std::vector<Vec3f> to;
    const int other = side == 0 ? 54 : 48, other_inner = side == 0 ? 64 : 60;
    const float far = float(sgn) * frame.to_face(points[std::size_t(other)] - middle).x;
    for (int i = 49; i < kPoints; ++i) {
      if (i == r.point || i == other || i == other_inner || !hit[std::size_t(i)]) continue;
      const float xi = float(sgn) * frame.to_face(points[std::size_t(i)] - middle).x;
      const float share = i == inner ? 1.f
                          : beyond   ? std::clamp((xi - far) / (float(sgn) * corner.x - far), 0.f, 1.f)
                                     : std::clamp(xi / (float(sgn) * corner.x), 0.f, 1.f);
      if (!(share > 0)) continue;
      carried.push_back(i);
      to.push_back(points[std::size_t(i)] + delta * share + frame.front * (kAbove * frame.unit));
    }
    std::vector<float> tc(to.size(), NAN);
    rays(to, -frame.front, 2 * kAbove * frame.unit, tc);
    // A point between the lips may look into the mouth: it keeps its depth where the surface below it
    // lies farther than kCarriedDepth from it.
    for (std::size_t k = 0; k < carried.size(); ++k)
      points[std::size_t(carried[k])] =
          std::isfinite(tc[k]) && std::abs(tc[k] - kAbove * frame.unit) <= kCarriedDepth * frame.unit
              ? to[k] - frame.front * tc[k]
              : to[k] - frame.front * (kAbove * frame.unit);
    r.moved = true;
    r.distance = norm(delta) / frame.unit;
  }
  return out;
}

}  // namespace skinbank::landmarks::detail
