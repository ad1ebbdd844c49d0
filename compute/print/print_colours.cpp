#include "compute/print/print_colours.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace skinbank::print {
namespace {

// The sources sorted into the cells of a uniform grid over their bounding box, about one per cell.
class PointGrid {
 public:
  explicit PointGrid(std::span<const Vec3f> points) : points_(points) {
    for (const Vec3f& p : points) box_.add(p);
    const Vec3d ext = static_cast<Vec3d>(box_.hi - box_.lo);
    const double volume = std::max(ext.x, 1e-9) * std::max(ext.y, 1e-9) * std::max(ext.z, 1e-9);
    cell_ = std::max(std::cbrt(volume / double(points.size())), 1e-9);
    for (int k = 0; k < 3; ++k) {
      const double e = k == 0 ? ext.x : (k == 1 ? ext.y : ext.z);
      n_[k] = std::clamp<std::int64_t>(std::int64_t(e / cell_) + 1, 1, 1024);
    }
    for (int k = 0; k < 3; ++k) {
      const double e = k == 0 ? ext.x : (k == 1 ? ext.y : ext.z);
      size_[k] = std::max(e / double(n_[k]), 1e-9);
    }
    const std::size_t cells = std::size_t(n_[0] * n_[1] * n_[2]);
    start_.assign(cells + 1, 0);
    for (const Vec3f& p : points) ++start_[cell_of(p) + 1];
    for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
    order_.resize(points.size());
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < points.size(); ++i) order_[fill[cell_of(points[i])]++] = std::uint32_t(i);
  }

  //! The index of the point nearest to q: rings of cells grown until no closer point can remain.
  std::uint32_t nearest(const Vec3f& q) const {
    std::int64_t c[3];
    coords(q, c);
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t found = 0;
    const double min_size = std::min({size_[0], size_[1], size_[2]});
    for (std::int64_t r = 0;; ++r) {
      for (std::int64_t i = c[0] - r; i <= c[0] + r; ++i)
        for (std::int64_t j = c[1] - r; j <= c[1] + r; ++j)
          for (std::int64_t k = c[2] - r; k <= c[2] + r; ++k) {
            if (std::max({std::abs(i - c[0]), std::abs(j - c[1]), std::abs(k - c[2])}) != r) continue;
            if (i < 0 || j < 0 || k < 0 || i >= n_[0] || j >= n_[1] || k >= n_[2]) continue;
            const std::size_t cell = std::size_t((k * n_[1] + j) * n_[0] + i);
            for (std::uint32_t s = start_[cell]; s < start_[cell + 1]; ++s) {
              const double d = squared_norm(static_cast<Vec3d>(points_[order_[s]]) - static_cast<Vec3d>(q));
              if (d < best) {
                best = d;
                found = order_[s];
              }
            }
          }
      // Every point not yet seen lies at least r cells (of the smallest size) away; a query outside
      // the grid is clamped onto it, so that distance also bounds the rings still to come from there.
      const double reach = double(r) * min_size;
      if (best < std::numeric_limits<double>::infinity() && reach * reach >= best + outside(q)) return found;
      if (r > n_[0] + n_[1] + n_[2]) return found;
    }
  }

 private:
  void coords(const Vec3f& p, std::int64_t c[3]) const {
    const double v[3] = {double(p.x) - box_.lo.x, double(p.y) - box_.lo.y, double(p.z) - box_.lo.z};
    for (int k = 0; k < 3; ++k)
      c[k] = std::clamp<std::int64_t>(std::int64_t(std::floor(v[k] / size_[k])), 0, n_[k] - 1);
  }
  std::size_t cell_of(const Vec3f& p) const {
    std::int64_t c[3];
    coords(p, c);
    return std::size_t((c[2] * n_[1] + c[1]) * n_[0] + c[0]);
  }
  // A query outside the box is farther from every point than its clamped cell says: that distance is
  // allowed for (squared, conservatively added) before the rings stop.
  double outside(const Vec3f& q) const {
    double d2 = 0;
    const double v[3] = {q.x, q.y, q.z}, lo[3] = {box_.lo.x, box_.lo.y, box_.lo.z},
                 hi[3] = {box_.hi.x, box_.hi.y, box_.hi.z};
    for (int k = 0; k < 3; ++k) {
      const double e = v[k] < lo[k] ? lo[k] - v[k] : (v[k] > hi[k] ? v[k] - hi[k] : 0);
      d2 += e * e;
    }
    return d2;
  }

  std::span<const Vec3f> points_;
  Box3f box_;
  double cell_ = 1, size_[3] = {1, 1, 1};
  std::int64_t n_[3] = {1, 1, 1};
  std::vector<std::uint32_t> start_, order_;
};

}  // namespace

std::vector<Colour8> nearest_colours(std::span<const Vec3f> source, std::span<const Colour8> colours,
                                     std::span<const Vec3f> targets) {
  if (source.empty()) throw InvalidInput("no coloured vertices to take colours from");
  if (colours.size() != source.size())
    throw InvalidInput(std::to_string(colours.size()) + " colours for " + std::to_string(source.size()) +
                       " vertices");
  const PointGrid grid(source);
  std::vector<Colour8> out(targets.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, targets.size(), 4096), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) out[i] = colours[grid.nearest(targets[i])];
  });
  return out;
}

}  // namespace skinbank::print
