// Microbenchmark of chunked PLY parsing (stream::MeshReader) on the real igea scan: the vertex pass and
// the face pass (igea stores one long triangle strip, so the face pass includes strip decoding), each
// in the CLI's 64K chunks. Includes opening the file and parsing the header; the file is in the page
// cache after the first iteration, so this is parsing speed, not disk speed.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "stream/mesh_reader.h"

namespace skinbank {
namespace {

std::filesystem::path igea_path() {
  const char* env = std::getenv("SKINBANK_DATA");
  return std::filesystem::path(env && *env ? env : SKINBANK_DEFAULT_DATA) / "igea.ply";
}

constexpr std::size_t kChunk = 1 << 16;

void BM_MeshReaderPlyVertices(benchmark::State& state) {
  const std::filesystem::path path = igea_path();
  std::vector<Vec3f> buf(kChunk);
  std::size_t vertices = 0;
  for (auto _ : state) {
    auto reader = stream::MeshReader::open(path);
    vertices = 0;
    while (const std::size_t n = reader->read_vertices(buf)) vertices += n;
    benchmark::DoNotOptimize(buf.data());
  }
  state.SetItemsProcessed(std::int64_t(state.iterations() * vertices));
  state.SetBytesProcessed(std::int64_t(state.iterations() * vertices * 3 * sizeof(float)));
  state.counters["vertices"] = double(vertices);
}
BENCHMARK(BM_MeshReaderPlyVertices)->Unit(benchmark::kMillisecond);

void BM_MeshReaderPlyTriangles(benchmark::State& state) {
  const std::filesystem::path path = igea_path();
  std::vector<Tri> buf;
  buf.reserve(2 * kChunk);
  std::size_t triangles = 0;
  for (auto _ : state) {
    auto reader = stream::MeshReader::open(path);
    triangles = 0;
    while (true) {
      buf.clear();
      const std::size_t n = reader->read_triangles(buf, kChunk);
      if (n == 0) break;
      triangles += n;
      benchmark::DoNotOptimize(buf.data());
    }
  }
  state.SetItemsProcessed(std::int64_t(state.iterations() * triangles));
  state.counters["triangles"] = double(triangles);
}
BENCHMARK(BM_MeshReaderPlyTriangles)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace skinbank
