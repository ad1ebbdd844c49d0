// augment_report: the numbers of a resolution augmentation of a degraded face (paper 002),
// measured against the clean face the degraded scan was made from:
// - the augmented output's triangle count;
// - the base model's distance to the clean face (base vertices to the clean surface, RMS / 95th
//   percentile / max), i.e. how well the fit ignored the holes, scan lines and outliers;
// - holes remaining: the degrader's holes (recomputed from the clean face with the same options, so
//   the same seed gives the same holes) where the augmented output has a gap (see below), and how far
//   the filled surface is from the clean one;
// - identity: the output's base-scale shape (`skinbank fit` of the output, given as --refit) against
//   every candidate face (--faces): RMS distance of its vertices to each surface; the check passes when
//   the own clean face is the closest.
//
//   augment_report --clean f26.ply --augmented f26_igea.ply --base f26_base.ply --refit f26_igea_refit.ply
//                  --faces f18.ply,f26.ply,... [degrade_scan options]
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>

#include "benchmarks/distance_stats.h"
#include "benchmarks/scan_degradation.h"
#include "compute/embree_scene.h"
#include "stream/mesh_reader.h"

namespace {

using namespace skinbank;

using Stats = bench::DistanceStats;

Stats distances(std::span<const Vec3f> points, const TriangleScene& surface) {
  std::vector<double> d;
  d.reserve(points.size());
  for (const Vec3f& p : points) d.push_back(surface.closest_point(p, INFINITY).distance);
  return bench::distance_stats(std::move(d));
}

//! A mesh with its BVH and outline (vertices on boundary edges).
struct Outlined {
  Mesh mesh;
  TriangleScene scene;
  std::vector<char> outline;
  explicit Outlined(Mesh m)
      : mesh(std::move(m)), scene(mesh.vertices, mesh.faces), outline(mesh.vertices.size(), 0) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
    for (const Tri& t : mesh.faces)
      for (int e = 0; e < 3; ++e) ++uses[{std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3])}];
    for (const auto& [edge, n] : uses)
      if (n == 1) outline[edge.first] = outline[edge.second] = 1;
  }
  //! Is the closest surface point to p on the outline (p lies beyond the surface's edge)?
  bool beyond(const Vec3f& p) const {
    const ClosestPoint c = scene.closest_point(p, INFINITY);
    if (!c.found) return true;
    const Tri& t = mesh.faces[c.triangle];
    if (c.feature >= 4) return outline[t[c.feature - 4]] != 0;
    if (c.feature >= 1) return outline[t[c.feature - 1]] != 0 && outline[t[c.feature % 3]] != 0;
    return false;
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"augment_report: numbers of an augmented degraded face against its clean face"};
  std::filesystem::path clean_path, augmented_path, base_path, refit_path;
  std::vector<std::filesystem::path> faces;
  bench::DegradeOptions o;
  app.add_option("--clean", clean_path, "clean face the degraded scan was made from")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--augmented", augmented_path, "augmented output")->required()->check(CLI::ExistingFile);
  app.add_option("--base", base_path, "base model fitted to the degraded scan (augment --keep)")
      ->check(CLI::ExistingFile);
  app.add_option("--refit", refit_path, "base model fitted to the augmented output (skinbank fit)")
      ->check(CLI::ExistingFile);
  app.add_option("--faces", faces, "candidate faces for the identity check (include the clean one)")
      ->delimiter(',')
      ->check(CLI::ExistingFile);
  app.add_option("--triangles", o.target_triangles, "degrade_scan --triangles")->capture_default_str();
  app.add_option("--holes", o.holes, "degrade_scan --holes")->capture_default_str();
  app.add_option("--hole-radius", o.hole_radii, "degrade_scan --hole-radius")->capture_default_str();
  app.add_option("--seed", o.seed, "degrade_scan --seed")->capture_default_str();
  std::vector<double> region;
  app.add_option("--hole-region", region, "degrade_scan --hole-region")->delimiter(',')->expected(6);
  CLI11_PARSE(app, argc, argv);
  if (region.size() == 6) std::copy(region.begin(), region.end(), o.hole_region.begin());
  try {
    const Mesh clean = stream::read_mesh(clean_path);
    const bench::DegradedScan degraded = bench::degrade_scan(clean, o);
    const double size = degraded.report.face_size;
    const Mesh augmented = stream::read_mesh(augmented_path);
    std::printf("augment_report: %s: %zu vertices, %zu triangles\n", augmented_path.c_str(),
                augmented.vertices.size(), augmented.faces.size());
    const TriangleScene clean_scene(clean.vertices, clean.faces);
    if (!base_path.empty()) {
      const Stats s = distances(stream::read_mesh(base_path).vertices, clean_scene);
      std::printf(
          "augment_report: base to clean face: RMS %.4g, p95 %.4g, max %.4g (%.3g / %.3g / %.3g of the face "
          "size %.4g)\n",
          s.rms, s.p95, s.max, s.rms / size, s.p95 / size, s.max / size, size);
    }
    // Holes: clean vertices inside each hole (the degrader removed faces within the radius along
    // edges; Euclidean distance to the centre is a slightly larger disc). A hole remains when the output
    // has a gap there: more than 1% of those vertices have their closest output point on the output's
    // outline (boundary edges) instead of inside its surface. Only the part of a hole inside the
    // template's coverage can be filled: a clean vertex whose closest point on the base model is on the
    // base's outline lies beyond it (forehead top, neck) and is left out. The fill's accuracy is reported
    // as the largest distance from the hole's clean vertices to the output.
    const Outlined output(augmented);
    std::optional<Outlined> base;
    if (!base_path.empty()) base.emplace(stream::read_mesh(base_path));
    std::size_t remaining = 0, considered = 0;
    for (std::size_t h = 0; h < degraded.report.holes.size(); ++h) {
      const bench::HoleReport& hole = degraded.report.holes[h];
      std::vector<Vec3f> inside;
      std::size_t all = 0, gaps = 0;
      for (const Vec3f& p : clean.vertices)
        if (norm(p - hole.centre) < hole.radius) {
          ++all;
          if (base && base->beyond(p)) continue;
          inside.push_back(p);
          gaps += output.beyond(p);
        }
      if (inside.empty()) {
        std::printf(
            "augment_report: hole %zu (radius %.3g, %zu clean vertices): beyond the template's coverage\n", h,
            hole.radius, all);
        continue;
      }
      ++considered;
      const Stats s = distances(inside, output.scene);
      const bool open = double(gaps) > 0.01 * double(inside.size());
      remaining += open;
      std::printf(
          "augment_report: hole %zu (radius %.3g, %zu of %zu clean vertices inside the coverage): %zu at a "
          "gap "
          "-> %s; fill within max %.4g (%.3g of the face size), RMS %.4g\n",
          h, hole.radius, inside.size(), all, gaps, open ? "OPEN" : "filled", s.max, s.max / size, s.rms);
    }
    std::printf("augment_report: holes remaining %zu of the %zu inside the coverage (%zu cut)\n", remaining,
                considered, degraded.report.holes.size());
    if (!refit_path.empty() && !faces.empty()) {
      const Mesh refit = stream::read_mesh(refit_path);
      double best = INFINITY, own = INFINITY;
      std::string best_name;
      for (const std::filesystem::path& f : faces) {
        const Mesh face = stream::read_mesh(f);
        const TriangleScene scene(face.vertices, face.faces);
        const Stats s = distances(refit.vertices, scene);
        const bool is_own = std::filesystem::equivalent(f, clean_path);
        if (is_own) own = s.rms;
        if (s.rms < best) {
          best = s.rms;
          best_name = f.stem().string();
        }
        std::printf("augment_report: identity: output's base-scale shape to %s: RMS %.4g%s\n",
                    f.stem().c_str(), s.rms, is_own ? "  (own clean face)" : "");
      }
      std::printf("augment_report: identity check %s: closest face %s (RMS %.4g), own face RMS %.4g\n",
                  best == own ? "PASSED" : "FAILED", best_name.c_str(), best, own);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "augment_report: %s\n", e.what());
    return 1;
  }
  return 0;
}
