#include "compute/detail/triangle_intersection.h"

#include <algorithm>
#include <cmath>

namespace skinbank {
namespace {

// ---------------------------------------------------------------------------------------------
// Sign predicates. Inputs are floats converted to double; the determinant is computed in double and
// its sign trusted only beyond Shewchuk's static rounding bound ("Adaptive precision floating-point
// arithmetic and fast robust geometric predicates", 1997, section 4.3). Within the bound the
// configuration is treated as degenerate (0): touching counts as intersecting, so the test errs on
// the side of reporting a problem, and only for configurations within ~1e-15 relative of touching.

int orient3d(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  const Vec3d u = a - d, v = b - d, w = c - d;
  const double t1 = v.y * w.z, t2 = v.z * w.y, t3 = v.z * w.x, t4 = v.x * w.z, t5 = v.x * w.y, t6 = v.y * w.x;
  const double det = u.x * (t1 - t2) + u.y * (t3 - t4) + u.z * (t5 - t6);
  const double permanent = std::abs(u.x) * (std::abs(t1) + std::abs(t2)) +
                           std::abs(u.y) * (std::abs(t3) + std::abs(t4)) +
                           std::abs(u.z) * (std::abs(t5) + std::abs(t6));
  const double bound = 7.7715611723761027e-16 * permanent;
  return det > bound ? 1 : (det < -bound ? -1 : 0);
}

struct P2 {
  double x, y;
};

int orient2d(const P2& a, const P2& b, const P2& c) {
  const double l = (a.x - c.x) * (b.y - c.y), r = (a.y - c.y) * (b.x - c.x);
  const double det = l - r, bound = 3.3306690738754716e-16 * (std::abs(l) + std::abs(r));
  return det > bound ? 1 : (det < -bound ? -1 : 0);
}

bool segments_meet_2d(const P2& p, const P2& q, const P2& a, const P2& b) {
  const int o1 = orient2d(p, q, a), o2 = orient2d(p, q, b), o3 = orient2d(a, b, p), o4 = orient2d(a, b, q);
  if (o1 * o2 < 0 && o3 * o4 < 0) return true;
  auto on = [](const P2& s, const P2& t, const P2& x) {  // x collinear with s,t: within the box?
    return std::min(s.x, t.x) <= x.x && x.x <= std::max(s.x, t.x) && std::min(s.y, t.y) <= x.y &&
           x.y <= std::max(s.y, t.y);
  };
  return (o1 == 0 && on(p, q, a)) || (o2 == 0 && on(p, q, b)) || (o3 == 0 && on(a, b, p)) ||
         (o4 == 0 && on(a, b, q));
}

bool point_in_triangle_2d(const P2& p, const P2& a, const P2& b, const P2& c) {
  const int o1 = orient2d(a, b, p), o2 = orient2d(b, c, p), o3 = orient2d(c, a, p);
  return !((o1 < 0 || o2 < 0 || o3 < 0) && (o1 > 0 || o2 > 0 || o3 > 0));
}

//! Drops the coordinate of the triangle normal's largest component.
P2 project(const Vec3d& p, int drop) {
  return drop == 0 ? P2{p.y, p.z} : (drop == 1 ? P2{p.z, p.x} : P2{p.x, p.y});
}
int dominant_axis(const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d n = cross(b - a, c - a);
  const double ax = std::abs(n.x), ay = std::abs(n.y), az = std::abs(n.z);
  return ax >= ay && ax >= az ? 0 : (ay >= az ? 1 : 2);
}

//! Does the closed segment pq meet the closed triangle abc?
bool segment_meets_triangle(const Vec3d& p, const Vec3d& q, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const int op = orient3d(a, b, c, p), oq = orient3d(a, b, c, q);
  if (op * oq > 0) return false;
  if (op == 0 && oq == 0) {  // coplanar: a 2D question
    const int drop = dominant_axis(a, b, c);
    const P2 p2 = project(p, drop), q2 = project(q, drop), a2 = project(a, drop), b2 = project(b, drop),
             c2 = project(c, drop);
    return point_in_triangle_2d(p2, a2, b2, c2) || point_in_triangle_2d(q2, a2, b2, c2) ||
           segments_meet_2d(p2, q2, a2, b2) || segments_meet_2d(p2, q2, b2, c2) ||
           segments_meet_2d(p2, q2, c2, a2);
  }
  const int s1 = orient3d(p, q, a, b), s2 = orient3d(p, q, b, c), s3 = orient3d(p, q, c, a);
  const bool neg = s1 < 0 || s2 < 0 || s3<0, pos = s1> 0 || s2 > 0 || s3 > 0;
  return !(neg && pos);
}

//! Do two closed triangles meet? The intersection of two triangles, when not empty, has a point on
//! an edge of one of them, so six segment/triangle tests decide it.
bool triangles_meet(const Vec3d* A, const Vec3d* B) {
  for (int e = 0; e < 3; ++e) {
    if (segment_meets_triangle(A[e], A[(e + 1) % 3], B[0], B[1], B[2])) return true;
    if (segment_meets_triangle(B[e], B[(e + 1) % 3], A[0], A[1], A[2])) return true;
  }
  return false;
}

}  // namespace

bool triangles_intersect(std::span<const Vec3f> vertices, const Tri& ta, const Tri& tb) {
  Vec3d A[3], B[3];
  for (int k = 0; k < 3; ++k) {
    A[k] = static_cast<Vec3d>(vertices[ta[k]]);
    B[k] = static_cast<Vec3d>(vertices[tb[k]]);
  }
  int shared = 0, ia[3], ib[3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (ta[i] == tb[j]) {
        ia[shared] = i;
        ib[shared] = j;
        ++shared;
      }
  if (shared == 0) return triangles_meet(A, B);
  if (shared == 3) return true;  // the same triangle twice
  if (shared == 2) {
    // Across a shared edge uv they overlap only when folded flat onto each other: coplanar with the
    // two opposite corners on the same side of uv.
    const Vec3d& u = A[ia[0]];
    const Vec3d& v = A[ia[1]];
    const Vec3d& a = A[3 - ia[0] - ia[1]];
    const Vec3d& b = B[3 - ib[0] - ib[1]];
    if (orient3d(u, v, a, b) != 0) return false;
    const int drop = dominant_axis(u, v, a);
    const P2 u2 = project(u, drop), v2 = project(v, drop);
    return orient2d(u2, v2, project(a, drop)) * orient2d(u2, v2, project(b, drop)) > 0;
  }
  // One shared corner: any further common point lies on a segment from that corner whose far end is
  // on the opposite edge of one of the triangles.
  const int oa = ia[0], ob = ib[0];
  return segment_meets_triangle(A[(oa + 1) % 3], A[(oa + 2) % 3], B[0], B[1], B[2]) ||
         segment_meets_triangle(B[(ob + 1) % 3], B[(ob + 2) % 3], A[0], A[1], A[2]);
}

}  // namespace skinbank
