// Landmark files are tiny (tens of points), so they are read whole with std::ifstream, unlike meshes.
#include "stream/landmarks.h"

#include <algorithm>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <optional>
#include <set>
#include <sstream>

#include "stream/detail/readers.h"
#include "stream/partial_files.h"

namespace skinbank::stream {
namespace {

using detail::parse_double;
using detail::parse_int;

// A landmark file larger than this is not a landmark file.
constexpr std::uintmax_t kMaxLandmarkFileBytes = 64ull << 20;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (detail::is_blank(s.front()) || s.front() == '\n')) s.remove_prefix(1);
  while (!s.empty() && (detail::is_blank(s.back()) || s.back() == '\n')) s.remove_suffix(1);
  return s;
}

std::string read_small_file(const std::filesystem::path& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw FormatError(path.string(), "cannot open: " + ec.message());
  if (size > kMaxLandmarkFileBytes) throw FormatError(path.string(), "too large for a landmark file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FormatError(path.string(), "cannot open");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw FormatError(path.string(), "read error");
  // A UTF-8 byte order mark, as spreadsheet programs write at the start of a CSV.
  if (text.starts_with("\xEF\xBB\xBF")) text.erase(0, 3);
  return text;
}

//! A field in double quotes (as spreadsheet programs quote text) without them; "" inside is one ".
//! Other fields as they are. The result views `storage` when it had to be rewritten.
std::string_view unquoted(std::string_view field, std::string& storage) {
  if (field.size() < 2 || field.front() != '"' || field.back() != '"') return field;
  field = field.substr(1, field.size() - 2);
  if (field.find('"') == std::string_view::npos) return field;
  storage.clear();
  for (std::size_t i = 0; i < field.size(); ++i) {
    storage += field[i];
    if (field[i] == '"' && i + 1 < field.size() && field[i + 1] == '"') ++i;
  }
  return storage;
}

//! Calls f(line_number, fields) for every line that is neither blank nor a '#' comment.
template <class F>
void for_each_csv_line(const std::string& text, F&& f) {
  std::size_t start = 0;
  std::uint64_t line_no = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    ++line_no;
    const std::string_view line = trim(std::string_view(text).substr(start, end - start));
    start = end + 1;
    if (line.empty() || line.front() == '#') continue;
    std::vector<std::string_view> fields;
    std::vector<std::string> storage;
    storage.reserve(line.size() + 1);  // one per field at most: never reallocated, fields view into it
    std::size_t b = 0;
    for (;;) {
      const std::size_t c = line.find(',', b);
      storage.emplace_back();
      fields.push_back(
          unquoted(trim(line.substr(b, c == std::string_view::npos ? std::string_view::npos : c - b)),
                   storage.back()));
      if (c == std::string_view::npos) break;
      b = c + 1;
    }
    f(line_no, fields);
  }
}

float parse_coordinate(const std::string& file, std::uint64_t line, std::string_view s) {
  double v;
  if (!parse_double(s, v))
    throw FormatError(file, FormatError::Unit::Line, line, "malformed number '" + std::string(s) + "'");
  if (!(std::fabs(v) <= double(FLT_MAX)))
    throw FormatError(file, FormatError::Unit::Line, line, "non-finite coordinate '" + std::string(s) + "'");
  return static_cast<float>(v);
}

void check_name(const std::string& file, std::uint64_t line, std::string_view name,
                std::set<std::string>& seen) {
  if (name.empty()) throw FormatError(file, FormatError::Unit::Line, line, "empty landmark name");
  if (!seen.insert(std::string(name)).second)
    throw FormatError(file, FormatError::Unit::Line, line,
                      "duplicate landmark name '" + std::string(name) + "'");
}

