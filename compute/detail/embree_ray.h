#pragma once
// An Embree ray and a ray-hit record, filled the one way every caller needs: all fields set, the
// mask taking every geometry, no hit yet. Includes Embree: for the few .cpp files that call it.
#include <embree3/rtcore.h>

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

}  // namespace skinbank
