#include "pipeline/detail/two_stage.h"

#include <tbb/parallel_for.h>

namespace skinbank::pipeline {

CorrectionCenters correction_centers(const Reconstitutor& rec, const store::CorrectionRecord& c) {
  CorrectionCenters centers{std::vector<Vec3f>(c.center_position.size()),
                            std::vector<Vec3f>(c.center_position.size())};
  for (std::size_t i = 0; i < centers.from.size(); ++i)
    centers.from[i] = rec.place_unmapped(c.center_position[i]);
  rec.evaluate(c.center_tuple, centers.to);
  return centers;
}

CorrectionProblem correction_problem(const store::CorrectionRecord& c, std::span<const Vec3f> unmapped,
                                     std::span<const std::uint32_t> cluster, const CorrectionCenters& centers,
                                     std::span<const Vec3f> base_from, std::span<const Vec3f> base_to) {
  CorrectionProblem problem;
  problem.unmapped = unmapped;
  problem.cluster = cluster;
  problem.cluster_start = c.cluster_start;
  problem.cluster_centers = c.cluster_centers;
  problem.outside_centers = c.outside_centers;
  problem.center_from = centers.from;
  problem.center_to = centers.to;
  problem.base_from = base_from;
  problem.base_to = base_to;
  return problem;
}

store::TwoStageRecord capture_simplified(const Mesh& proxy, const PointMapper& base,
                                         const TwoStageOptions& options,
                                         const CorrectionCaptureOptions& correction) {
  store::TwoStageRecord t;
  t.levels = std::uint32_t(options.levels);
  t.simplified = simplified_model(proxy, SimplifyOptions{options.triangles});
  const std::size_t n = t.simplified.vertices.size();
  t.tuples.resize(n);
  std::vector<std::uint8_t> covered(n, 0);
  tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
    thread_local std::vector<std::uint32_t> scratch;
    SkinTupleD d;
    if (base.map(t.simplified.vertices[i], d, scratch))
      t.tuples[i] = {d.triangle, float(d.u), float(d.v), float(d.d)};
    else
      covered[i] = base.covered(t.simplified.vertices[i]) ? 1 : 0;
  });
  CorrectionCapture capture(n);
  for (std::size_t i = 0; i < n; ++i)
    if (!t.tuples[i].mapped()) capture.add_unmapped(std::uint32_t(i), covered[i] != 0);
  capture.add_faces(t.simplified.faces);
  SpanVertices vertices(t.simplified.vertices);
  t.correction = capture.finish(vertices, "the simplified model", base, correction, nullptr);
  return t;
}

Reconstitutor skin_reconstitutor(const std::optional<store::TwoStageRecord>& two, const Reconstitutor& base,
                                 std::span<const Vec3f> base_from, std::span<const Vec3f> base_to,
                                 double offset_scale, const SimilarityTransform& unmapped_map,
                                 const CorrectionOptions& options) {
  if (!two) return base;
  const std::size_t n = two->simplified.vertices.size();
  std::vector<Vec3f> placed(n);
  base.evaluate(two->tuples, placed);
  std::vector<std::uint32_t> unmapped;
  std::vector<Vec3f> original;
  for (std::size_t i = 0; i < n; ++i)
    if (!two->tuples[i].mapped()) {
      unmapped.push_back(std::uint32_t(i));
      original.push_back(base.place_unmapped(two->simplified.vertices[i]));
    }
  if (!unmapped.empty()) {
    const store::CorrectionRecord& c = two->correction;
    const CorrectionCenters centers = correction_centers(base, c);
    const CorrectionProblem problem =
        correction_problem(c, original, c.unmapped_cluster, centers, base_from, base_to);
    // Always follow: the simplified model must come back whole, or the scan would lose its domain there.
    const CorrectionResult r = correct_unmapped(problem, true, options);
    for (std::size_t k = 0; k < unmapped.size(); ++k) placed[unmapped[k]] = r.positions[k];
  }
  const SimplifiedDomain domain(two->simplified.faces, std::uint32_t(n), int(two->levels));
  return Reconstitutor(domain.domain(placed), offset_scale, unmapped_map);
}

}  // namespace skinbank::pipeline
