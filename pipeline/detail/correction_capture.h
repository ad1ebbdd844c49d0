#pragma once
// Internal to skinbank_pipeline (not installed): a step of `add`.
// The capture half of detail correction (paper 000 section 7.3, paper 002 section 2.3.1):
// while `add` streams the scan, collect the unmapped vertices, group them into clusters through the
// scan's faces, then find their mapped spatial neighbours in one more streaming pass and store those
// neighbours' original positions and tuples as the RBF centers reconstitution trains on.
//
// Memory: 3 bits per scan vertex (unmapped, inside the coverage, on the seam) and 8 bytes per hole
// vertex while the faces stream; at finish() the queries' k neighbours and the record (5 bytes per
// unmapped vertex). The outside vertices, most of a head's unmapped ones, are never listed: they are
// the unmapped vertices whose coverage bit is clear. The scan itself is never held.
#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "compute/point_to_surface.h"
#include "pipeline/add.h"
#include "pipeline/progress.h"
#include "store/bank.h"
#include "stream/mesh_reader.h"

namespace skinbank::pipeline {

//! The vertices of a mesh, streamed again and again (a scan file, or a mesh in memory).
class VertexStream {
 public:
  virtual ~VertexStream() = default;
  virtual void rewind() = 0;
  //! Fills out from the current position; returns how many (0 at the end).
  virtual std::size_t read(std::span<Vec3f> out) = 0;
};

//! A scan file's vertices.
class ReaderVertices : public VertexStream {
 public:
  explicit ReaderVertices(stream::MeshReader& reader) : reader_(reader) {}
  void rewind() override { reader_.rewind_vertices(); }
  std::size_t read(std::span<Vec3f> out) override { return reader_.read_vertices(out); }

 private:
  stream::MeshReader& reader_;
};

//! Vertices held in memory (the simplified model).
class SpanVertices : public VertexStream {
 public:
  explicit SpanVertices(std::span<const Vec3f> v) : v_(v) {}
  void rewind() override { at_ = 0; }
  std::size_t read(std::span<Vec3f> out) override {
    const std::size_t n = std::min(out.size(), v_.size() - at_);
    std::copy(v_.begin() + at_, v_.begin() + at_ + n, out.begin());
    at_ += n;
    return n;
  }

 private:
  std::span<const Vec3f> v_;
  std::size_t at_ = 0;
};

class CorrectionCapture {
 public:
  explicit CorrectionCapture(std::uint64_t vertex_count);
  //! An unmapped vertex, in increasing vertex order (the order of the mapping pass); `covered`: inside
  //! the base's coverage (a hole), else outside the template.
  void add_unmapped(std::uint32_t vertex, bool covered);
  //! Scan faces, any number of calls after the last add_unmapped: unmapped vertices of the same kind
  //! (hole or outside) that share an edge join one cluster; outside vertices that share a face with a
  //! mapped vertex are the seam.
  void add_faces(std::span<const Tri> faces);
  //! Streams the scan's vertices three times more (the queries' positions, the neighbour search, the
  //! chosen neighbours' positions)
  //! and builds the record. `mapper` recomputes the neighbours' tuples (deterministic: the same tuple
  //! as the mapping pass). With CorrectionRows::Deferred the per-unmapped rows are made by the record's
  //! unmapped_rows function, which reads this capture: write the record before the capture goes.
  //! \throw FormatError when the scan changed since the mapping pass.
  store::CorrectionRecord finish(VertexStream& reader, const std::string& scan_name,
                                 const PointMapper& mapper, const CorrectionCaptureOptions& options,
                                 Progress* progress,
                                 store::CorrectionRows rows = store::CorrectionRows::Whole);

  std::uint64_t holes() const { return hole_vertex_.size(); }  //!< covered unmapped vertices
  std::uint64_t outside() const { return outside_; }

 private:
  struct Search;  // finish's queries, their neighbours and the centers chosen from them
  //! The queries (hole vertices and outside vertices on the seam) and their mapped neighbours: two
  //! passes over the scan.
  void find_neighbours(VertexStream& reader, const std::string& scan_name, float radius,
                       const CorrectionCaptureOptions& options, Progress* progress, Search& s) const;
  //! Every chosen neighbour that maps, once, as a center of the record: a third pass over the scan.
  void add_centers(VertexStream& reader, const std::string& scan_name, const PointMapper& mapper, Search& s,
                   store::CorrectionRecord& record) const;
  //! Per hole vertex, its cluster (numbered by the cluster's first vertex).
  std::vector<std::uint32_t> hole_clusters();
  //! The per-unmapped rows (inside the coverage or not, and the cluster), made now or on demand.
  void set_unmapped_rows(std::vector<std::uint32_t> cluster_of_hole, store::CorrectionRows rows,
                         store::CorrectionRecord& record) const;
  //! Each hole cluster's centers (its members' neighbours) and the outside field's.
  void link_centers(const Search& s, const std::vector<std::uint32_t>& cluster_of_hole,
                    store::CorrectionRecord& record) const;
  std::uint32_t hole_rank(std::uint32_t vertex) const;  // index in hole_vertex_ (vertex must be a hole)
  std::uint32_t find(std::uint32_t i);
  std::uint64_t vertex_count_;
  std::vector<bool> unmapped_;  // per scan vertex
  std::vector<bool> covered_;   // per scan vertex: unmapped and inside the coverage (a hole)
  std::vector<bool> seam_;      // per scan vertex: outside and sharing a face with a mapped vertex
  std::vector<std::uint32_t> hole_vertex_;  // increasing
  std::vector<std::uint32_t> parent_;       // union-find over hole_vertex_
  std::uint64_t outside_ = 0;
  std::uint32_t last_ = 0;
  bool any_ = false;
};

}  // namespace skinbank::pipeline
