#include "compute/embree_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "compute/detail/embree_ray.h"
#include "compute/embree_limits.h"
#include "core/errors.h"

namespace skinbank {

Vec3f closest_point_on_triangle(const Vec3f& p, const Vec3f& a, const Vec3f& b, const Vec3f& c,
                                int* feature) {
  const Vec3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    *feature = 4;
    return a;
  }
  const Vec3f bp = p - b;
  const float d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) {
    *feature = 5;
    return b;
  }
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    *feature = 1;
    return a + ab * (d1 / (d1 - d3));
  }
  const Vec3f cp = p - c;
  const float d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) {
    *feature = 6;
    return c;
  }
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    *feature = 3;
    return a + ac * (d2 / (d2 - d6));
  }
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    *feature = 2;
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  const float denom = 1.f / (va + vb + vc);
  *feature = 0;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

static_assert(sizeof(Vec3f) == 3 * sizeof(float) && sizeof(Tri) == 3 * sizeof(std::uint32_t),
              "Embree's FLOAT3 and UINT3 buffers share our arrays");

struct TriangleScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  // Embree's buffers are shared with these (no second copy): the callbacks read them too. Embree reads
  // vertices with 16-byte loads, so one padding vertex follows the last. They are the copies below,
  // or the caller's arrays when the scene borrows them.
  std::span<const Vec3f> vertices;
  std::span<const Tri> faces;
  std::vector<Vec3f> own_vertices;
  std::vector<Tri> own_faces;
  int packet_width = 1;  // the widest ray packet the device traces natively

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

void check_device(RTCDevice device, const char* what) {
  const RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE)
    throw SolverError(std::string("Embree failed in ") + what + " (error " + std::to_string(int(e)) + ")");
}

struct ClosestQuery {
  const TriangleScene::Impl* impl;
  ClosestPoint best;
};

bool closest_callback(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<ClosestQuery*>(args->userPtr);
  const Tri& t = q->impl->faces[args->primID];
  const Vec3f p{args->query->x, args->query->y, args->query->z};
  int feature = 0;
  const Vec3f c = closest_point_on_triangle(p, q->impl->vertices[t[0]], q->impl->vertices[t[1]],
                                            q->impl->vertices[t[2]], &feature);
  const float d = norm(c - p);
  if (d < args->query->radius) {
    args->query->radius = d;
    q->best = {true, c, d, args->primID, feature};
    return true;
  }
  return false;
}

struct BoxQuery {
  const TriangleScene::Impl* impl;
  float tolerance;
  std::vector<std::uint32_t>* out;
};

bool box_callback(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<BoxQuery*>(args->userPtr);
  const Tri& t = q->impl->faces[args->primID];
  Box3f b;
  for (std::uint32_t i : t) b.add(q->impl->vertices[i]);
  const float e = q->tolerance;
  const float x = args->query->x, y = args->query->y, z = args->query->z;
  if (x >= b.lo.x - e && x <= b.hi.x + e && y >= b.lo.y - e && y <= b.hi.y + e && z >= b.lo.z - e &&
      z <= b.hi.z + e)
    q->out->push_back(args->primID);
  return false;
}

struct VisitQuery {
  TriangleScene::Visitor visitor;
  void* user;
};

bool visit_callback(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<VisitQuery*>(args->userPtr);
  return q->visitor(q->user, args->primID, args->query->radius);
}

}  // namespace

namespace {

void check_indices(std::span<const Vec3f> vertices, std::span<const Tri> faces) {
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (!in_embree_range(vertices[i]))
      throw InvalidInput("TriangleScene: vertex " + std::to_string(i) + " (" + std::to_string(vertices[i].x) +
                         ", " + std::to_string(vertices[i].y) + ", " + std::to_string(vertices[i].z) +
                         ") is not finite or beyond 1e18 in magnitude");
  for (const Tri& t : faces)
    for (std::uint32_t i : t)
      if (i >= vertices.size())
        throw InvalidInput("TriangleScene: vertex index " + std::to_string(i) + " out of range (" +
                           std::to_string(vertices.size()) + " vertices)");
}

}  // namespace

TriangleScene::TriangleScene(std::span<const Vec3f> vertices, std::span<const Tri> faces, Build build)
    : impl_(std::make_unique<Impl>()) {
  check_indices(vertices, faces);
  impl_->own_vertices.reserve(vertices.size() + 1);
  impl_->own_vertices.assign(vertices.begin(), vertices.end());
  impl_->own_vertices.push_back({});  // padding for Embree's 16-byte vertex loads
  impl_->own_faces.assign(faces.begin(), faces.end());
  impl_->vertices = std::span<const Vec3f>(impl_->own_vertices).first(vertices.size());
  impl_->faces = impl_->own_faces;
  build_scene(build);
}

TriangleScene::TriangleScene(Borrow, const std::vector<Vec3f>& vertices, const std::vector<Tri>& faces,
                             Build build)
    : impl_(std::make_unique<Impl>()) {
  if (vertices.capacity() <= vertices.size())
    throw InvalidInput("TriangleScene: a borrowed vertex array needs capacity for one more vertex");
  check_indices(vertices, faces);
  impl_->vertices = vertices;
  impl_->faces = faces;
  build_scene(build);
}

