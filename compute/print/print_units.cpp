#include "compute/print/print_units.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace skinbank::print {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

//! Splits "1.5 mm" into the number and the (lower-cased) unit suffix.
bool split_number(std::string_view text, double& value, std::string& unit) {
  text = trim(text);
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr == text.data()) return false;
  unit.clear();
  for (char c : trim(std::string_view(ptr, static_cast<std::size_t>(end - ptr))))
    unit.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  return std::isfinite(value);
}

}  // namespace

double parse_length_mm(std::string_view text) {
  double value = 0;
  std::string unit;
  if (!split_number(text, value, unit) || value < 0)
    throw InvalidInput("'" + std::string(text) + "' is not a length (examples: 60mm, 6cm, 1.5)");
  if (unit.empty() || unit == "mm") return value;
  if (unit == "cm") return value * 10.0;
  throw InvalidInput("'" + std::string(text) + "': unknown length unit '" + unit + "' (use mm or cm)");
}

std::uint64_t parse_byte_size(std::string_view text) {
  double value = 0;
  std::string unit;
  if (!split_number(text, value, unit) || value < 0)
    throw InvalidInput("'" + std::string(text) + "' is not a memory size (examples: 8GiB, 512MiB)");
  double factor = 0;
  if (unit.empty() || unit == "b")
    factor = 1;
  else if (unit == "k" || unit == "kb" || unit == "kib")
    factor = 1024.0;
  else if (unit == "m" || unit == "mb" || unit == "mib")
    factor = 1024.0 * 1024.0;
  else if (unit == "g" || unit == "gb" || unit == "gib")
    factor = 1024.0 * 1024.0 * 1024.0;
  else if (unit == "t" || unit == "tb" || unit == "tib")
    factor = 1024.0 * 1024.0 * 1024.0 * 1024.0;
  else
    throw InvalidInput("'" + std::string(text) + "': unknown size unit '" + unit + "' (use KiB, MiB, GiB)");
  double bytes = value * factor;
  if (bytes >= 1.8e19) throw InvalidInput("'" + std::string(text) + "' is too large");
  return static_cast<std::uint64_t>(bytes);
}

Box3f referenced_bounds(const Mesh& mesh) {
  Box3f box;
  for (const Tri& t : mesh.faces)
    for (std::uint32_t v : t)
      if (v < mesh.vertices.size()) box.add(mesh.vertices[v]);
  return box;
}

Box3f referenced_bounds(const SurfaceSource& surface) {
  Box3f box;
  const std::size_t n = surface.vertices.size();
  std::uint64_t seen = 0;
  surface.for_each_chunk([&](std::span<const Tri> faces) {
    for (const Tri& t : faces) {
      for (std::uint32_t v : t) {
        if (v >= n)
          throw InvalidInput("face " + std::to_string(seen) + " refers to vertex " + std::to_string(v) +
                             " of " + std::to_string(n));
        box.add(surface.vertices[v]);
      }
      ++seen;
    }
  });
  return box;
}

double scale_for_height(const Box3f& box, double height_mm) {
  if (!(height_mm > 0) || !std::isfinite(height_mm)) throw InvalidInput("the print height must be positive");
  if (box.empty()) throw InvalidInput("the mesh has no triangles to print");
  double extent = double(box.hi.y) - double(box.lo.y);
  if (!(extent > 0)) throw InvalidInput("the mesh has no extent along y (the up axis); use --scale");
  return height_mm / extent;
}

double scale_for_height(const Mesh& mesh, double height_mm) {
  return scale_for_height(referenced_bounds(mesh), height_mm);
}

void scale_to_print(std::span<Vec3f> vertices, const Box3f& box, double factor) {
  if (!(factor > 0) || !std::isfinite(factor)) throw InvalidInput("the print scale factor must be positive");
  if (box.empty()) throw InvalidInput("the mesh has no triangles to print");
  // Translate before scaling in double so that far-from-origin scans keep their float precision.
  const Vec3d lo = static_cast<Vec3d>(box.lo);
  for (Vec3f& p : vertices) p = static_cast<Vec3f>((static_cast<Vec3d>(p) - lo) * factor);
}

double fit_to_height(Mesh& mesh, double height_mm) {
  const Box3f box = referenced_bounds(mesh);
  const double factor = scale_for_height(box, height_mm);
  const Vec3d lo = static_cast<Vec3d>(box.lo);
  for (Vec3f& p : mesh.vertices) p = static_cast<Vec3f>(lo + (static_cast<Vec3d>(p) - lo) * factor);
  return factor;
}

Mesh scaled_to_print(const Mesh& mesh, double factor) {
  Mesh out;
  out.faces = mesh.faces;
  out.vertices = mesh.vertices;
  scale_to_print(out.vertices, referenced_bounds(mesh), factor);
  return out;
}

void drop_unreferenced(Mesh& mesh) {
  constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> index(mesh.vertices.size(), kUnused);
  for (const Tri& t : mesh.faces)
    for (std::uint32_t v : t) index[v] = 0;
  std::uint32_t next = 0;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    if (index[v] != kUnused) {
      index[v] = next;
      mesh.vertices[next++] = mesh.vertices[v];
    }
  mesh.vertices.resize(next);
  mesh.vertices.shrink_to_fit();
  for (Tri& t : mesh.faces)
    for (std::uint32_t& v : t) v = index[v];
}

}  // namespace skinbank::print
