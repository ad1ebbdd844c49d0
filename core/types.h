#pragma once
// Plain geometric vocabulary. Vectors are tiny aggregates with inline arithmetic so that every
// library (streams, store, geometry) can share spans of them without pulling in Eigen.
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace skinbank {

template <class T>
struct Vec3 {
  T x{}, y{}, z{};

  constexpr T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr const T& operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  template <class U>
  constexpr explicit operator Vec3<U>() const {
    return {static_cast<U>(x), static_cast<U>(y), static_cast<U>(z)};
  }
  constexpr Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  constexpr Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
  constexpr Vec3& operator*=(T s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
  friend constexpr Vec3 operator+(Vec3 a, const Vec3& b) { return a += b; }
  friend constexpr Vec3 operator-(Vec3 a, const Vec3& b) { return a -= b; }
  friend constexpr Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
  friend constexpr Vec3 operator*(Vec3 a, T s) { return a *= s; }
  friend constexpr Vec3 operator*(T s, Vec3 a) { return a *= s; }
  friend constexpr Vec3 operator/(const Vec3& a, T s) { return {a.x / s, a.y / s, a.z / s}; }
  friend constexpr bool operator==(const Vec3& a, const Vec3& b) = default;
};

using Vec3f = Vec3<float>;
using Vec3d = Vec3<double>;

template <class T>
constexpr T dot(const Vec3<T>& a, const Vec3<T>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
constexpr Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T>
inline T norm(const Vec3<T>& a) {
  return std::sqrt(dot(a, a));
}
template <class T>
constexpr T squared_norm(const Vec3<T>& a) {
  return dot(a, a);
}
//! a / |a|, or the zero vector when |a| == 0.
template <class T>
inline Vec3<T> normalized(const Vec3<T>& a) {
  T n = norm(a);
  return n > T(0) ? a / n : Vec3<T>{};
}
template <class T>
inline bool is_finite(const Vec3<T>& a) {
  return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z);
}
template <class T>
constexpr Vec3<T> cwise_min(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.x < b.x ? a.x : b.x, a.y < b.y ? a.y : b.y, a.z < b.z ? a.z : b.z};
}
template <class T>
constexpr Vec3<T> cwise_max(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.x > b.x ? a.x : b.x, a.y > b.y ? a.y : b.y, a.z > b.z ? a.z : b.z};
}

//! A triangle as three 0-based vertex indices, counter-clockwise seen from its front.
using Tri = std::array<std::uint32_t, 3>;

//! A triangle mesh held whole in memory. Only template-, base- and domain-sized meshes (and small
//! test meshes) are held this way; scans are streamed (see stream/mesh_reader.h).
struct Mesh {
  std::vector<Vec3f> vertices;
  std::vector<Tri> faces;
};

//! One 3D-skin tuple (method.md "Words"): domain triangle, barycentrics, signed offset along the
//! interpolated normal. For an unmapped vertex triangle == kUnmapped and u, v, d are 0.
struct SkinTuple {
  static constexpr std::uint32_t kUnmapped = 0xffffffffu;
  std::uint32_t triangle = kUnmapped;
  float u = 0, v = 0, d = 0;
  bool mapped() const { return triangle != kUnmapped; }
};

//! Axis-aligned bounding box; empty() until a point is added.
struct Box3f {
  Vec3f lo{INFINITY, INFINITY, INFINITY};
  Vec3f hi{-INFINITY, -INFINITY, -INFINITY};
  void add(const Vec3f& p) {
    lo = cwise_min(lo, p);
    hi = cwise_max(hi, p);
  }
  void add(const Box3f& b) {
    lo = cwise_min(lo, b.lo);
    hi = cwise_max(hi, b.hi);
  }
  bool empty() const { return !(lo.x <= hi.x); }
  float diagonal() const { return empty() ? 0.f : norm(hi - lo); }
  Vec3f center() const { return (lo + hi) * 0.5f; }
};

}  // namespace skinbank
