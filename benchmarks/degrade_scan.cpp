// degrade_scan: a low-quality benchmark scan from a clean one (decimation, holes, scan-line ripples,
// outliers; see benchmarks/scan_degradation.h). Lengths are fractions of the input's bounding-box
// diagonal.
//
//   degrade_scan CLEAN.ply -o LOW.ply [--triangles 20000] [--holes K] [--hole-radius R...]
//                [--ripple-amplitude A] [--ripple-period P] [--outliers M] [--outlier-distance D] [--seed S]
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>

#include "benchmarks/scan_degradation.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"

int main(int argc, char** argv) {
  using namespace skinbank;
  CLI::App app{"degrade_scan: decimate a clean scan and add holes, scan-line ripples and outliers"};
  std::filesystem::path input, output;
  bench::DegradeOptions o;
  app.add_option("clean", input, "input mesh (.ply, .obj, .stl)")->required()->check(CLI::ExistingFile);
  app.add_option("-o,--output", output, "output mesh")->required();
  app.add_option("--triangles", o.target_triangles, "decimation target (0 = keep all)")
      ->capture_default_str();
  app.add_option("--holes", o.holes, "holes to cut")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--hole-radius", o.hole_radii, "hole radii / face size, cycled over the holes")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  std::vector<double> region;
  app.add_option(
         "--hole-region", region,
         "where hole centres may lie: lo x,y,z,hi x,y,z as fractions of the bounding box (default anywhere)")
      ->delimiter(',')
      ->expected(6);
  app.add_option("--ripple-amplitude", o.ripple_amplitude, "scan-line ripple amplitude along z / face size")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--ripple-period", o.ripple_period, "ripple period along y / face size")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--outliers", o.outliers, "vertices moved far along their normal")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--outlier-distance", o.outlier_distance, "outlier displacement / face size")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", o.seed, "random seed")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  if (region.size() == 6) std::copy(region.begin(), region.end(), o.hole_region.begin());
  try {
    const Mesh clean = stream::read_mesh(input);
    const bench::DegradedScan result = bench::degrade_scan(clean, o);
    const bench::DegradeReport& r = result.report;
    stream::write_mesh(output, result.mesh);

    std::printf("degrade_scan: read %s: %zu vertices, %zu triangles, %zu boundary loops, face size %.4g\n",
                input.c_str(), clean.vertices.size(), clean.faces.size(), bench::count_boundary_loops(clean),
                r.face_size);
    std::printf("degrade_scan: decimated to %zu triangles (target %zu, meshopt error %.3g of the extent)\n",
                r.decimated_triangles, o.target_triangles, r.simplify_error);
    std::printf("degrade_scan: cut %zu of %d holes\n", r.holes.size(), o.holes);
    for (const bench::HoleReport& h : r.holes)
      std::printf("  hole at (%.4g, %.4g, %.4g) radius %.4g: %zu faces, area %.4g\n", h.centre.x, h.centre.y,
                  h.centre.z, h.radius, h.faces_removed, h.area);
    std::printf("degrade_scan: removed %zu unreferenced vertices\n", r.vertices_removed);
    std::printf("degrade_scan: ripples z += %.4g sin(2 pi y / %.4g)\n", r.ripple_amplitude, r.ripple_period);
    std::printf("degrade_scan: %zu outlier vertices moved %.4g along their normal\n",
                r.outlier_vertices.size(), r.outlier_distance);
    std::printf("degrade_scan: wrote %s: %zu vertices, %zu triangles, %zu boundary loops\n", output.c_str(),
                result.mesh.vertices.size(), result.mesh.faces.size(),
                bench::count_boundary_loops(result.mesh));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "degrade_scan: %s\n", e.what());
    return 1;
  }
  return 0;
}
