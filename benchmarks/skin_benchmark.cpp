// Microbenchmarks of the two per-vertex kernels of the 3D skin (method.md steps 5 and 6): mapping a
// point onto the domain (PointMapper::map: BVH candidates, tuple, Newton, heuristics) and evaluating
// one 64K chunk of tuples (Reconstitutor::evaluate). The domain is the real template's: the template
// Loop-subdivided to base level (1 step) and then to domain level (2 steps), 57,472 triangles, the
// sizes `skinbank add` uses. Single-threaded: the CLI runs these kernels per chunk on each core.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <vector>

#include "compute/domain.h"
#include "compute/point_to_surface.h"
#include "compute/reconstitution.h"
#include "stream/mesh_reader.h"

namespace skinbank {
namespace {

std::filesystem::path data_dir() {
  if (const char* env = std::getenv("SKINBANK_DATA"); env && *env) return env;
  return SKINBANK_DEFAULT_DATA;
}

constexpr std::size_t kChunk = 1 << 16;  // the CLI's default chunk

//! The template's domain, a mapper over it and one chunk of points near it with their tuples. Points:
//! a uniform random domain triangle, uniform barycentrics, an offset along the interpolated normal of
//! up to 0.2% of the domain diagonal (scan detail lies that close to a fitted base). Built once.
struct Fixture {
  std::unique_ptr<PointMapper> mapper;
  std::vector<Vec3f> points;
  std::vector<SkinTuple> tuples;
  std::size_t mapped = 0;

  static const Fixture& get() {
    static const Fixture f;
    return f;
  }

 private:
  Fixture() {
    const Mesh tmpl = stream::read_mesh(data_dir() / "canonical_face_model.obj");
    const SubdivisionHierarchy hierarchy(tmpl, 1, 2);
    mapper = std::make_unique<PointMapper>(hierarchy.domain(hierarchy.to_base(tmpl.vertices)));
    const NormalMesh& d = mapper->domain();
    std::mt19937 rng(20240917);
    std::uniform_int_distribution<std::size_t> pick(0, d.faces.size() - 1);
    std::uniform_real_distribution<double> unit(0, 1);
    const double max_offset = 0.002 * mapper->diagonal();
    points.resize(kChunk);
    for (Vec3f& p : points) {
      const std::uint32_t t = std::uint32_t(pick(rng));
      double u = unit(rng), v = unit(rng);
      if (u + v > 1) u = 1 - u, v = 1 - v;
      p = Vec3f(evaluate_tuple(d, t, u, v, (2 * unit(rng) - 1) * max_offset));
    }
    tuples.resize(kChunk);
    std::vector<std::uint32_t> scratch;
    for (std::size_t i = 0; i < kChunk; ++i) {
      SkinTupleD t;
      if (mapper->map(points[i], t, scratch)) {
        tuples[i] = {t.triangle, float(t.u), float(t.v), float(t.d)};
        ++mapped;
      }
    }
  }
};

// One map() per point of the chunk, cycling; items/s is points mapped (or rejected) per second.
void BM_PointMapperMap(benchmark::State& state) {
  const Fixture& f = Fixture::get();
  std::vector<std::uint32_t> scratch;
  std::size_t i = 0, hits = 0;
  for (auto _ : state) {
    SkinTupleD t;
    hits += f.mapper->map(f.points[i], t, scratch);
    i = (i + 1) % kChunk;
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()));
  state.counters["domain_triangles"] = double(f.mapper->domain().faces.size());
  state.counters["mapped_fraction"] = double(hits) / double(std::max<std::int64_t>(1, state.iterations()));
}
BENCHMARK(BM_PointMapperMap);

// Reconstitutor::evaluate on one 64K chunk of the tuples mapped above (unmapped ones are skipped by
// evaluate, as in the CLI).
void BM_ReconstitutorEvaluateChunk(benchmark::State& state) {
  const Fixture& f = Fixture::get();
  const Reconstitutor rec(f.mapper->domain(), 1.0, SimilarityTransform{});
  std::vector<Vec3f> out(kChunk);
  for (auto _ : state) {
    rec.evaluate(f.tuples, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(std::int64_t(state.iterations() * kChunk));
  state.counters["mapped_in_chunk"] = double(f.mapped);
}
BENCHMARK(BM_ReconstitutorEvaluateChunk)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace skinbank
