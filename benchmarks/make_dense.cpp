// make_dense: a dense benchmark scan from a real one.
//
//   make_dense SCAN.ply -o OUT.ply --levels N [--amplitude A] [--feature F] [--seed S] [--threads T]
//
// N midpoint subdivision steps (each triangle -> 4^N) plus SYNTHETIC pore-scale relief: band-limited
// gradient noise of amplitude A and feature size F (both relative to the input's mean edge length)
// along the interpolated normals. The low frequencies are the real scan's; the fine relief is not
// measured skin (see benchmarks/dense_scan.h and docs/benchmark-data.md). The output is streamed:
// only the input and its edge map are held in memory, and the bytes are the same for every run and
// thread count.
#include <tbb/global_control.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "benchmarks/dense_scan.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace skinbank;
  CLI::App app{"make_dense: subdivide a real scan and add synthetic pore-scale relief (benchmark input)"};
  std::filesystem::path input, output;
  std::string scheme = "midpoint";
  int threads = 0;
  bench::DenseOptions options;
  app.add_option("scan", input, "input mesh (.ply, .obj, .stl)")->required()->check(CLI::ExistingFile);
  app.add_option("-o,--output", output, "output mesh (.ply recommended: binary PLY)")->required();
  app.add_option("--levels", options.levels, "subdivision steps N, each triangle becomes 4^N")
      ->required()
      ->check(CLI::Range(0, 12));
  app.add_option("--scheme", scheme,
                 "subdivision scheme (only midpoint: positions linear per input triangle)")
      ->check(CLI::IsMember({"midpoint"}))
      ->capture_default_str();
  app.add_option("--amplitude", options.amplitude, "largest relief height / mean input edge length")
      ->capture_default_str();
  app.add_option("--feature", options.feature, "relief feature size / mean input edge length")
      ->capture_default_str();
  app.add_option("--seed", options.seed, "noise seed")->capture_default_str();
  app.add_option("--threads", threads, "worker threads (0 = all cores); the output does not depend on it")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);

  try {
    std::optional<tbb::global_control> limit;
    if (threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, threads);
    const auto start = std::chrono::steady_clock::now();
    Mesh mesh = stream::read_mesh(input);
    const std::size_t in_vertices = mesh.vertices.size(), in_faces = mesh.faces.size();
    const double read_s = seconds_since(start);

    const bench::DenseScanGenerator generator(std::move(mesh), options);
    const auto writer =
        stream::MeshWriter::open(output, generator.vertex_count(), generator.triangle_count());
    generator.generate_vertices([&](std::span<const Vec3f> chunk) { writer->write_vertices(chunk); });
    generator.generate_triangles([&](std::span<const Tri> chunk) { writer->write_triangles(chunk); });
    writer->finish();
    const double total_s = seconds_since(start);

    std::printf("make_dense: read %s: %zu vertices, %zu triangles, %llu edges, mean edge %.6g (%.2f s)\n",
                input.c_str(), in_vertices, in_faces,
                static_cast<unsigned long long>(generator.input_edge_count()), generator.mean_edge_length(),
                read_s);
    std::printf(
        "make_dense: midpoint x%d (%u segments per edge), relief amplitude %.4g (%.4g abs), feature %.4g "
        "(%.4g abs), seed %llu\n",
        options.levels, generator.segments(), options.amplitude,
        options.amplitude * generator.mean_edge_length(), options.feature,
        options.feature * generator.mean_edge_length(), static_cast<unsigned long long>(options.seed));
    std::printf("make_dense: wrote %s: %llu vertices, %llu triangles, %llu bytes in %.2f s\n", output.c_str(),
                static_cast<unsigned long long>(generator.vertex_count()),
                static_cast<unsigned long long>(generator.triangle_count()),
                static_cast<unsigned long long>(std::filesystem::file_size(output)), total_s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_dense: %s\n", e.what());
    return 1;
  }
  return 0;
}
