#include "stream/ibug68.h"

#include <cctype>
#include <cmath>
#include <string>
#include <vector>

#include "stream/csv_line.h"
#include "stream/detail/readers.h"
#include "stream/landmarks.h"
#include "stream/output_guard.h"

namespace skinbank::stream {
namespace {

// A landmark file larger than this is not a landmark file.
constexpr std::uintmax_t kMaxBytes = 64ull << 20;

//! The point number a row's name gives: its digits after an optional prefix of letters, '_' or '-'.
std::optional<int> point_number(const std::string& name) {
  std::size_t digits = 0;
  while (digits < name.size() && (std::isalpha(static_cast<unsigned char>(name[digits])) ||
                                  name[digits] == '_' || name[digits] == '-'))
    ++digits;
  if (digits == name.size() || name.size() - digits > 3) return std::nullopt;
  int n = 0;
  for (std::size_t i = digits; i < name.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(name[i]))) return std::nullopt;
    n = n * 10 + (name[i] - '0');
  }
  return n;
}

struct Row {
  std::size_t line = 0;
  int number = 0;
  std::vector<std::string> values;
};

}  // namespace

std::optional<Ibug68> read_ibug68(const std::filesystem::path& path) {
  require_regular_file(path);
  std::error_code ec;
  if (std::filesystem::file_size(path, ec) > kMaxBytes || ec)
    throw FormatError(path.string(), "too large for a landmark file");
  std::vector<Row> rows;
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".pp") {
    const std::vector<NamedPoint> points = read_landmarks(path);
    for (const NamedPoint& p : points)
      if (!point_number(p.name)) return std::nullopt;
    Ibug68 out;
    std::array<bool, kIbugPoints> seen{};
    for (const NamedPoint& p : points) {
      const int n = *point_number(p.name);
      if (n >= kIbugPoints || seen[std::size_t(n)])
        throw FormatError(path.string(),
                          "point '" + p.name + "': an iBUG-68 file numbers its 68 points 0-67, once each");
      seen[std::size_t(n)] = true;
      out.positions[std::size_t(n)] = p.position;
    }
    if (points.size() != std::size_t(kIbugPoints))
      throw FormatError(path.string(), std::to_string(points.size()) +
                                           " numbered points: an iBUG-68 file has 68, numbered 0-67");
    return out;
  }
  for (const CsvLine& line : read_csv_lines(path)) {
    const std::optional<int> n = point_number(line.fields.front());
    if (!n) {
      if (rows.empty()) continue;  // a header line
      return std::nullopt;
    }
    rows.push_back({line.number, *n, {line.fields.begin() + 1, line.fields.end()}});
  }
  if (rows.empty()) return std::nullopt;
  Ibug68 out;
  out.by_vertex = rows.front().values.size() == 1;
  std::array<bool, kIbugPoints> seen{};
  const auto fail = [&](const Row& r, const std::string& problem) {
    throw FormatError(path.string(), FormatError::Unit::Line, r.line, problem);
  };
  for (const Row& r : rows) {
    if (r.number >= kIbugPoints || seen[std::size_t(r.number)])
      fail(r,
           "point " + std::to_string(r.number) + ": an iBUG-68 file numbers its 68 points 0-67, once each");
    seen[std::size_t(r.number)] = true;
    if (r.values.size() != (out.by_vertex ? 1u : 3u))
      fail(r, std::string("expected ") + (out.by_vertex ? "point,vertex" : "point,x,y,z") +
                  " as on the first row, got " + std::to_string(r.values.size() + 1) + " fields");
    if (out.by_vertex) {
      std::int64_t v;
      if (!detail::parse_int(r.values[0], v) || v < 0 || v > 0xfffffffe)
        fail(r, "vertex index '" + r.values[0] + "' is not a vertex number");
      out.vertices[std::size_t(r.number)] = std::uint32_t(v);
    } else {
      float xyz[3];
      for (int k = 0; k < 3; ++k) {
        double x;
        if (!detail::parse_double(r.values[std::size_t(k)], x) || !(std::fabs(x) <= 3.4e38))
          fail(r, "coordinate '" + r.values[std::size_t(k)] + "' is not a finite number");
        xyz[k] = float(x);
      }
      out.positions[std::size_t(r.number)] = {xyz[0], xyz[1], xyz[2]};
    }
  }
  if (rows.size() != std::size_t(kIbugPoints))
    throw FormatError(path.string(),
                      std::to_string(rows.size()) + " numbered rows: an iBUG-68 file has 68, numbered 0-67");
  return out;
}

}  // namespace skinbank::stream
