// The parsers of option values that the option tables (operation_options.cpp) check values with:
// they belong with the tables, in skinbank_pipeline_core, so that describing an operation's options
// does not link the operation (a program that reconstitutes would otherwise link the fit and dlib).
// Declared with their operations: fit.h, build.h, render.h.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>

#include "core/errors.h"
#include "pipeline/build.h"
#include "pipeline/fit.h"
#include "pipeline/option_table.h"
#include "pipeline/render.h"

namespace skinbank::pipeline {
namespace {

using render::Rgba8;

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(s);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!s.empty() && s.back() == sep) parts.emplace_back();
  return parts;
}

// Parses a comma-separated list of exactly `count_min`..`count_max` finite floats.
std::vector<float> parse_floats(const std::string& s, std::size_t count_min, std::size_t count_max,
                                const std::string& option) {
  std::vector<float> values;
  for (const std::string& part : split(s, ',')) {
    char* end = nullptr;
    const float v = std::strtof(part.c_str(), &end);
    if (part.empty() || end != part.c_str() + part.size() || !std::isfinite(v))
      throw InvalidInput(option + ": '" + part + "' is not a number");
    values.push_back(v);
  }
  if (values.size() < count_min || values.size() > count_max)
    throw InvalidInput(option + ": expected " +
                       (count_min == count_max
                            ? std::to_string(count_min)
                            : std::to_string(count_min) + " or " + std::to_string(count_max)) +
                       " comma-separated numbers, got '" + s + "'");
  return values;
}

}  // namespace

Vec3f parse_axis(const std::string& text, const char* option) {
  static const std::map<std::string, Vec3f> named = {{"+x", {1, 0, 0}}, {"x", {1, 0, 0}}, {"-x", {-1, 0, 0}},
                                                     {"+y", {0, 1, 0}}, {"y", {0, 1, 0}}, {"-y", {0, -1, 0}},
                                                     {"+z", {0, 0, 1}}, {"z", {0, 0, 1}}, {"-z", {0, 0, -1}}};
  if (auto it = named.find(text); it != named.end()) return it->second;
  Vec3f v;
  if (std::sscanf(text.c_str(), "%f,%f,%f", &v.x, &v.y, &v.z) == 3 && is_finite(v) && squared_norm(v) > 0)
    return normalized(v);
  throw InvalidInput(std::string(option) + ": '" + text + "' is not an axis (use +x, -y, z or x,y,z)");
}

ShardSpec parse_shard(const std::string& text) {
  const std::size_t slash = text.find('/');
  ShardSpec s;
  const auto number = [&](const std::string& part, unsigned& out) {
    char* end = nullptr;
    const long v = std::strtol(part.c_str(), &end, 10);
    if (part.empty() || *end != '\0' || v < 0 || v > 1000000) return false;
    out = unsigned(v);
    return true;
  };
  if (slash == std::string::npos || !number(text.substr(0, slash), s.index) ||
      !number(text.substr(slash + 1), s.count) || s.count == 0 || s.index >= s.count)
    throw OptionError("shard", "'" + text + "' is not K/N with 0 <= K < N (e.g. 0/8)");
  return s;
}

std::uint64_t parse_memory_size(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  std::string unit(end);
  for (char& c : unit) c = char(std::toupper(static_cast<unsigned char>(c)));
  if (unit.ends_with("IB")) unit.resize(unit.size() - 2);
  if (unit.ends_with("B")) unit.pop_back();
  const double scale = unit.empty()  ? 1
                       : unit == "K" ? 1 << 10
                       : unit == "M" ? 1 << 20
                       : unit == "G" ? 1 << 30
                                     : 0;
  if (end == text.c_str() || scale == 0 || !(v > 0) || !std::isfinite(v))
    throw OptionError("max_memory", "'" + text + "' is not a size such as 8G or 512M");
  return std::uint64_t(v * scale);
}

Zoom parse_zoom(const std::string& text) {
  const auto parts = split(text, ',');
  Zoom zoom;
  const std::string first = parts.empty() ? std::string() : parts.front();
  char* end = nullptr;
  std::strtof(first.c_str(), &end);
  if (!first.empty() && end != first.c_str() + first.size()) {
    zoom.landmark = first;
    if (parts.size() > 1) zoom.radius = parse_floats(text.substr(first.size() + 1), 1, 1, "`zoom`")[0];
    return zoom;
  }
  const auto v = parse_floats(text, 3, 4, "`zoom`");
  zoom.center = {v[0], v[1], v[2]};
  if (v.size() == 4) zoom.radius = v[3];
  return zoom;
}

std::pair<std::uint32_t, std::uint32_t> parse_picture_size(const std::string& s, const std::string& option) {
  const auto x = s.find('x');
  auto number = [&](const std::string& part) {
    char* end = nullptr;
    const long v = std::strtol(part.c_str(), &end, 10);
    if (part.empty() || end != part.c_str() + part.size() || v <= 0 || v > 32768)
      throw InvalidInput(option + ": '" + s + "' is not WxH with sides 1..32768");
    return std::uint32_t(v);
  };
  if (x == std::string::npos) return {number(s), number(s)};
  return {number(s.substr(0, x)), number(s.substr(x + 1))};
}

Rgba8 parse_background(const std::string& s) {
  if (s == "transparent" || s == "none") return {0, 0, 0, 0};
  if (s == "white") return {255, 255, 255, 255};
  if (s == "black") return {0, 0, 0, 255};
  if (s == "grey" || s == "gray") return {128, 128, 128, 255};
  auto hex = [&](std::size_t at) { return std::uint8_t(std::stoul(s.substr(at, 2), nullptr, 16)); };
  const bool digits = s.size() > 1 && std::all_of(s.begin() + 1, s.end(), [](char c) {
                        return std::isxdigit(static_cast<unsigned char>(c));
                      });
  if (!s.empty() && s[0] == '#' && digits && s.size() == 7) return {hex(1), hex(3), hex(5), 255};
  if (!s.empty() && s[0] == '#' && digits && s.size() == 9) return {hex(1), hex(3), hex(5), hex(7)};
  throw InvalidInput("`background`: '" + s +
                     "' is not transparent, white, black, grey, #rrggbb or #rrggbbaa");
}

std::vector<render::View> parse_views(const std::string& s) {
  const auto parts = split(s, ',');
  bool numeric = parts.size() == 3;
  for (const auto& p : parts) {
    char* end = nullptr;
    std::strtof(p.c_str(), &end);
    numeric = numeric && !p.empty() && end == p.c_str() + p.size();
  }
  if (numeric) {
    const auto d = parse_floats(s, 3, 3, "`view`");
    return {render::view_along({d[0], d[1], d[2]})};
  }
  std::vector<render::View> views;
  // "face": upright from the front of the face, wherever the mesh's axes put it (set per picture).
  for (const auto& p : parts)
    views.push_back(p == "face" ? render::View{"face", {0, 0, -1}, {0, 1, 0}} : render::named_view(p));
  if (views.empty()) throw InvalidInput("`view`: no view given");
  return views;
}

std::pair<float, float> parse_range(const std::string& text) {
  const auto r = parse_floats(text, 2, 2, "`range`");
  if (r[0] > r[1]) throw InvalidInput("`range`: min > max");
  return {r[0], r[1]};
}

}  // namespace skinbank::pipeline
