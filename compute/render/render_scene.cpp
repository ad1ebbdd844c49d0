#include "compute/render/render_scene.h"

#include <embree3/rtcore.h>

#include <limits>
#include <mutex>
#include <string>

#include "compute/core/errors.h"
#include "compute/vertex_normals.h"

namespace skinbank::render {

struct RenderScene::Impl {
  std::vector<Vec3f> vertices;  //!< one extra padding element at the end (Embree reads 16 bytes)
  std::vector<Tri> faces;
  std::vector<Vec3f> normals;
  std::size_t vertex_count = 0;
  Box3f bounds;
  std::vector<std::uint8_t> referenced;  //!< per vertex: 1 when some face uses it
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::mutex error_mutex;
  std::string error;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
  static void on_error(void* user, RTCError, const char* message) {
    auto* impl = static_cast<Impl*>(user);
    std::lock_guard lock(impl->error_mutex);
    impl->error = message ? message : "unknown error";
  }
  void check(const char* what) {
    if (rtcGetDeviceError(device) == RTC_ERROR_NONE) return;
    std::lock_guard lock(error_mutex);
    throw Error(std::string("render: Embree failed to ") + what + (error.empty() ? "" : ": " + error));
  }
};

RenderScene::RenderScene(std::vector<Vec3f> vertices, std::vector<Tri> faces)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  if (faces.empty()) throw InvalidInput("render: the mesh has no faces");
  const std::size_t n = vertices.size();
  if (n > std::numeric_limits<std::uint32_t>::max()) throw InvalidInput("render: more than 2^32 vertices");
  for (std::size_t i = 0; i < n; ++i)
    if (!is_finite(vertices[i]))
      throw InvalidInput("render: vertex " + std::to_string(i) + " has a non-finite coordinate");
  s.referenced.assign(n, 0);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const Tri& t = faces[f];
    if (t[0] >= n || t[1] >= n || t[2] >= n)
      throw InvalidInput("render: face " + std::to_string(f) + " has a vertex index outside [0, " +
                         std::to_string(n) + ")");
    for (std::uint32_t k : t) {
      s.bounds.add(vertices[k]);
      s.referenced[k] = 1;
    }
  }
  // Smooth shading interpolates the same area-weighted normals the geometry code uses.
  s.normals = area_weighted_normals(vertices, faces);

  s.vertex_count = n;
  s.vertices = std::move(vertices);
  s.vertices.push_back(Vec3f{});  // padding for Embree's 16-byte loads of the last vertex
  s.faces = std::move(faces);

  s.device = rtcNewDevice(nullptr);
  if (!s.device) throw Error("render: cannot create an Embree device");
  rtcSetDeviceErrorFunction(s.device, &Impl::on_error, &s);
  s.scene = rtcNewScene(s.device);
  rtcSetSceneBuildQuality(s.scene, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry geom = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, s.vertices.data(), 0,
                             sizeof(Vec3f), s.vertex_count);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, s.faces.data(), 0, sizeof(Tri),
                             s.faces.size());
  rtcCommitGeometry(geom);
  rtcAttachGeometry(s.scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(s.scene);
  s.check("build the scene");
}

RenderScene::~RenderScene() = default;
RenderScene::RenderScene(RenderScene&&) noexcept = default;
RenderScene& RenderScene::operator=(RenderScene&&) noexcept = default;

std::size_t RenderScene::vertex_count() const { return impl_->vertex_count; }
std::size_t RenderScene::face_count() const { return impl_->faces.size(); }
const Box3f& RenderScene::bounds() const { return impl_->bounds; }
std::span<const std::uint8_t> RenderScene::referenced() const { return impl_->referenced; }
std::span<const Vec3f> RenderScene::vertices() const { return {impl_->vertices.data(), impl_->vertex_count}; }
std::span<const Tri> RenderScene::faces() const { return impl_->faces; }
std::span<const Vec3f> RenderScene::normals() const { return impl_->normals; }

bool RenderScene::intersect(const Vec3f& o, const Vec3f& d, float t_near, float t_far,
                            SurfaceHit& hit) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh{};
  rh.ray.org_x = o.x;
  rh.ray.org_y = o.y;
  rh.ray.org_z = o.z;
  rh.ray.dir_x = d.x;
  rh.ray.dir_y = d.y;
  rh.ray.dir_z = d.z;
  rh.ray.tnear = t_near;
  rh.ray.tfar = t_far;
  rh.ray.mask = 0xffffffffu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  hit.t = rh.ray.tfar;
  hit.triangle = rh.hit.primID;
  hit.u = rh.hit.u;
  hit.v = rh.hit.v;
  return true;
}

bool RenderScene::occluded(const Vec3f& o, const Vec3f& d, float t_near, float t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray{};
  ray.org_x = o.x;
  ray.org_y = o.y;
  ray.org_z = o.z;
  ray.dir_x = d.x;
  ray.dir_y = d.y;
  ray.dir_z = d.z;
  ray.tnear = t_near;
  ray.tfar = t_far;
  ray.mask = 0xffffffffu;
  rtcOccluded1(impl_->scene, &context, &ray);
  return ray.tfar < 0.f;  // Embree sets tfar to -inf on a hit
}

}  // namespace skinbank::render
