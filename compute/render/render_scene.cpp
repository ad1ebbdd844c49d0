#include "compute/render/render_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <limits>
#include <mutex>
#include <string>

#include "compute/detail/embree_ray.h"
#include "compute/embree_limits.h"
#include "compute/vertex_normals.h"
#include "core/errors.h"

namespace skinbank::render {
namespace {

template <int K>
void intersect_batch(RTCScene scene, RTCIntersectContext& context, std::span<const Ray> rays,
                     std::span<SurfaceHit> hits, std::span<std::uint8_t> met) {
  std::fill_n(met.begin(), rays.size(), std::uint8_t(0));
  intersect_packets<K>(
      scene, context, rays.size(),
      [&](std::size_t i, Vec3f& o, Vec3f& d, float& t_near, float& t_far) {
        o = rays[i].origin;
        d = rays[i].direction;
        t_near = rays[i].t_near;
        t_far = rays[i].t_far;
      },
      [&](std::size_t i, const auto& packet, std::size_t k) {
        met[i] = 1;
        hits[i] = {packet.ray.tfar[k], packet.hit.primID[k], packet.hit.u[k], packet.hit.v[k]};
      });
}

}  // namespace

SceneVertices::SceneVertices(std::vector<Vec3f> positions) {
  const std::size_t n = positions.size();
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw InvalidInput("render: more than 2^32 - 1 vertices");
  for (std::size_t i = 0; i < n; ++i)
    if (!is_finite(positions[i]))
      throw InvalidInput("render: vertex " + std::to_string(i) + " has a non-finite coordinate");
    else if (!in_embree_range(positions[i]))
      throw InvalidInput("render: vertex " + std::to_string(i) +
                         " has a coordinate beyond 1e18 in magnitude");
  count_ = n;
  positions_ = std::move(positions);
  positions_.push_back(Vec3f{});  // padding for Embree's 16-byte loads of the last vertex
  referenced_.assign(n, 0);
  accumulator_ = std::make_unique<NormalAccumulator>(this->positions());
}

void SceneVertices::add_faces(std::span<const Tri> faces) {
  if (!accumulator_) throw InvalidInput("render: faces added after the vertices were finished");
  // Smooth shading interpolates the same area-weighted normals the geometry code uses; the
  // accumulator also checks every index (and names the face) before anything is read.
  accumulator_->add(faces);
  for (const Tri& t : faces)
    for (std::uint32_t k : t) {
      bounds_.add(positions_[k]);
      referenced_[k] = 1;
    }
  faces_ += faces.size();
}

void SceneVertices::finish() {
  if (faces_ == 0) throw InvalidInput("render: the mesh has no faces");
  if (!accumulator_) return;
  normals_ = std::move(*accumulator_).normals();
  accumulator_.reset();
}

std::uint64_t SceneVertices::bytes() const {
  return positions_.capacity() * sizeof(Vec3f) + normals_.capacity() * sizeof(Vec3f) + referenced_.capacity();
}

struct RenderScene::Impl {
  std::shared_ptr<const SceneVertices> shared;
  std::vector<Tri> faces;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::mutex error_mutex;
  std::string error;
  std::atomic<std::int64_t> embree_bytes{0};
  int packet_width = 1;  // the widest packet the device traces natively

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
  static void on_error(void* user, RTCError, const char* message) {
    auto* impl = static_cast<Impl*>(user);
    std::lock_guard lock(impl->error_mutex);
    impl->error = message ? message : "unknown error";
  }
  static bool on_memory(void* user, ssize_t bytes, bool) {
    static_cast<Impl*>(user)->embree_bytes += bytes;  // negative when freed
    return true;
  }
  void check(const char* what) {
    if (rtcGetDeviceError(device) == RTC_ERROR_NONE) return;
    std::lock_guard lock(error_mutex);
    throw Error(std::string("render: Embree failed to ") + what + (error.empty() ? "" : ": " + error));
  }
  void build(const SceneOptions& options) {
    device = rtcNewDevice(nullptr);
    if (!device) throw Error("render: cannot create an Embree device");
    rtcSetDeviceErrorFunction(device, &Impl::on_error, this);
    rtcSetDeviceMemoryMonitorFunction(device, &Impl::on_memory, this);
    packet_width = native_packet_width(device);
    scene = rtcNewScene(device);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
    if (options.compact) rtcSetSceneFlags(scene, RTC_SCENE_FLAG_COMPACT);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, shared->positions_.data(),
                               0, sizeof(Vec3f), shared->count_);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, faces.data(), 0, sizeof(Tri),
                               faces.size());
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    check("build the scene");
  }
};

