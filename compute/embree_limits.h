#pragma once
// What Embree accepts: ray origins and directions within +-1.844e18 per component (its ray.valid()
// asserts it, and an assertion ends the process). Scene vertices and queries are held inside a
// smaller bound, so that no ray built from them (a camera, an origin plus an offset) leaves it.
#include <cmath>

#include "core/types.h"

namespace skinbank {

inline constexpr float kMaxSceneCoordinate = 1e18f;

//! Every component finite and at most kMaxSceneCoordinate in magnitude.
inline bool in_embree_range(const Vec3f& p) {
  return std::fabs(p.x) <= kMaxSceneCoordinate && std::fabs(p.y) <= kMaxSceneCoordinate &&
         std::fabs(p.z) <= kMaxSceneCoordinate;
}

//! Whether Embree takes the ray origin + t * direction, t in [t_near, t_far].
inline bool valid_embree_ray(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) {
  return in_embree_range(origin) && in_embree_range(direction) && !std::isnan(t_near) && !std::isnan(t_far);
}

}  // namespace skinbank
