#pragma once
// The capture half of detail correction (issue 4; paper 000 section 7.3, paper 002 section 2.3.1):
// while `add` streams the scan, collect the unmapped vertices, group them into clusters through the
// scan's faces, then find their mapped spatial neighbours in one more streaming pass and store those
// neighbours' original positions and tuples as the RBF centers reconstitution trains on.
//
// Memory: 1 bit per scan vertex (mapped or not) plus O(unmapped vertices * k); the scan itself is
// never held.
#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "cli/common.h"
#include "compute/point_to_surface.h"
#include "store/bank.h"
#include "stream/mesh_reader.h"

namespace skinbank::cli {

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

struct CorrectionCaptureOptions {
  int neighbours = 12;   //!< k mapped neighbours per unmapped vertex
  double radius = 0.05;  //!< farthest neighbour, relative to the domain diagonal
};

class CorrectionCapture {
 public:
  explicit CorrectionCapture(std::uint64_t vertex_count);
  //! An unmapped vertex, in increasing vertex order (the order of the mapping pass).
  void add_unmapped(std::uint32_t vertex, const Vec3f& position, bool covered);
  //! Scan faces, any number of calls after the last add_unmapped: unmapped vertices of the same kind
  //! (hole or outside) that share an edge join one cluster; outside vertices that share a face with a
  //! mapped vertex are the seam.
  void add_faces(std::span<const Tri> faces);
  //! Streams the scan's vertices twice more (neighbour search, then the chosen neighbours' positions)
  //! and builds the record. `mapper` recomputes the neighbours' tuples (deterministic: the same tuple
  //! as the mapping pass). \throw FormatError when the scan changed since the mapping pass.
  store::CorrectionRecord finish(VertexStream& reader, const std::string& scan_name, const PointMapper& mapper,
                                 const CorrectionCaptureOptions& options, Progress* progress);

  std::uint64_t holes() const;  //!< covered unmapped vertices
  std::uint64_t outside() const { return vertex_.size() - holes(); }

 private:
  std::uint32_t rank(std::uint32_t vertex) const;  // index in vertex_ (vertex must be unmapped)
  std::uint32_t find(std::uint32_t i);
  std::uint64_t vertex_count_;
  std::vector<bool> unmapped_;       // per scan vertex
  std::vector<std::uint32_t> vertex_;  // unmapped vertices, increasing
  std::vector<Vec3f> position_;
  std::vector<std::uint8_t> covered_;
  std::vector<std::uint8_t> seam_;
  std::vector<std::uint32_t> parent_;  // union-find over vertex_
};

}  // namespace skinbank::cli
