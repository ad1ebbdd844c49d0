#include "compute/displacement_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "compute/loop_subdivision.h"

namespace skinbank {

std::vector<TexCoord> subdivide_texcoords(std::span<const Tri> template_faces,
                                          std::span<const TexCoord> template_uv, int levels) {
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

DisplacementBaker::DisplacementBaker(std::uint32_t size, bool normals) : size_(size) {
  if (size == 0 || size > 32768) throw InvalidInput("a displacement map must be 1 to 32768 texels wide");
  d_.assign(std::size_t(size) * size, std::numeric_limits<float>::quiet_NaN());
  if (normals) n_.assign(d_.size(), {0.f, 0.f, 1.f});
}

void DisplacementBaker::add(std::span<const Tri> faces, std::span<const TexCoord> uv,
                            std::span<const float> d, std::span<const std::array<float, 3>> normals) {
  if (uv.size() != d.size())
    throw InvalidInput("DisplacementBaker::add: texture coordinates and offsets differ in count");
  const bool with_normals = !n_.empty();
  if (with_normals && normals.size() != d.size())
    throw InvalidInput("DisplacementBaker::add: one normal per vertex is needed");
  const double n = size_;
  for (const Tri& t : faces) {
    for (std::uint32_t v : t)
      if (v >= uv.size())
        throw InvalidInput("DisplacementBaker::add: vertex index " + std::to_string(v) + " out of range");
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
        const std::size_t at = std::size_t(px) + std::size_t(py) * size_;
        float& texel = d_[at];
        if (!(std::isnan(texel) || value > texel)) continue;
        texel = value;
        if (with_normals) {
          std::array<double, 3> s{};
          for (int c = 0; c < 3; ++c)
            s[c] = b0 * normals[t[0]][c] + b1 * normals[t[1]][c] + b2 * normals[t[2]][c];
          const double len = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
          n_[at] = len > 0 ? std::array<float, 3>{float(s[0] / len), float(s[1] / len), float(s[2] / len)}
                           : std::array<float, 3>{0.f, 0.f, 1.f};
        }
      }
  }
}

DisplacementMap DisplacementBaker::finish(std::uint32_t padding) && {
  DisplacementMap m;
  m.size = size_;
  m.d = std::move(d_);
  m.normals = std::move(n_);
  const bool with_normals = !m.normals.empty();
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
  std::vector<std::array<float, 3>> normal_values;
  for (std::uint32_t pass = 0; pass < padding && !ring.empty(); ++pass) {
    // Every texel of the ring takes the mean of the neighbours filled before this pass.
    values.resize(ring.size());
    normal_values.resize(with_normals ? ring.size() : 0);
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const std::int64_t i = ring[k] % n, j = ring[k] / n;
      double sum = 0;
      std::array<double, 3> nsum{};
      int count = 0;
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t di = -1; di <= 1; ++di) {
          const std::int64_t a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= n || b >= n) continue;
          const float v = m.d[std::size_t(a + n * b)];
          if (!std::isnan(v)) {
            sum += v;
            if (with_normals)
              for (int c = 0; c < 3; ++c) nsum[c] += m.normals[std::size_t(a + n * b)][c];
            ++count;
          }
        }
      values[k] = float(sum / count);
      if (with_normals) {
        const double len = std::sqrt(nsum[0] * nsum[0] + nsum[1] * nsum[1] + nsum[2] * nsum[2]);
        normal_values[k] =
            len > 0 ? std::array<float, 3>{float(nsum[0] / len), float(nsum[1] / len), float(nsum[2] / len)}
                    : std::array<float, 3>{0.f, 0.f, 1.f};
      }
    }
    for (std::size_t k = 0; k < ring.size(); ++k) {
      m.d[ring[k]] = values[k];
      if (with_normals) m.normals[ring[k]] = normal_values[k];
    }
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

std::vector<std::array<float, 3>> tangent_space_normals(const NormalMesh& domain,
                                                        std::span<const TexCoord> domain_uv,
                                                        std::span<const SkinTuple> tuples,
                                                        std::span<const Vec3f> scan_normals) {
  if (scan_normals.size() != tuples.size())
    throw InvalidInput("tangent_space_normals: one scan normal per tuple is needed");
  std::vector<std::array<float, 3>> out(tuples.size(), {0.f, 0.f, 1.f});
  for (std::size_t i = 0; i < tuples.size(); ++i) {
    const SkinTuple& t = tuples[i];
    if (!t.mapped()) continue;
    if (t.triangle >= domain.faces.size())
      throw InvalidInput("tangent_space_normals: a tuple's triangle is out of range");
    const Tri& f = domain.faces[t.triangle];
    const double w = 1.0 - t.u - t.v;
    Vec3d nz = static_cast<Vec3d>(domain.normals[f[0]]) * w +
               static_cast<Vec3d>(domain.normals[f[1]]) * double(t.u) +
               static_cast<Vec3d>(domain.normals[f[2]]) * double(t.v);
    nz = normalized(nz);
    // dP/du of the triangle's texture mapping (the standard tangent of normal mapping).
    const Vec3d e1 = static_cast<Vec3d>(domain.vertices[f[1]] - domain.vertices[f[0]]);
    const Vec3d e2 = static_cast<Vec3d>(domain.vertices[f[2]] - domain.vertices[f[0]]);
    const double du1 = domain_uv[f[1]][0] - domain_uv[f[0]][0], dv1 = domain_uv[f[1]][1] - domain_uv[f[0]][1];
    const double du2 = domain_uv[f[2]][0] - domain_uv[f[0]][0], dv2 = domain_uv[f[2]][1] - domain_uv[f[0]][1];
    const double det = du1 * dv2 - du2 * dv1;
    if (!(std::fabs(det) > 0) || !(norm(nz) > 0)) continue;
    const Vec3d tu = (e1 * dv2 - e2 * dv1) / det, tv = (e2 * du1 - e1 * du2) / det;
    const Vec3d x = normalized(tu - nz * dot(nz, tu));
    Vec3d y = cross(nz, x);
    if (dot(y, tv) < 0) y = -y;  // a mirrored texture: +y still points to increasing v
    const Vec3d n = normalized(static_cast<Vec3d>(scan_normals[i]));
    out[i] = {float(dot(n, x)), float(dot(n, y)), float(dot(n, nz))};
  }
  return out;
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
