#pragma once
// Coordinates that are valid numbers but absurd for the scan they are in (one vertex at 1e10 in a face
// of 20 cm), found before any structure is sized from the scan's bounds: a vertex far outside the
// rest stretches the bounding box that the fit's clustering grid, the mapping tolerances and the ray
// casts are built on, so the result would be empty or meaningless rather than an error.
//
// The scan's robust extent is the box between the 10th and 90th percentiles of a sample of its
// vertices on each axis (every k-th vertex, at most 65,536); a vertex is absurd when it lies farther
// than `max_distance` robust diagonals outside that box. Real scans' stray points (hair, shoulders,
// scanner debris) stay within a few diagonals.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/types.h"
#include "stream/mesh_reader.h"

namespace skinbank::stream {

struct ExtentOptions {
  double max_distance = 10;           //!< in robust diagonals, beyond the robust box
  std::size_t max_samples = 1 << 16;  //!< vertices sampled for the percentiles
};

class ScanExtent {
 public:
  //! vertex_count: the vertices the caller's pass will add, in file order.
  explicit ScanExtent(std::uint64_t vertex_count, const ExtentOptions& options = {});

  //! The next vertices of the pass.
  void add(std::span<const Vec3f> vertices);

  //! The box outside which a vertex is absurd (empty when the sample spans no volume or length,
  //! e.g. fewer than 10 vertices; then nothing is absurd).
  Box3f plausible_box() const;

  //! After the pass: when `bounds` (the box of every vertex added) leaves plausible_box(), rereads the
  //! vertices through `reader` (rewinding it; the vertex pass is left at its end) and throws
  //! FormatError "<file>: vertex N at (x, y, z) lies far outside the rest of the scan (whose
  //! central part spans (lo) to (hi))" naming the first such vertex. Otherwise reads nothing.
  void check(const Box3f& bounds, MeshReader& reader) const;

 private:
  Box3f central_box() const;  //!< the sample's 10th to 90th percentiles per axis
  ExtentOptions options_;
  std::uint64_t stride_ = 1, seen_ = 0;
  std::vector<Vec3f> sample_;
};

}  // namespace skinbank::stream

namespace skinbank::stream {

//! \throw FormatError "<file>: landmark '<name>' at (x, y, z) is far from the mesh (more than
//!        <max_distance> of its bounding-box diagonal outside its bounding box)" when it is.
//!        A landmark is a point on the surface; one far off is a typing or unit error.
void check_landmark_near(const std::string& file, const std::string& name, const Vec3f& position,
                         const Box3f& mesh_bounds, double max_distance = 0.25);

}  // namespace skinbank::stream
