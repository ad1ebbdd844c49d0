#include "stream/obj_texcoords.h"

#include <cfloat>
#include <cmath>
#include <fstream>
#include <string>

#include "stream/detail/readers.h"

namespace skinbank::stream {

std::vector<TexCoord> read_obj_vertex_texcoords(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(path.string(), "cannot open file");
  std::vector<TexCoord> vt;
  std::vector<TexCoord> per_vertex;
  std::vector<char> seen;
  std::uint64_t vertices = 0, line_no = 0;
  const auto fail = [&](const std::string& problem) {
    throw FormatError(path.string(), FormatError::Unit::Line, line_no, problem);
  };
  std::string line;
  while (std::getline(in, line)) {
    ++line_no;
    std::string_view rest(line);
    const std::string_view kw = detail::next_word(rest);
    if (kw == "v") {
      ++vertices;
      per_vertex.push_back({0, 0});
      seen.push_back(0);
    } else if (kw == "vt") {
      TexCoord t{};
      for (float& c : t) {
        double x;
        const std::string_view w = detail::next_word(rest);
        if (!detail::parse_double(w, x) || !(std::fabs(x) <= double(FLT_MAX)))
          fail("malformed texture coordinate '" + std::string(w) + "'");
        c = float(x);
      }
      vt.push_back(t);
    } else if (kw == "f") {
      for (std::string_view w = detail::next_word(rest); !w.empty() && w.front() != '#';
           w = detail::next_word(rest)) {
        const std::size_t slash = w.find('/');
        const std::string_view vs = w.substr(0, slash);
        const std::string_view ts = slash == std::string_view::npos
                                        ? std::string_view{}
                                        : w.substr(slash + 1, w.find('/', slash + 1) - slash - 1);
        std::int64_t vi, ti;
        if (!detail::parse_int(vs, vi)) fail("malformed face corner '" + std::string(w) + "'");
        if (ts.empty()) fail("face corner '" + std::string(w) + "' names no texture coordinate");
        if (!detail::parse_int(ts, ti)) fail("malformed face corner '" + std::string(w) + "'");
        const std::int64_t v = vi > 0 ? vi - 1 : std::int64_t(vertices) + vi;
        const std::int64_t t = ti > 0 ? ti - 1 : std::int64_t(vt.size()) + ti;
        if (vi == 0 || v < 0 || std::uint64_t(v) >= vertices)
          fail("vertex index " + std::to_string(vi) + " out of range");
        if (ti == 0 || t < 0 || std::uint64_t(t) >= vt.size())
          fail("texture coordinate index " + std::to_string(ti) + " out of range");
        if (seen[v] && per_vertex[v] != vt[t])
          fail("vertex " + std::to_string(v + 1) +
               " has two texture coordinates (a UV seam); per-vertex coordinates need one chart");
        per_vertex[v] = vt[t];
        seen[v] = 1;
      }
    }
  }
  if (vt.empty()) throw FormatError(path.string(), "no texture coordinates (vt)");
  for (std::size_t v = 0; v < seen.size(); ++v)
    if (!seen[v]) throw FormatError(path.string(), "vertex " + std::to_string(v + 1) + " is on no face");
  return per_vertex;
}

}  // namespace skinbank::stream
