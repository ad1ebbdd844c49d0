#pragma once
// Out-of-core simplification by vertex clustering with per-cell quadrics, in one streaming pass over
// the vertices and one over the triangles:
//   P. Lindstrom, "Out-of-Core Simplification of Large Polygonal Models", SIGGRAPH 2000 (OoCS).
// It makes the refinement proxy: the mesh over which the Embree scene is built instead of the full
// scan (up to 10M+ triangles).
//
// What differs from OoCS and why. OoCS reads a triangle soup, so every triangle brings its three
// positions and its plane quadric (sec. 3.1) is added to the cells of its corners. A scan is an
// indexed mesh whose triangles come after all vertices, and the positions must not be held. The
// obvious substitute, triangle planes through the cell means, is useless: every plane added to a cell
// passes through that cell's own mean, so the quadric's minimum is always the mean. The quadric needs
// the real geometry inside the cell, so each vertex keeps one 64-bit word:
//   - during the vertex pass: its position quantized on a global grid of 2^21 steps per axis (the
//     step is ~5e-7 of the largest extent, a few float ulps), which lets the cell size be chosen
//     after all vertices are seen, by counting occupied cells exactly (see "Grid" below);
//   - from the first triangle on: its dense cell index (32 bits) and its offset inside the cell
//     quantized to 1/1024 of the cell per axis (30 bits). Triangle corners are rebuilt from that word,
//     accurate to 1/2048 of a cell, which is what the plane quadrics need (error ~1e-3 of a cell).
// The words (8 bytes per scan vertex) are not held in memory either: they live in an unlinked
// temporary file (spilled_words.h), written and rewritten in sequential passes and read at random,
// while the triangles are fed, through a bounded block cache. So memory is O(cells + output
// triangles) plus about 3 MiB, whatever the scan's size. The cell means are accumulated from the
// 21-bit positions.
//
// The triangles are processed in fixed blocks of 16,384 (counted from the first triangle, whatever
// the caller's chunks): each block's plane quadrics are computed and summed per cell in parallel, and
// the block sums are added to the cells in block order, so the result is deterministic.
//
// Grid (OoCS sec. 3 uses a uniform grid of given resolution): cubic cells whose size is chosen so that
// the output has about `target_triangles` triangles. A clustered surface has about two triangles per
// occupied cell (Euler), and the occupied cell count of a surface scales as 1/size^2; starting from a
// guess made from the bounds, the exact count of occupied cells is measured and the size corrected a
// few times (each measurement is one pass over the per-vertex words, with a bounded set).
//
// Vertex placement (OoCS sec. 3.2): the point minimizing the cell's quadric, solved with a truncated
// eigen-decomposition around the cell mean (directions whose eigenvalue is below 1e-3 of the largest
// keep the mean's coordinate, so flat and cylindrical cells stay stable); if that point leaves the
// cell, the cell mean is used (the mean always lies in the cell).
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "compute/spilled_words.h"
#include "core/types.h"

namespace skinbank {

struct ClusteringOptions {
  //! About how many triangles the output has (docs/design-notes.md gives how close). An input with at
  //! most this many triangles is returned unchanged.
  std::uint64_t target_triangles = 1'000'000;
};

//! Streaming vertex clustering. Feed all vertices in file order (add_vertices, any chunk sizes), then
//! all triangles (add_triangles, any chunk sizes), then extract(). The result depends only on the
//! data and its order, not on the chunk sizes.
//!
//! When triangle_count <= target_triangles the scan is small: vertices and triangles are stored as
//! given and extract() returns them exactly (memory of one in-memory mesh, bounded by the target).
class VertexClustering {
 public:
  //! \param bounds a box containing every vertex (one cheap pass over the vertices gives it).
  //! \param vertex_count exact number of vertices that will be fed (PLY/OBJ/STL headers give it).
  //! \param triangle_count exact number of triangles that will be fed.
  //! \throw InvalidInput if options.target_triangles == 0, or vertex_count > 0 and bounds is empty
  //!        or not finite, or vertex_count >= 2^32.
  VertexClustering(const Box3f& bounds, std::uint64_t vertex_count, std::uint64_t triangle_count,
                   const ClusteringOptions& options = {});

  ~VertexClustering();
  VertexClustering(const VertexClustering&) = delete;
  VertexClustering& operator=(const VertexClustering&) = delete;

  //! The next vertices in order.
  //! \throw InvalidInput if called after add_triangles, if more than vertex_count vertices are fed,
  //!        or a vertex is not finite or lies outside bounds (beyond a 1e-5 relative tolerance).
  void add_vertices(std::span<const Vec3f> chunk);

  //! The next triangles (indices into the vertices fed). The first call ends the vertex phase.
  //! \throw InvalidInput if fewer than vertex_count vertices were fed, an index is >= vertex_count,
  //!        or more than triangle_count triangles are fed.
  void add_triangles(std::span<const Tri> chunk);

  //! Ends the input (processes the triangles still buffered) and returns the proxy: one vertex per occupied
  //! cell that a kept triangle uses, in order of the cell's first vertex in the vertex stream; the triangles
  //! whose three corners lie in three different cells, each set of three cells once, oriented as its first
  //! triangle. In the small-scan case, the input exactly. Before any add_triangles (clustering case) the
  //! result is empty. Called once; no input may follow (both InvalidInput).
  Mesh extract();

  //! Edge length of the cubic cells (0 in the small-scan case or before the first add_triangles).
  float cell_size() const { return static_cast<float>(cell_size_); }
  bool passthrough() const { return passthrough_; }

 private:
  void end_vertex_phase();
  std::uint64_t count_cells(std::uint32_t multiplier, std::uint64_t cap);
  void process_pending();  // the buffered triangles, in blocks
  void add_cell_triangle(const Tri& cells);

  struct Cell {
    std::uint64_t key = 0;  // 21-bit cell coordinates x | y << 21 | z << 42
    std::uint32_t count = 0;
    double sum[3] = {0, 0, 0};  // in cell units, relative to the grid origin
    double quadric[9] = {};     // a00 a01 a02 a11 a12 a22 b0 b1 b2 of x^T A x + 2 b.x + c (c is not needed)
  };

  Box3f bounds_;
  std::uint64_t vertex_count_ = 0;
  std::uint64_t triangle_count_ = 0;
  ClusteringOptions options_;
  bool passthrough_ = false;
  bool vertex_phase_ = true;
  bool extracted_ = false;  // extract() gave the result away (and released the face pass's buffers)
  std::uint64_t triangles_fed_ = 0;

  // Small-scan case.
  Mesh mesh_;

  // Clustering case.
  double step_ = 1;                      // fine quantization step (scene units)
  std::uint32_t multiplier_ = 1;         // cell size in fine steps
  double cell_size_ = 0;                 // step_ * multiplier_
  std::unique_ptr<SpilledWords> words_;  // one per vertex, see the file comment
  std::vector<Tri> pending_;             // fed triangles not yet processed (less than a batch)
  struct FaceScratch;
  std::unique_ptr<FaceScratch> scratch_;  // the face pass's buffers
  std::vector<Cell> cells_;
  std::vector<Tri> triangles_;                 // cell triples in first-appearance order
  std::vector<std::uint32_t> triangle_table_;  // open addressing over triangles_, kEmpty = free
};

//! In-memory convenience: clusters a whole mesh (bounds taken from its vertices).
//! \throw InvalidInput as VertexClustering (e.g. a face index out of range, target 0).
Mesh simplify_by_clustering(const Mesh& mesh, const ClusteringOptions& options = {});

}  // namespace skinbank