void TriangleScene::build_scene(Build build) {
  const std::span<const Vec3f> vertices = impl_->vertices;
  const std::span<const Tri> faces = impl_->faces;
  impl_->device = rtcNewDevice("verbose=0");
  if (!impl_->device) throw SolverError("Embree: cannot create a device");
  impl_->packet_width = native_packet_width(impl_->device);
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene,
                          build == Build::High ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM);
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_COMPACT);
  RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Embree takes non-const pointers to shared buffers but only reads them.
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                             const_cast<Vec3f*>(vertices.data()), 0, sizeof(Vec3f), vertices.size());
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, const_cast<Tri*>(faces.data()),
                             0, sizeof(Tri), faces.size());
  check_device(impl_->device, "buffer set-up");
  rtcCommitGeometry(geom);
  rtcAttachGeometry(impl_->scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(impl_->scene);
  check_device(impl_->device, "scene build");
}

TriangleScene::~TriangleScene() = default;

std::size_t TriangleScene::triangle_count() const { return impl_->faces.size(); }

RayHit TriangleScene::cast(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) const {
  // A ray Embree would refuse meets nothing (no scene vertex lies that far out).
  if (!valid_embree_ray(origin, direction, t_near, t_far)) return {};
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh = embree_ray_hit(origin, direction, t_near, t_far);
  rtcIntersect1(impl_->scene, &context, &rh);
  RayHit r;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return r;
  r.hit = true;
  r.t = rh.ray.tfar;
  r.triangle = rh.hit.primID;
  r.u = rh.hit.u;
  r.v = rh.hit.v;
  r.geometric_normal = {rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z};
  return r;
}

RayHit TriangleScene::cast_both_ways(const Vec3f& origin, const Vec3f& unit_direction,
                                     float max_distance) const {
  RayHit front = cast(origin, unit_direction, 0.f, max_distance);
  RayHit back = cast(origin, -unit_direction, 0.f, front.hit ? front.t : max_distance);
  if (back.hit) {
    back.t = -back.t;
    return back;
  }
  return front;
}

namespace {

// Both casts of cast_both_ways for every origin, each in packets of K: first along the direction, then
// against it up to the first cast's hit.
template <int K>
void cast_lines(RTCScene scene, std::span<const Vec3f> origins, const Vec3f& d, float max_distance,
                std::span<RayHit> out) {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  const auto record = [](const auto& packet, std::size_t k) {
    RayHit r;
    r.hit = true;
    r.t = packet.ray.tfar[k];
    r.triangle = packet.hit.primID[k];
    r.u = packet.hit.u[k];
    r.v = packet.hit.v[k];
    r.geometric_normal = {packet.hit.Ng_x[k], packet.hit.Ng_y[k], packet.hit.Ng_z[k]};
    return r;
  };
  std::fill_n(out.begin(), origins.size(), RayHit{});
  intersect_packets<K>(
      scene, context, origins.size(),
      [&](std::size_t i, Vec3f& o, Vec3f& dir, float& t_near, float& t_far) {
        o = origins[i];
        dir = d;
        t_near = 0.f;
        t_far = max_distance;
      },
      [&](std::size_t i, const auto& packet, std::size_t k) { out[i] = record(packet, k); });
  intersect_packets<K>(
      scene, context, origins.size(),
      [&](std::size_t i, Vec3f& o, Vec3f& dir, float& t_near, float& t_far) {
        o = origins[i];
        dir = -d;
        t_near = 0.f;
        t_far = out[i].hit ? out[i].t : max_distance;
      },
      [&](std::size_t i, const auto& packet, std::size_t k) {
        out[i] = record(packet, k);
        out[i].t = -out[i].t;
      });
}

}  // namespace

void TriangleScene::cast_both_ways(std::span<const Vec3f> origins, const Vec3f& unit_direction,
                                   float max_distance, std::span<RayHit> out) const {
  assert(out.size() >= origins.size());
  if (with_packet_width(impl_->packet_width, [&](auto width) {
        cast_lines<decltype(width)::value>(impl_->scene, origins, unit_direction, max_distance, out);
      }))
    return;
  for (std::size_t i = 0; i < origins.size(); ++i)
    out[i] = cast_both_ways(origins[i], unit_direction, max_distance);
}

ClosestPoint TriangleScene::closest_point(const Vec3f& p, float max_distance) const {
  if (!in_embree_range(p)) return {};
  RTCPointQuery query;
  query.x = p.x;
  query.y = p.y;
  query.z = p.z;
  query.time = 0;
  query.radius = max_distance;
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  ClosestQuery q{impl_.get(), {}};
  rtcPointQuery(impl_->scene, &query, &context, closest_callback, &q);
  return q.best;
}

void TriangleScene::triangles_near(const Vec3f& p, float tolerance, std::vector<std::uint32_t>& out) const {
  if (!in_embree_range(p)) return;
  RTCPointQuery query;
  query.x = p.x;
  query.y = p.y;
  query.z = p.z;
  query.time = 0;
  // A sphere of radius sqrt(3)*e contains the cube of half-width e; Embree visits every primitive whose
  // bounds meet the sphere, and the callback keeps those whose grown box contains p.
  query.radius = tolerance * 1.7320508f;
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  BoxQuery q{impl_.get(), tolerance, &out};
  rtcPointQuery(impl_->scene, &query, &context, box_callback, &q);
}

void TriangleScene::visit_near(const Vec3f& p, float radius, Visitor visitor, void* user) const {
  if (!in_embree_range(p)) return;
  RTCPointQuery query;
  query.x = p.x;
  query.y = p.y;
  query.z = p.z;
  query.time = 0;
  query.radius = radius;
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  VisitQuery q{visitor, user};
  rtcPointQuery(impl_->scene, &query, &context, visit_callback, &q);
}

const char* embree_version() { return RTC_VERSION_STRING; }

}  // namespace skinbank
