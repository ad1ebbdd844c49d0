#include "compute/self_intersection.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <iterator>
#include <limits>
#include <mutex>

#include "compute/detail/triangle_intersection.h"
#include "compute/embree_scene.h"
#include "core/errors.h"

namespace skinbank {
namespace {

struct Query {
  const std::vector<Box3f>* boxes;
  std::uint32_t self;
  const Box3f* box;
  std::vector<std::uint32_t>* out;
};

bool collect(void* user, std::uint32_t triangle, float& /*radius*/) {
  auto* q = static_cast<Query*>(user);
  if (triangle <= q->self) return false;  // each pair once, from its smaller index
  const Box3f& b = (*q->boxes)[triangle];
  const Box3f& a = *q->box;
  if (a.lo.x > b.hi.x || b.lo.x > a.hi.x || a.lo.y > b.hi.y || b.lo.y > a.hi.y || a.lo.z > b.hi.z ||
      b.lo.z > a.hi.z)
    return false;
  q->out->push_back(triangle);
  return false;
}

}  // namespace

SelfIntersections find_self_intersections(std::span<const Vec3f> vertices, std::span<const Tri> faces,
                                          std::size_t max_examples) {
  SelfIntersections out;
  if (faces.empty()) return out;
  for (const Tri& t : faces)
    for (std::uint32_t v : t)
      if (v >= vertices.size()) throw InvalidInput("self-intersection test: vertex index out of range");
  const TriangleScene scene(vertices, faces);
  std::vector<Box3f> boxes(faces.size());
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (std::uint32_t v : faces[f]) boxes[f].add(vertices[v]);
  std::atomic<std::uint64_t> pairs{0};
  std::mutex examples_mutex;
  tbb::enumerable_thread_specific<std::vector<std::uint32_t>> scratch;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faces.size(), 256), [&](const auto& r) {
    std::vector<std::uint32_t>& candidates = scratch.local();
    std::uint64_t local = 0;
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      candidates.clear();
      Query q{&boxes, std::uint32_t(f), &boxes[f], &candidates};
      // The box's circumscribed sphere holds the box, so every box that meets it is visited.
      scene.visit_near(boxes[f].center(), 0.5f * boxes[f].diagonal() * 1.0001f, collect, &q);
      for (std::uint32_t g : candidates) {
        if (!triangles_intersect(vertices, faces[f], faces[g])) continue;
        ++local;
        std::lock_guard lock(examples_mutex);
        if (out.examples.size() < max_examples) out.examples.emplace_back(std::uint32_t(f), g);
      }
    }
    pairs += local;
  });
  out.pairs = pairs;
  std::sort(out.examples.begin(), out.examples.end());
  return out;
}

SafeFactor largest_safe_factor(const std::function<std::vector<Vec3f>(double)>& shape,
                               std::span<const Tri> faces, double requested, double tolerance) {
  if (!std::isfinite(requested)) throw InvalidInput("exaggeration factor is not finite");
  SafeFactor r;
  auto pairs_at = [&](double f) {
    ++r.evaluations;
    return find_self_intersections(shape(f), faces, std::numeric_limits<std::size_t>::max()).examples;
  };
  const auto base = pairs_at(0);
  r.base_pairs = base.size();
  // The base's own folds (and the triangles around them, one vertex ring) are left out: moving a fold
  // changes which of its triangles touch at every factor, which is not the exaggeration folding the face.
  std::vector<char> vertex_in_fold;
  for (const auto& [a, b] : base)
    for (std::uint32_t f : {a, b})
      for (std::uint32_t v : faces[f]) {
        if (vertex_in_fold.size() <= v) vertex_in_fold.resize(std::size_t(v) + 1, 0);
        vertex_in_fold[v] = 1;
      }
  auto masked = [&](std::uint32_t f) {
    for (std::uint32_t v : faces[f])
      if (v < vertex_in_fold.size() && vertex_in_fold[v]) return true;
    return false;
  };
  auto new_pairs = [&](double f) {
    std::uint64_t n = 0;
    for (const auto& [a, b] : pairs_at(f)) n += !masked(a) || !masked(b);
    return n;
  };
  r.pairs = requested == 0 ? 0 : new_pairs(requested);
  r.requested_ok = r.pairs == 0;
  if (r.requested_ok) {
    r.largest_safe = requested;
    return r;
  }
  double good = 0, bad = requested;
  const double stop = std::abs(requested) * tolerance;
  while (std::abs(bad - good) > stop) {
    const double mid = 0.5 * (good + bad);
    (new_pairs(mid) ? bad : good) = mid;
  }
  r.largest_safe = good;
  return r;
}

}  // namespace skinbank
