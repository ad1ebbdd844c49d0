#include "stream/scan_extent.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace skinbank::stream {
namespace {

bool inside(const Box3f& b, const Vec3f& p) {
  return p.x >= b.lo.x && p.x <= b.hi.x && p.y >= b.lo.y && p.y <= b.hi.y && p.z >= b.lo.z && p.z <= b.hi.z;
}

std::string text(const Vec3f& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", double(p.x), double(p.y), double(p.z));
  return buf;
}

}  // namespace

ScanExtent::ScanExtent(std::uint64_t vertex_count, const ExtentOptions& options) : options_(options) {
  const std::uint64_t samples = std::max<std::uint64_t>(1, options_.max_samples);
  stride_ = std::max<std::uint64_t>(1, (vertex_count + samples - 1) / samples);
  sample_.reserve(std::size_t(std::min<std::uint64_t>(vertex_count, samples)));
}

void ScanExtent::add(std::span<const Vec3f> vertices) {
  for (const Vec3f& p : vertices) {
    if (seen_ % stride_ == 0 && sample_.size() < options_.max_samples) sample_.push_back(p);
    ++seen_;
  }
}

Box3f ScanExtent::central_box() const {
  Box3f box;
  if (sample_.size() < 10) return box;
  std::vector<float> axis(sample_.size());
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < sample_.size(); ++i)
      axis[i] = a == 0 ? sample_[i].x : a == 1 ? sample_[i].y : sample_[i].z;
    const std::size_t k10 = axis.size() / 10, k90 = axis.size() - 1 - axis.size() / 10;
    std::nth_element(axis.begin(), axis.begin() + std::ptrdiff_t(k10), axis.end());
    const float q10 = axis[k10];
    std::nth_element(axis.begin(), axis.begin() + std::ptrdiff_t(k90), axis.end());
    const float q90 = axis[k90];
    (a == 0 ? box.lo.x : a == 1 ? box.lo.y : box.lo.z) = q10;
    (a == 0 ? box.hi.x : a == 1 ? box.hi.y : box.hi.z) = q90;
  }
  return box;
}

Box3f ScanExtent::plausible_box() const {
  const Box3f central = central_box();
  const double diagonal = central.diagonal();
  if (!(diagonal > 0) || !std::isfinite(diagonal)) return Box3f{};
  const float margin = float(options_.max_distance * diagonal);
  return Box3f{central.lo - Vec3f{margin, margin, margin}, central.hi + Vec3f{margin, margin, margin}};
}

void ScanExtent::check(const Box3f& bounds, MeshReader& reader) const {
  const Box3f plausible = plausible_box();
  if (plausible.empty() || bounds.empty() || (inside(plausible, bounds.lo) && inside(plausible, bounds.hi)))
    return;
  const Box3f central = central_box();
  reader.rewind_vertices();
  std::vector<Vec3f> chunk(1 << 16);
  std::uint64_t index = 0;
  while (const std::size_t n = reader.read_vertices(chunk)) {
    for (std::size_t i = 0; i < n; ++i, ++index)
      if (!inside(plausible, chunk[i]))
        throw FormatError(reader.info().path.string(),
                          "vertex " + std::to_string(index) + " at " + text(chunk[i]) +
                              " lies far outside the rest of the scan (whose central part spans " +
                              text(central.lo) + " to " + text(central.hi) + ")");
  }
}

void check_landmark_near(const std::string& file, const std::string& name, const Vec3f& position,
                         const Box3f& mesh_bounds, double max_distance) {
  if (mesh_bounds.empty()) return;
  const float margin = float(max_distance * std::max(mesh_bounds.diagonal(), 0.f));
  const Box3f near{mesh_bounds.lo - Vec3f{margin, margin, margin},
                   mesh_bounds.hi + Vec3f{margin, margin, margin}};
  if (inside(near, position)) return;
  char fraction[32];
  std::snprintf(fraction, sizeof fraction, "%g", max_distance);
  throw FormatError(file, "landmark '" + name + "' at " + text(position) +
                              " is far from the mesh (more than " + fraction +
                              " of its bounding-box diagonal outside its bounding box " +
                              text(mesh_bounds.lo) + " to " + text(mesh_bounds.hi) + ")");
}

}  // namespace skinbank::stream