RenderScene::RenderScene(std::vector<Vec3f> vertices, std::vector<Tri> faces, const SceneOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (faces.empty()) throw InvalidInput("render: the mesh has no faces");
  auto shared = std::make_shared<SceneVertices>(std::move(vertices));
  shared->add_faces(faces);
  shared->finish();
  impl_->shared = std::move(shared);
  impl_->faces = std::move(faces);
  impl_->build(options);
}

RenderScene::RenderScene(std::shared_ptr<const SceneVertices> vertices, std::vector<Tri> faces)
    : impl_(std::make_unique<Impl>()) {
  if (!vertices || !vertices->finished()) throw InvalidInput("render: chunk scene on unfinished vertices");
  if (faces.empty()) throw InvalidInput("render: a chunk has no faces");
  const std::size_t n = vertices->vertex_count();
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (std::uint32_t k : faces[f])
      if (k >= n)
        throw InvalidInput("render: chunk face " + std::to_string(f) + " has a vertex index outside [0, " +
                           std::to_string(n) + ")");
  impl_->shared = std::move(vertices);
  impl_->faces = std::move(faces);
  impl_->build({});
}

RenderScene::~RenderScene() = default;
RenderScene::RenderScene(RenderScene&&) noexcept = default;
RenderScene& RenderScene::operator=(RenderScene&&) noexcept = default;

std::size_t RenderScene::vertex_count() const { return impl_->shared->vertex_count(); }
std::size_t RenderScene::face_count() const { return impl_->faces.size(); }
const Box3f& RenderScene::bounds() const { return impl_->shared->bounds(); }
std::span<const std::uint8_t> RenderScene::referenced() const { return impl_->shared->referenced(); }
std::span<const Vec3f> RenderScene::vertices() const { return impl_->shared->positions(); }
std::span<const Tri> RenderScene::faces() const { return impl_->faces; }
std::span<const Vec3f> RenderScene::normals() const { return impl_->shared->normals(); }
const SceneVertices& RenderScene::shared_vertices() const { return *impl_->shared; }
std::uint64_t RenderScene::bvh_bytes() const {
  return std::uint64_t(std::max<std::int64_t>(0, impl_->embree_bytes));
}

bool RenderScene::intersect(const Vec3f& o, const Vec3f& d, float t_near, float t_far,
                            SurfaceHit& hit) const {
  if (!valid_embree_ray(o, d, t_near, t_far)) return false;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh = embree_ray_hit(o, d, t_near, t_far);
  rtcIntersect1(impl_->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  hit.t = rh.ray.tfar;
  hit.triangle = rh.hit.primID;
  hit.u = rh.hit.u;
  hit.v = rh.hit.v;
  return true;
}

void RenderScene::intersect(std::span<const Ray> rays, std::span<SurfaceHit> hits,
                            std::span<std::uint8_t> met, bool coherent) const {
  assert(hits.size() >= rays.size() && met.size() >= rays.size());
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  if (with_packet_width(impl_->packet_width, [&](auto width) {
        intersect_batch<decltype(width)::value>(impl_->scene, context, rays, hits, met);
      }))
    return;
  for (std::size_t i = 0; i < rays.size(); ++i)
    met[i] = intersect(rays[i].origin, rays[i].direction, rays[i].t_near, rays[i].t_far, hits[i]) ? 1 : 0;
}

bool RenderScene::occluded(const Vec3f& o, const Vec3f& d, float t_near, float t_far) const {
  if (!valid_embree_ray(o, d, t_near, t_far)) return false;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray = embree_ray(o, d, t_near, t_far);
  rtcOccluded1(impl_->scene, &context, &ray);
  return ray.tfar < 0.f;  // Embree sets tfar to -inf on a hit
}

}  // namespace skinbank::render