std::vector<NamedPoint> read_landmarks_csv(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string text = read_small_file(path);
  std::vector<NamedPoint> points;
  std::set<std::string> seen;
  bool first = true;
  for_each_csv_line(text, [&](std::uint64_t line, const std::vector<std::string_view>& f) {
    const bool is_first = first;
    first = false;
    if (is_first && f.size() == 4 && f[0] == "name" && f[1] == "x" && f[2] == "y" && f[3] == "z") return;
    if (f.size() != 4)
      throw FormatError(file, FormatError::Unit::Line, line,
                        "expected 4 fields name,x,y,z, found " + std::to_string(f.size()));
    check_name(file, line, f[0], seen);
    points.push_back({std::string(f[0]),
                      {parse_coordinate(file, line, f[1]), parse_coordinate(file, line, f[2]),
                       parse_coordinate(file, line, f[3])}});
  });
  return points;
}

std::string decode_xml_entities(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '&') {
      out += s[i];
      continue;
    }
    static constexpr std::pair<std::string_view, char> kEntities[] = {
        {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
    bool matched = false;
    for (const auto& [ent, ch] : kEntities)
      if (s.substr(i, ent.size()) == ent) {
        out += ch;
        i += ent.size() - 1;
        matched = true;
        break;
      }
    if (!matched) out += '&';
  }
  return out;
}

//! MeshLab PickedPoints: `<point x=".." y=".." z=".." active="1" name=".."/>`, attributes in any order,
//! either quote style. Only <point> tags are read; comments and every other tag are skipped.
std::vector<NamedPoint> read_picked_points(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string text = read_small_file(path);
  std::vector<NamedPoint> points;
  std::set<std::string> seen;
  auto line_of = [&](std::size_t pos) {
    return 1 + static_cast<std::uint64_t>(
                   std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
  };
  auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  std::size_t i = 0;
  while ((i = text.find('<', i)) != std::string::npos) {
    if (text.compare(i, 4, "<!--") == 0) {
      const std::size_t e = text.find("-->", i + 4);
      if (e == std::string::npos)
        throw FormatError(file, FormatError::Unit::Line, line_of(i), "unterminated comment");
      i = e + 3;
      continue;
    }
    const bool is_point = text.compare(i, 6, "<point") == 0 && i + 6 < text.size() &&
                          (is_space(text[i + 6]) || text[i + 6] == '/' || text[i + 6] == '>');
    if (!is_point) {
      ++i;
      continue;
    }
    const std::size_t tag = i;
    const std::uint64_t line = line_of(tag);
    i += 6;
    std::string name, active = "1";
    std::optional<float> xyz[3];
    bool has_name = false;
    for (;;) {
      while (i < text.size() && is_space(text[i])) ++i;
      if (i >= text.size())
        throw FormatError(file, FormatError::Unit::Line, line, "unterminated <point> tag");
      if (text[i] == '>' || text.compare(i, 2, "/>") == 0) break;
      const std::size_t key_begin = i;
      while (i < text.size() && !is_space(text[i]) && text[i] != '=' && text[i] != '>' && text[i] != '/') ++i;
      const std::string key = text.substr(key_begin, i - key_begin);
      while (i < text.size() && is_space(text[i])) ++i;
      if (key.empty() || i >= text.size() || text[i] != '=')
        throw FormatError(file, FormatError::Unit::Line, line, "malformed attribute in <point>");
      ++i;
      while (i < text.size() && is_space(text[i])) ++i;
      if (i >= text.size() || (text[i] != '"' && text[i] != '\''))
        throw FormatError(file, FormatError::Unit::Line, line, "attribute '" + key + "' is not quoted");
      const char quote = text[i++];
      const std::size_t value_end = text.find(quote, i);
      if (value_end == std::string::npos)
        throw FormatError(file, FormatError::Unit::Line, line, "unterminated attribute value");
      const std::string value = decode_xml_entities(std::string_view(text).substr(i, value_end - i));
      i = value_end + 1;
      if (key == "x" || key == "y" || key == "z") {
        xyz[key[0] - 'x'] = parse_coordinate(file, line, trim(value));
      } else if (key == "name") {
        name = std::string(trim(value));
        has_name = true;
      } else if (key == "active") {
        active = std::string(trim(value));
      }
    }
    if (!has_name || !xyz[0] || !xyz[1] || !xyz[2])
      throw FormatError(file, FormatError::Unit::Line, line, "<point> lacks x, y, z or name");
    if (active == "0") continue;
    check_name(file, line, name, seen);
    points.push_back({name, {*xyz[0], *xyz[1], *xyz[2]}});
  }
  return points;
}

}  // namespace

