// fit_robustness: how much of a low-quality scan's defects reach the base model.
// For each clean face: its landmarks (automatic, on the clean face) are kept fixed, the base is fitted
// to the clean face and to copies degraded by degrade_scan with one defect at a time, and the bases are
// compared vertex by vertex along the clean base's normals, so the difference is what the refinement let
// through (the RBF part is the same in both):
//   ripples  ripples only (no decimation, holes or outliers): the ripple energy in the base, against the
//            ripples' amplitude;
//   spikes   outliers only: the largest base move, against the spike height;
//   full     the default degradation (decimation, holes on the face, ripples, spikes): the base's
//            distance to the clean face.
// and the clean base's own distance to the clean face (what `add` reports as fit_rms / fit_max).
//
//   fit_robustness --faces f36.ply,m26.ply,m66.ply [--footprint 0,1] [--data DIR]
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "benchmarks/distance_stats.h"
#include "benchmarks/scan_degradation.h"
#include "compute/auto_landmarks.h"
#include "compute/base_fitting.h"
#include "compute/domain.h"
#include "compute/embree_scene.h"
#include "compute/vertex_normals.h"
#include "stream/landmarks.h"
#include "stream/mesh_reader.h"

namespace {

using namespace skinbank;

using Stats = bench::DistanceStats;

//! |(b - a) . n_a| per vertex: the difference of two bases along the first one's normals, over every
//! vertex (one kept at its RBF position in one fit only counts with its whole refinement move);
//! `flips` counts those vertices.
Stats normal_difference(const BaseFit& a, const BaseFit& b, std::span<const Tri> faces, std::size_t& flips) {
  const std::vector<Vec3f> n = area_weighted_normals(a.base, faces);
  std::vector<double> d(a.base.size());
  flips = 0;
  for (std::size_t i = 0; i < a.base.size(); ++i) {
    d[i] = std::abs(dot(Vec3d(b.base[i]) - Vec3d(a.base[i]), Vec3d(n[i])));
    flips += a.on_scan[i] != b.on_scan[i];
  }
  return bench::distance_stats(std::move(d));
}

//! Distances to the surface of the points (all, or only those flagged).
Stats distances(std::span<const Vec3f> points, const TriangleScene& surface,
                const std::vector<char>* only = nullptr) {
  std::vector<double> d;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!only || (*only)[i]) d.push_back(surface.closest_point(points[i], INFINITY).distance);
  return bench::distance_stats(std::move(d));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fit_robustness: what a degraded scan's ripples, spikes and holes leave in the base model"};
  std::vector<std::filesystem::path> faces;
  std::vector<double> footprints = {0, 1};
  std::filesystem::path data = SKINBANK_DEFAULT_DATA;
  if (const char* env = std::getenv("SKINBANK_DATA"); env && *env) data = env;
  app.add_option("--faces", faces, "clean faces")->required()->delimiter(',')->check(CLI::ExistingFile);
  app.add_option("--footprint", footprints, "FitOptions::footprint values to compare")->delimiter(',');
  app.add_option("--data", data, "folder of canonical_face_model.obj and canonical_face_landmarks.csv");
  CLI11_PARSE(app, argc, argv);
  try {
    Mesh tmpl = stream::read_mesh(data / "canonical_face_model.obj");
    std::vector<std::uint32_t> features;
    for (const stream::NamedVertex& v :
         stream::read_template_landmarks(data / "canonical_face_landmarks.csv"))
      features.push_back(v.vertex);
    const SubdivisionHierarchy hierarchy(tmpl, 1, 0);
    for (const std::filesystem::path& path : faces) {
      const Mesh clean = stream::read_mesh(path);
      const TriangleScene clean_scene(clean.vertices, clean.faces);
      FeatureMatch matches;
      matches.template_vertices = features;
      matches.scan_points = estimate_landmarks(tmpl, features, clean.vertices, clean_scene).points;

      bench::DegradeOptions ripples, spikes, full;
      ripples.target_triangles = spikes.target_triangles = 0;
      ripples.holes = spikes.holes = 0;
      ripples.outliers = 0;
      spikes.ripple_amplitude = 0;
      full.hole_region = {0.25, 0.3, 0.5, 0.75, 0.75, 1};  // as benchmarks/augment_evidence
      const bench::DegradedScan rip = bench::degrade_scan(clean, ripples);
      const bench::DegradedScan spk = bench::degrade_scan(clean, spikes);
      const bench::DegradedScan ful = bench::degrade_scan(clean, full);
      const TriangleScene rip_scene(rip.mesh.vertices, rip.mesh.faces),
          spk_scene(spk.mesh.vertices, spk.mesh.faces), ful_scene(ful.mesh.vertices, ful.mesh.faces);
      std::printf("%s: face size %.4g, ripple amplitude %.4g period %.4g, spike height %.4g\n",
                  path.filename().c_str(), rip.report.face_size, rip.report.ripple_amplitude,
                  rip.report.ripple_period, spk.report.outlier_distance);
      for (const double footprint : footprints) {
        FitOptions o;
        o.footprint = footprint;
        const BaseFit c = fit_base_model(tmpl, matches, hierarchy, clean_scene, o);
        const BaseFit r = fit_base_model(tmpl, matches, hierarchy, rip_scene, o);
        const BaseFit s = fit_base_model(tmpl, matches, hierarchy, spk_scene, o);
        const BaseFit f = fit_base_model(tmpl, matches, hierarchy, ful_scene, o);
        const Stats own_all = distances(c.base, clean_scene);
        const Stats own = distances(c.base, clean_scene, &c.on_scan);
        std::size_t nr = 0, ns = 0;
        const Stats dr = normal_difference(c, r, hierarchy.base_faces(), nr);
        const Stats ds = normal_difference(c, s, hierarchy.base_faces(), ns);
        const Stats df = distances(f.base, clean_scene);
        std::printf("  footprint %.3g:\n", footprint);
        std::printf(
            "    clean fit to the clean face: all %zu vertices RMS %.4g p95 %.4g max %.4g; the %zu projected "
            "RMS %.4g p95 %.4g max %.4g\n",
            c.base.size(), own_all.rms, own_all.p95, own_all.max, c.projected, own.rms, own.p95, own.max);
        std::printf(
            "    ripples in the base (all vertices; %zu kept in one fit only): RMS %.4g p95 %.4g p99 %.4g "
            "max %.4g; "
            "p95 %.2f of the amplitude\n",
            nr, dr.rms, dr.p95, dr.p99, dr.max, dr.p95 / rip.report.ripple_amplitude);
        std::printf(
            "    spikes in the base (all vertices; %zu kept in one fit only): largest move %.4g = %.4f of "
            "the "
            "height, p99 %.4g\n",
            ns, ds.max, ds.max / spk.report.outlier_distance, ds.p99);
        std::printf(
            "    full degradation: %zu of %zu projected; base to the clean face RMS %.4g p95 %.4g max %.4g\n",
            f.projected, f.base.size(), df.rms, df.p95, df.max);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fit_robustness: %s\n", e.what());
    return 1;
  }
  return 0;
}
