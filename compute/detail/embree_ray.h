#pragma once
// An Embree ray and a ray-hit record, filled the one way every caller needs: all fields set, the
// mask taking every geometry, no hit yet. Includes Embree: for the few .cpp files that call it.
#include <embree3/rtcore.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <type_traits>

#include "compute/embree_limits.h"
#include "core/types.h"

namespace skinbank {

//! origin + t * direction, t in [t_near, t_far] (check valid_embree_ray() first).
inline RTCRay embree_ray(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) {
  RTCRay ray{};
  ray.org_x = origin.x;
  ray.org_y = origin.y;
  ray.org_z = origin.z;
  ray.dir_x = direction.x;
  ray.dir_y = direction.y;
  ray.dir_z = direction.z;
  ray.tnear = t_near;
  ray.tfar = t_far;
  ray.mask = 0xffffffffu;
  return ray;
}

//! The ray with an empty hit, for rtcIntersect1.
inline RTCRayHit embree_ray_hit(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) {
  RTCRayHit rh{};
  rh.ray = embree_ray(origin, direction, t_near, t_far);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

//! Embree's ray packets of K rays: the record type and the entry point of each width.
template <int K>
struct EmbreePacket;
template <>
struct EmbreePacket<4> {
  using RayHit = RTCRayHit4;
  static void intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect4(valid, s, c, r);
  }
};
template <>
struct EmbreePacket<8> {
  using RayHit = RTCRayHit8;
  static void intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect8(valid, s, c, r);
  }
};
template <>
struct EmbreePacket<16> {
  using RayHit = RTCRayHit16;
  static void intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect16(valid, s, c, r);
  }
};

//! The widest ray packet `device` traces natively (16, 8 or 4), or 1 when it traces none.
inline int native_packet_width(RTCDevice device) {
  if (rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED)) return 16;
  if (rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED)) return 8;
  if (rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY4_SUPPORTED)) return 4;
  return 1;
}

//! Calls fn(std::integral_constant<int, K>{}) for the packet width K (16, 8 or 4) that `width` names,
//! and returns true; returns false, calling nothing, for any other width (native_packet_width() of a
//! device that traces no packets natively), for the caller to cast its rays one at a time.
template <typename Fn>
bool with_packet_width(int width, const Fn& fn) {
  switch (width) {
    case 16:
      fn(std::integral_constant<int, 16>{});
      return true;
    case 8:
      fn(std::integral_constant<int, 8>{});
      return true;
    case 4:
      fn(std::integral_constant<int, 4>{});
      return true;
    default:
      return false;
  }
}

//! Casts `count` rays in packets of K consecutive ones. ray(i, origin, direction, t_near, t_far)
//! gives ray i; a lane without a valid ray (the last packet's, or one valid_embree_ray() refuses) is
//! masked off and meets nothing. Then hit(i, packet, lane) is called for each ray that met something,
//! with the packet's record (Embree's tfar, primID, u, v, Ng in that lane).
template <int K, typename RayFn, typename HitFn>
void intersect_packets(RTCScene scene, RTCIntersectContext& context, std::size_t count, const RayFn& ray,
                       const HitFn& hit) {
  using P = EmbreePacket<K>;
  typename P::RayHit packet;
  alignas(64) std::array<int, K> valid;
  for (std::size_t first = 0; first < count; first += K) {
    const std::size_t lanes = std::min<std::size_t>(K, count - first);
    packet = {};
    bool any = false;
    for (std::size_t k = 0; k < std::size_t(K); ++k) {
      valid[k] = 0;
      packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      packet.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      if (k >= lanes) continue;
      Vec3f o, d;
      float t_near = 0, t_far = 0;
      ray(first + k, o, d, t_near, t_far);
      if (!valid_embree_ray(o, d, t_near, t_far)) continue;
      valid[k] = -1;
      any = true;
      packet.ray.org_x[k] = o.x;
      packet.ray.org_y[k] = o.y;
      packet.ray.org_z[k] = o.z;
      packet.ray.dir_x[k] = d.x;
      packet.ray.dir_y[k] = d.y;
      packet.ray.dir_z[k] = d.z;
      packet.ray.tnear[k] = t_near;
      packet.ray.tfar[k] = t_far;
      packet.ray.mask[k] = 0xffffffffu;
    }
    if (!any) continue;
    P::intersect(valid.data(), scene, &context, &packet);
    for (std::size_t k = 0; k < lanes; ++k)
      if (valid[k] != 0 && packet.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID) hit(first + k, packet, k);
  }
}

}  // namespace skinbank