std::vector<NamedVertex> read_template_landmarks(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string text = read_small_file(path);
  std::vector<NamedVertex> result;
  std::set<std::string> seen;
  bool first = true;
  for_each_csv_line(text, [&](std::uint64_t line, const std::vector<std::string_view>& f) {
    const bool is_first = first;
    first = false;
    if (is_first && f.size() == 2 && f[0] == "name" && f[1] == "vertex") return;
    if (f.size() != 2)
      throw FormatError(file, FormatError::Unit::Line, line,
                        "expected 2 fields name,vertex, found " + std::to_string(f.size()));
    check_name(file, line, f[0], seen);
    std::int64_t v;
    if (!parse_int(f[1], v))
      throw FormatError(file, FormatError::Unit::Line, line,
                        "malformed vertex index '" + std::string(f[1]) + "'");
    if (v < 0)
      throw FormatError(file, FormatError::Unit::Line, line, "negative vertex index " + std::to_string(v));
    if (v > std::int64_t(std::numeric_limits<std::uint32_t>::max()))
      throw FormatError(file, FormatError::Unit::Line, line,
                        "vertex index " + std::to_string(v) + " too large");
    result.push_back({std::string(f[0]), static_cast<std::uint32_t>(v)});
  });
  return result;
}

std::vector<NamedPoint> read_landmarks(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".pp" ? read_picked_points(path) : read_landmarks_csv(path);
}

namespace {

// Names that both formats can carry: no separators, quotes or markup, no edge blanks, unique.
void check_writable(const std::filesystem::path& path, const std::vector<NamedPoint>& points) {
  std::set<std::string> seen;
  for (const NamedPoint& p : points) {
    if (p.name.empty() || p.name.find_first_of(",\n\r\"'<>&") != std::string::npos || p.name.front() == '#' ||
        trim(p.name) != p.name)
      throw InvalidInput(path.string() + ": landmark name '" + p.name + "' cannot be written");
    if (!seen.insert(p.name).second)
      throw InvalidInput(path.string() + ": duplicate landmark name '" + p.name + "'");
    if (!is_finite(p.position)) throw InvalidInput(path.string() + ": non-finite landmark '" + p.name + "'");
  }
}

std::string shortest(float c) {
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, c).ptr);
}

void write_text_file(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path partial = path.string() + ".partial";
  const PartialFile registration(partial);
  {
    std::ofstream out(partial, std::ios::binary);
    if (!out) throw FormatError(path.string(), "cannot create file");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(partial, ec);
      throw FormatError(path.string(), "write failed (disk full?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec) throw FormatError(path.string(), "cannot rename the finished file into place: " + ec.message());
}

}  // namespace

void write_landmarks_csv(const std::filesystem::path& path, const std::vector<NamedPoint>& points) {
  check_writable(path, points);
  std::string text = "name,x,y,z\n";
  for (const NamedPoint& p : points)
    text += p.name + ',' + shortest(p.position.x) + ',' + shortest(p.position.y) + ',' +
            shortest(p.position.z) + '\n';
  write_text_file(path, text);
}

void write_picked_points(const std::filesystem::path& path, const std::vector<NamedPoint>& points) {
  check_writable(path, points);
  std::string text = "<!DOCTYPE PickedPoints>\n<PickedPoints>\n";
  for (const NamedPoint& p : points)
    text += " <point x=\"" + shortest(p.position.x) + "\" y=\"" + shortest(p.position.y) + "\" z=\"" +
            shortest(p.position.z) + "\" active=\"1\" name=\"" + p.name + "\"/>\n";
  text += "</PickedPoints>\n";
  write_text_file(path, text);
}

void write_landmarks(const std::filesystem::path& path, const std::vector<NamedPoint>& points) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".pp")
    write_picked_points(path, points);
  else
    write_landmarks_csv(path, points);
}

}  // namespace skinbank::stream
