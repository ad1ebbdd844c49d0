// libFuzzer harness of the chunked mesh readers (stream/mesh_reader.h); one executable per format,
// chosen by SKINBANK_FUZZ_EXTENSION (".ply", ".obj", ".stl"). A FormatError (or InvalidInput) is the
// expected answer to bad bytes; anything else escaping, a crash, a sanitizer report, a leak or an
// allocation above libFuzzer's -malloc_limit_mb is a finding.
//
// Limits: whatever the header says, a reader that opened the file must declare no
// more vertices or face records than the file has bytes; read_mesh() allocates from those counts.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "stream/mesh_reader.h"
#include "tests/fuzz/fuzz_input.h"

using namespace skinbank;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch_file(SKINBANK_FUZZ_EXTENSION);
  fuzz::write_input(path, data, size);
  try {
    auto reader = stream::MeshReader::open(path);
    const stream::MeshInfo& info = reader->info();
    if (info.vertex_count > size || info.face_records > size) {
      std::fprintf(stderr, "header accepted with %llu vertices, %llu face records for a %zu-byte file\n",
                   static_cast<unsigned long long>(info.vertex_count),
                   static_cast<unsigned long long>(info.face_records), size);
      std::abort();
    }
    // Two passes of each kind, in small chunks, as add does (vertices twice: proxy, then capture).
    std::vector<Vec3f> vertices(7);
    std::vector<Tri> triangles;
    for (int pass = 0; pass < 2; ++pass) {
      std::uint64_t seen = 0;
      while (std::size_t n = reader->read_vertices(vertices)) seen += n;
      if (seen > info.vertex_count) std::abort();
      reader->rewind_vertices();
      while (true) {
        triangles.clear();
        if (reader->read_triangles(triangles, 5) == 0) break;
        for (const Tri& t : triangles)
          for (std::uint32_t v : t)
            if (v >= info.vertex_count) std::abort();  // readers promise indices < vertex_count
      }
      reader->rewind_triangles();
    }
    stream::read_mesh(path);  // the whole-file convenience, allocating from the header's counts
  } catch (const Error&) {
  }
  return 0;
}
