#include "compute/displacement_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "compute/loop_subdivision.h"

namespace skinbank {

std::vector<TexCoord> subdivide_texcoords(std::span<const Tri> template_faces, std::span<const TexCoord> template_uv,
                                          int levels) {
  for (const Tri& t : template_faces)
    for (std::uint32_t v : t)
      if (v >= template_uv.size())
        throw InvalidInput("subdivide_texcoords: face index " + std::to_string(v) + " of " +
                           std::to_string(template_uv.size()) + " vertices");
  const std::vector<LoopStep> steps =
      make_loop_steps(template_faces, std::uint32_t(template_uv.size()), levels);
  std::vector<TexCoord> uv(template_uv.begin(), template_uv.end());
  std::span<const Tri> parent = template_faces;
  for (const LoopStep& s : steps) {
    uv.resize(s.new_vertex_count());
    // The middle child of face f holds the points of f's edges (a,b), (b,c), (c,a) at positions 0, 1, 2.
    for (std::size_t f = 0; f < parent.size(); ++f) {
      const Tri& p = parent[f];
      const Tri& mid = s.faces[4 * f + 3];
      for (int k = 0; k < 3; ++k) {
        const TexCoord& a = uv[p[k]];
        const TexCoord& b = uv[p[(k + 1) % 3]];
        uv[mid[k]] = {0.5f * (a[0] + b[0]), 0.5f * (a[1] + b[1])};
      }
    }
    parent = s.faces;
  }
  return uv;
}

float DisplacementMap::sample(float u, float v) const {
  if (size == 0) return std::numeric_limits<float>::quiet_NaN();
  const float x = u * float(size) - 0.5f, y = (1.f - v) * float(size) - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float tx = x - fx, ty = y - fy;
  const std::int64_t n = size;
  const auto clamp = [n](std::int64_t i) { return std::clamp<std::int64_t>(i, 0, n - 1); };
  const std::int64_t i0 = clamp(std::int64_t(fx)), i1 = clamp(std::int64_t(fx) + 1);
  const std::int64_t j0 = clamp(std::int64_t(fy)), j1 = clamp(std::int64_t(fy) + 1);
  const float w[4] = {(1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty};
  const float val[4] = {d[std::size_t(i0 + n * j0)], d[std::size_t(i1 + n * j0)], d[std::size_t(i0 + n * j1)],
                        d[std::size_t(i1 + n * j1)]};
  double sum = 0, weight = 0;
  for (int k = 0; k < 4; ++k)
    if (!std::isnan(val[k])) {
      sum += double(w[k]) * val[k];
      weight += w[k];
    }
  if (weight > 0) return float(sum / weight);
  // All four present texels had zero weight (the point sits on a texel centre next to empty ones).
  for (int k = 0; k < 4; ++k)
    if (!std::isnan(val[k])) return val[k];
  return std::numeric_limits<float>::quiet_NaN();
}

DisplacementBaker::DisplacementBaker(std::uint32_t size) : size_(size) {
  if (size == 0 || size > 32768) throw InvalidInput("a displacement map must be 1 to 32768 texels wide");
  d_.assign(std::size_t(size) * size, std::numeric_limits<float>::quiet_NaN());
}

void DisplacementBaker::add(std::span<const Tri> faces, std::span<const TexCoord> uv, std::span<const float> d) {
  if (uv.size() != d.size()) throw InvalidInput("DisplacementBaker::add: texture coordinates and offsets differ in count");
  const double n = size_;
  for (const Tri& t : faces) {
    for (std::uint32_t v : t)
      if (v >= uv.size()) throw InvalidInput("DisplacementBaker::add: vertex index " + std::to_string(v) + " out of range");
    if (std::isnan(d[t[0]]) || std::isnan(d[t[1]]) || std::isnan(d[t[2]])) continue;
    // Texel centres are at integer (x, y).
    double x[3], y[3];
    for (int k = 0; k < 3; ++k) {
      x[k] = double(uv[t[k]][0]) * n - 0.5;
      y[k] = (1.0 - double(uv[t[k]][1])) * n - 0.5;
    }
    const double area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
    if (!(std::fabs(area) > 0)) continue;  // seen edge-on in texture space: its neighbours cover it
    const double lo_x = std::max(0.0, std::ceil(std::min({x[0], x[1], x[2]})));
    const double hi_x = std::min(n - 1, std::floor(std::max({x[0], x[1], x[2]})));
    const double lo_y = std::max(0.0, std::ceil(std::min({y[0], y[1], y[2]})));
    const double hi_y = std::min(n - 1, std::floor(std::max({y[0], y[1], y[2]})));
    // A texel centre on a shared edge is taken by both triangles; the larger d wins either way.
    const double eps = 1e-9;
    for (double py = lo_y; py <= hi_y; ++py)
      for (double px = lo_x; px <= hi_x; ++px) {
        const double b1 = ((px - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (py - y[0])) / area;
        const double b2 = ((x[1] - x[0]) * (py - y[0]) - (px - x[0]) * (y[1] - y[0])) / area;
        const double b0 = 1.0 - b1 - b2;
        if (b0 < -eps || b1 < -eps || b2 < -eps) continue;
        const float value = float(b0 * d[t[0]] + b1 * d[t[1]] + b2 * d[t[2]]);
        float& texel = d_[std::size_t(px) + std::size_t(py) * size_];
        if (std::isnan(texel) || value > texel) texel = value;
      }
  }
}

DisplacementMap DisplacementBaker::finish(std::uint32_t padding) && {
  DisplacementMap m;
  m.size = size_;
  m.d = std::move(d_);
  for (float v : m.d) m.covered += !std::isnan(v);
  const std::int64_t n = size_;
  std::vector<std::uint32_t> ring, next;
  for (std::int64_t j = 0; j < n; ++j)
    for (std::int64_t i = 0; i < n; ++i)
      if (std::isnan(m.d[std::size_t(i + n * j)])) {
        bool near = false;
        for (std::int64_t dj = -1; dj <= 1 && !near; ++dj)
          for (std::int64_t di = -1; di <= 1 && !near; ++di) {
            const std::int64_t a = i + di, b = j + dj;
            near = a >= 0 && b >= 0 && a < n && b < n && !std::isnan(m.d[std::size_t(a + n * b)]);
          }
        if (near) ring.push_back(std::uint32_t(i + n * j));
      }
  std::vector<float> values;
  for (std::uint32_t pass = 0; pass < padding && !ring.empty(); ++pass) {
    // Every texel of the ring takes the mean of the neighbours filled before this pass.
    values.resize(ring.size());
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const std::int64_t i = ring[k] % n, j = ring[k] / n;
      double sum = 0;
      int count = 0;
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t di = -1; di <= 1; ++di) {
          const std::int64_t a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= n || b >= n) continue;
          const float v = m.d[std::size_t(a + n * b)];
          if (!std::isnan(v)) {
            sum += v;
            ++count;
          }
        }
      values[k] = float(sum / count);
    }
    for (std::size_t k = 0; k < ring.size(); ++k) m.d[ring[k]] = values[k];
    m.padded += ring.size();
    next.clear();
    for (std::uint32_t r : ring) {
      const std::int64_t i = r % n, j = r / n;
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t di = -1; di <= 1; ++di) {
          const std::int64_t a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= n || b >= n) continue;
          const std::size_t idx = std::size_t(a + n * b);
          // Marked with a sentinel while gathering so that each texel joins the next ring once.
          if (std::isnan(m.d[idx]) && !std::signbit(m.d[idx])) {
            m.d[idx] = -std::numeric_limits<float>::quiet_NaN();
            next.push_back(std::uint32_t(idx));
          }
        }
    }
    for (std::uint32_t r : next) m.d[r] = std::numeric_limits<float>::quiet_NaN();
    ring.swap(next);
  }
  return m;
}

