// Throughput of the bank at scan scale: 10M skin tuples and 20M faces appended in 64K-row pieces,
// then read back and compared. Label "large" (opt-in): about 10 s and 1 GB of memory on 2 cores.
// The measured rows/s are printed and recorded as test properties.
#include <gtest/gtest.h>

#include <time.h>

#include <chrono>
#include <cstring>
#include <iostream>

#include "store/bank.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

//! CPU seconds of this process: on a shared 2-core machine wall time mostly measures the neighbours.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + double(ts.tv_nsec) * 1e-9;
}

//! Scan-like data: neighbouring vertices map to nearby domain triangles with smooth offsets, faces
//! index nearby vertices (what a real scan's skin and connectivity look like to the compressor).
SyntheticSubject scan_like(std::uint64_t vertices, std::uint64_t triangles) {
  SyntheticSubject s = make_subject("scan", 0, 0, 1);
  s.tuples.resize(vertices);
  std::uint64_t state = 88172645463325252ull;
  const auto next = [&] {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return state;
  };
  std::uint64_t mapped = 0;
  for (std::uint64_t i = 0; i < vertices; ++i) {
    SkinTuple& t = s.tuples[i];
    const std::uint64_t r = next();
    if (r % 50 == 0) {
      t = SkinTuple{};
      s.unmapped_positions.push_back({float(i) * 1e-6f, float(r % 1000) * 1e-3f, 0.5f});
    } else {
      t.triangle = std::uint32_t((i / 40) % 1920);
      t.u = float((r >> 8) & 0xffff) / 65536.f;
      t.v = (1.f - t.u) * float((r >> 24) & 0xffff) / 65536.f;
      t.d = (float((r >> 40) & 0xfff) - 2048.f) * 1e-7f;
      ++mapped;
    }
  }
  s.faces.resize(triangles);
  for (std::uint64_t i = 0; i < triangles; ++i) {
    const std::uint32_t v = std::uint32_t((i / 2) % (vertices - 1002));
    s.faces[i] = {v, v + 1, v + 1001};
  }
  s.header.info.vertex_count = vertices;
  s.header.info.triangle_count = triangles;
  s.header.info.mapped_count = mapped;
  s.header.info.covered_count = mapped;
  return s;
}

TEST(BankPerf, TenMillionTuplesAndTwentyMillionFaces) {
  constexpr std::uint64_t kVertices = 10'000'000, kTriangles = 20'000'000;
  constexpr std::size_t kPiece = 65536;
  TempDir dir;
  const SyntheticSubject s = scan_like(kVertices, kTriangles);
  Bank bank = Bank::create(dir / "bank.h5", small_template());

  auto t0 = std::chrono::steady_clock::now();
  double c0 = cpu_seconds();
  SubjectWriter writer = bank.begin_subject(s.header, false);
  std::size_t cursor = 0;
  for (std::size_t first = 0; first < s.tuples.size(); first += kPiece) {
    const std::size_t n = std::min(kPiece, s.tuples.size() - first);
    writer.append_skin(std::span(s.tuples).subspan(first, n), unmapped_of(s, first, n, cursor));
  }
  const double skin_s = seconds_since(t0), skin_cpu = cpu_seconds() - c0;
  t0 = std::chrono::steady_clock::now();
  c0 = cpu_seconds();
  for (std::size_t first = 0; first < s.faces.size(); first += kPiece)
    writer.append_faces(std::span(s.faces).subspan(first, std::min(kPiece, s.faces.size() - first)));
  const double faces_s = seconds_since(t0), faces_cpu = cpu_seconds() - c0;
  t0 = std::chrono::steady_clock::now();
  writer.commit(s.info());
  const double commit_s = seconds_since(t0);
  const double file_mb = double(std::filesystem::file_size(dir / "bank.h5")) / 1e6;

  t0 = std::chrono::steady_clock::now();
  SubjectReader reader = bank.open_subject("scan");
  std::vector<SkinTuple> tuples(kPiece);
  bool skin_identical = true;
  for (std::size_t first = 0; first < s.tuples.size(); first += kPiece) {
    const std::size_t n = std::min(kPiece, s.tuples.size() - first);
    reader.read_skin(first, std::span(tuples).first(n));
    skin_identical &= std::memcmp(tuples.data(), s.tuples.data() + first, n * sizeof(SkinTuple)) == 0;
  }
  const double read_skin_s = seconds_since(t0);
  t0 = std::chrono::steady_clock::now();
  std::vector<Tri> faces(kPiece);
  bool faces_identical = true;
  for (std::size_t first = 0; first < s.faces.size(); first += kPiece) {
    const std::size_t n = std::min(kPiece, s.faces.size() - first);
    reader.read_faces(first, std::span(faces).first(n));
    faces_identical &= std::memcmp(faces.data(), s.faces.data() + first, n * sizeof(Tri)) == 0;
  }
  const double read_faces_s = seconds_since(t0);
  EXPECT_TRUE(skin_identical);
  EXPECT_TRUE(faces_identical);

  std::cout << "append_skin  " << kVertices / skin_s / 1e6 << " M tuples/s (" << skin_s << " s wall, "
            << skin_cpu << " s cpu)\n"
            << "append_faces " << kTriangles / faces_s / 1e6 << " M faces/s (" << faces_s << " s wall, "
            << faces_cpu << " s cpu)\n"
            << "commit       " << commit_s << " s (flush + fsync + link move)\n"
            << "read_skin    " << kVertices / read_skin_s / 1e6 << " M tuples/s\n"
            << "read_faces   " << kTriangles / read_faces_s / 1e6 << " M faces/s\n"
            << "file         " << file_mb << " MB (raw " << (kVertices * 17 + kTriangles * 12) / 1e6
            << " MB)\n";
  RecordProperty("append_skin_tuples_per_s", std::to_string(kVertices / skin_s));
  RecordProperty("append_faces_per_s", std::to_string(kTriangles / faces_s));
}

}  // namespace
}  // namespace skinbank::store
