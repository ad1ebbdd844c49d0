#include "compute/mouth_closure.h"

#include <algorithm>
#include <deque>
#include <unordered_map>

namespace skinbank {
namespace {

enum class Row : char { Unknown, Upper, Lower, Corner };

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (std::uint64_t(a) << 32) | b;
}

}  // namespace

MouthClosure find_mouth_closure(const Mesh& mesh, std::uint32_t upper_inner, std::uint32_t lower_inner,
                                const Vec3f& up) {
  const std::size_t n = mesh.vertices.size();
  if (upper_inner >= n || lower_inner >= n || upper_inner == lower_inner) return {};
  const auto height = [&](std::uint32_t v) { return double(dot(mesh.vertices[v], up)); };
  if (!(height(upper_inner) > height(lower_inner))) return {};
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> faces_of;
  for (std::uint32_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) faces_of[edge_key(mesh.faces[f][k], mesh.faces[f][(k + 1) % 3])].push_back(f);
  if (!faces_of.count(edge_key(upper_inner, lower_inner))) return {};

  std::vector<Row> row(n, Row::Unknown);
  row[upper_inner] = Row::Upper;
  row[lower_inner] = Row::Lower;
  std::vector<char> in_band(mesh.faces.size(), 0);
  std::size_t band = 0, corner_faces = 0;
  const std::size_t limit = std::max<std::size_t>(2, mesh.faces.size() / 10);
  // Edges joining the lips, as (upper vertex, lower vertex).
  std::deque<std::pair<std::uint32_t, std::uint32_t>> crossing{{upper_inner, lower_inner}};
  while (!crossing.empty()) {
    const auto [u, w] = crossing.front();
    crossing.pop_front();
    for (const std::uint32_t f : faces_of[edge_key(u, w)]) {
      if (in_band[f]) continue;
      const Tri& t = mesh.faces[f];
      std::uint32_t c = t[0];
      for (int k = 0; k < 3; ++k)
        if (t[k] != u && t[k] != w) c = t[k];
      const double middle = 0.5 * (height(u) + height(w)), span = height(u) - height(w);
      if (!(span > 0)) return {};  // an edge joining the lips must run down from the upper one
      const Row seen = height(c) - middle > 0.25 * span    ? Row::Upper
                       : height(c) - middle < -0.25 * span ? Row::Lower
                                                           : Row::Corner;
      if (row[c] == Row::Unknown) row[c] = seen;
      if (row[c] != seen) return {};  // the rows do not separate: not a band between two lips
      in_band[f] = 1;
      if (++band > limit) return {};
      if (seen == Row::Corner)
        ++corner_faces;
      else if (seen == Row::Upper)
        crossing.emplace_back(c, w);
      else
        crossing.emplace_back(u, c);
    }
  }
  if (corner_faces != 2) return {};
  MouthClosure out;
  out.upper_inner = upper_inner;
  out.lower_inner = lower_inner;
  for (std::uint32_t f = 0; f < mesh.faces.size(); ++f)
    if (in_band[f]) out.faces.push_back(f);
  for (std::uint32_t v = 0; v < n; ++v) {
    if (row[v] == Row::Upper) out.upper.push_back(v);
    if (row[v] == Row::Lower) out.lower.push_back(v);
    if (row[v] == Row::Corner) out.corners.push_back(v);
  }
  return out;
}

MouthClosure mouth_closure_rows(std::span<const Tri> faces, std::span<const std::uint32_t> closure,
                                std::uint32_t upper_inner, std::uint32_t lower_inner) {
  std::unordered_map<std::uint64_t, int> edge_faces;
  std::unordered_map<std::uint32_t, int> vertex_faces;
  for (const std::uint32_t f : closure) {
    if (f >= faces.size()) return {};
    for (int k = 0; k < 3; ++k) {
      ++edge_faces[edge_key(faces[f][k], faces[f][(k + 1) % 3])];
      ++vertex_faces[faces[f][k]];
    }
  }
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> loop;  // boundary neighbours
  for (const auto& [key, count] : edge_faces)
    if (count == 1) {
      const auto a = std::uint32_t(key >> 32), b = std::uint32_t(key & 0xffffffffu);
      loop[a].push_back(b);
      loop[b].push_back(a);
    }
  for (const auto& [v, next] : loop)
    if (next.size() != 2) return {};
  const auto corner = [&](std::uint32_t v) { return vertex_faces[v] == 1; };
  // The loop's side holding `start`, in order from one corner to the other (corners left out): walk
  // both ways from it to a corner.
  const auto side = [&](std::uint32_t start, std::vector<std::uint32_t>& row,
                        std::vector<std::uint32_t>& ends) {
    if (!loop.count(start) || corner(start)) return false;
    std::vector<std::uint32_t> walks[2];
    for (int d = 0; d < 2; ++d) {
      std::uint32_t previous = start, at = loop[start][std::size_t(d)];
      for (std::size_t steps = 0; !corner(at); ++steps) {
        if (steps > loop.size()) return false;
        walks[d].push_back(at);
        const std::vector<std::uint32_t>& next = loop[at];
        const std::uint32_t following = next[0] == previous ? next[1] : next[0];
        previous = at;
        at = following;
      }
      ends.push_back(at);
    }
    row.assign(walks[0].rbegin(), walks[0].rend());
    row.push_back(start);
    row.insert(row.end(), walks[1].begin(), walks[1].end());
    return true;
  };
  MouthClosure out;
  std::vector<std::uint32_t> upper_ends, lower_ends;
  if (!side(upper_inner, out.upper, upper_ends) || !side(lower_inner, out.lower, lower_ends)) return {};
  // Both rows run from corners[0] to corners[1].
  if (upper_ends[0] == upper_ends[1]) return {};
  if (lower_ends[0] == upper_ends[1] && lower_ends[1] == upper_ends[0]) {
    std::reverse(out.lower.begin(), out.lower.end());
    std::swap(lower_ends[0], lower_ends[1]);
  }
  if (upper_ends != lower_ends) return {};
  if (out.upper.size() + out.lower.size() + 2 != loop.size()) return {};
  out.corners = upper_ends;
  out.upper_inner = upper_inner;
  out.lower_inner = lower_inner;
  out.faces.assign(closure.begin(), closure.end());
  std::sort(out.faces.begin(), out.faces.end());
  return out;
}

}  // namespace skinbank