QuantizedMap quantize(const DisplacementMap& map) {
  QuantizedMap q;
  q.size = map.size;
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (float v : map.d) {
    if (std::isnan(v)) continue;
    if (!std::isfinite(v)) throw InvalidInput("the displacement map has a non-finite value");
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (!(lo <= hi)) throw InvalidInput("the displacement map has no value: no scan triangle is mapped");
  q.min = lo;
  q.max = hi;
  const double a = std::min(double(lo), 0.0), b = std::max(double(hi), 0.0);
  q.offset = a;
  q.scale = b > a ? (b - a) / 65535.0 : 1.0;
  const auto encode = [&](double v) {
    return std::uint16_t(std::clamp(std::lround((v - q.offset) / q.scale), 0l, 65535l));
  };
  const std::uint16_t zero = encode(0.0);
  q.values.resize(map.d.size());
  for (std::size_t i = 0; i < map.d.size(); ++i) q.values[i] = std::isnan(map.d[i]) ? zero : encode(map.d[i]);
  return q;
}

DisplacementMap dequantize(const QuantizedMap& q) {
  DisplacementMap m;
  m.size = q.size;
  m.d.resize(q.values.size());
  for (std::size_t i = 0; i < q.values.size(); ++i) m.d[i] = float(q.offset + q.scale * double(q.values[i]));
  m.covered = q.values.size();
  return m;
}

}  // namespace skinbank
