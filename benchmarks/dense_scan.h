#pragma once
// Dense benchmark scans made from a real scan: N midpoint subdivision steps plus SYNTHETIC relief.
//
// What is real and what is not: the low frequencies (everything the input scan resolves) are the real
// scan's; the subdivision is linear on each input triangle, so it adds no shape of its own. The fine
// detail is synthetic: band-limited gradient noise (benchmarks/relief_noise.h) with features of about
// `feature` mean input edge lengths, displaced along interpolated area-weighted vertex normals. It
// looks like pore-scale relief to a fitting or skin-extraction pipeline (a height field of the right
// scale on top of the surface), but it is not measured skin. See docs/benchmark-data.md.
//
// The output is never held in memory. Its numbering is fixed and depends only on the input:
// - vertices: the V input vertices (same order), then for every input edge, in increasing order of
//   (min vertex, max vertex), its n - 1 interior points from the lower-index end to the other
//   (n = 2^levels), then for every input face its (n-1)(n-2)/2 interior points;
// - triangles: for every input face f, in order, its n^2 = 4^levels children, so output triangle t
//   lies in input face t >> (2 * levels). Children keep the parent's orientation, and a pair of faces
//   sharing an input edge share that edge's points, so a manifold (oriented) input gives a manifold
//   (oriented) output.
// N midpoint steps of a triangle are exactly the regular barycentric grid with n = 2^N segments per
// edge; the grid is generated directly instead of step by step.
//
// Chunks are computed in parallel with TBB, each output slot by exactly one task from the input only,
// so the bytes do not depend on the thread count.
#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "benchmarks/relief_noise.h"
#include "core/errors.h"
#include "core/types.h"

namespace skinbank::bench {

struct DenseOptions {
  int levels = 1;           //!< midpoint subdivision steps N in [0, 12]; each triangle becomes 4^N
  double amplitude = 0.05;  //!< largest |relief| as a fraction of the mean input edge length (0 = none)
  double feature = 0.5;     //!< relief feature size (middle noise octave spacing) / mean input edge length
  std::uint64_t seed = 20240917;  //!< noise field seed; fixed default so runs are reproducible
  std::size_t chunk = 1 << 16;    //!< vertices or triangles handed to a sink per call (about)
};

using VertexSink = std::function<void(std::span<const Vec3f>)>;
using TriangleSink = std::function<void(std::span<const Tri>)>;

//! Holds the input mesh and its edge map; generates the dense mesh in chunks, as often as wanted.
class DenseScanGenerator {
 public:
  //! \throw InvalidInput if an index is >= vertices.size(), a coordinate is not finite, levels is not
  //!        in [0, 12], amplitude is negative or not finite, feature is not positive and finite,
  //!        chunk is 0, or the output would have 2^32 vertices or more.
  DenseScanGenerator(Mesh input, const DenseOptions& options);

  std::uint64_t vertex_count() const { return vertex_count_; }
  std::uint64_t triangle_count() const { return triangle_count_; }
  std::uint64_t input_edge_count() const { return edge_vertices_.size(); }
  //! Mean length of the distinct input edges (0 for a mesh without faces).
  double mean_edge_length() const { return mean_edge_length_; }
  //! Segments per input edge, n = 2^levels.
  std::uint32_t segments() const { return n_; }

  //! Calls sink with consecutive chunks of all vertex_count() vertices, in output order.
  void generate_vertices(const VertexSink& sink) const;
  //! Calls sink with consecutive chunks of all triangle_count() triangles, in output order.
  void generate_triangles(const TriangleSink& sink) const;

 private:
  Vec3d point(std::uint32_t a, std::uint32_t b, std::uint32_t c, double wa, double wb, double wc) const;
  std::uint32_t grid_index(std::uint32_t face, std::uint32_t i, std::uint32_t j) const;

  Mesh input_;
  DenseOptions options_;
  ReliefNoise noise_;
  std::uint32_t n_ = 1;
  std::vector<Vec3d> normals_;  //!< area-weighted unit vertex normals (zero for isolated vertices)
  std::vector<std::array<std::uint32_t, 2>> edge_vertices_;  //!< (min, max) per edge, sorted
  std::vector<std::array<std::uint32_t, 3>> face_edges_;     //!< edge of (c0,c1), (c1,c2), (c2,c0)
  double mean_edge_length_ = 0.0;
  double relief_scale_ = 0.0;  //!< amplitude * mean edge length (absolute displacement bound)
  std::uint64_t vertex_count_ = 0, triangle_count_ = 0;
  std::uint64_t edge_base_ = 0, face_base_ = 0;  //!< first edge point, first face interior point
};

}  // namespace skinbank::bench
