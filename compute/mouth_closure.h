#pragma once
// The faces that close a template's mouth.
//
// A template of a closed face (MediaPipe's canonical face is one) spans its mouth with a band of
// faces between the two inner lips: each band face has two corners on one lip's inner edge and one on
// the other's, and the band narrows to a single vertex at each mouth corner. On a scan whose mouth is
// open that band has no skin to lie on: projected onto the scan, it lands on the teeth, the tongue or
// the back of the mouth, and drags the lips' rims in with it (docs/correspondence.md, "Open mouths").
// So the fit needs to know which faces they are, on any template that names its inner lip points.
//
// The band is found from the two named inner lip points, which a closed template joins by an edge:
// starting from the faces on that edge, a face across an edge joining the two lips belongs to the
// band, and its third corner is on the upper lip, the lower lip, or (level with the middle of the
// edge it was entered by, within a quarter of that edge's height) a mouth corner, where the band
// ends. "Up" is the template's own frame's (the template files' convention: +y up).
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.h"

namespace skinbank {

struct MouthClosure {
  std::vector<std::uint32_t> faces;  //!< template faces between the inner lips, ascending
  //! Vertices of the upper and lower lip's inner edges: from find_mouth_closure ascending, from
  //! mouth_closure_rows in order from corners[0] to corners[1] (the corners left out).
  std::vector<std::uint32_t> upper, lower;
  std::vector<std::uint32_t> corners;
  std::uint32_t upper_inner = 0, lower_inner = 0;  //!< the named points it was found from
  bool empty() const { return faces.empty(); }
};

//! The closure's rows from its faces alone (a closure found by find_mouth_closure on the template as
//! given, kept with a template whose vertices have moved since): the faces' boundary is one loop through
//! the two corners (the vertices of a single closure face), and the side of the loop between them that
//! holds `upper_inner` is the upper lip's edge, the other the lower lip's. An empty closure if the faces
//! are not such a band.
MouthClosure mouth_closure_rows(std::span<const Tri> faces, std::span<const std::uint32_t> closure,
                                std::uint32_t upper_inner, std::uint32_t lower_inner);

//! The band of faces joining the inner lips of a closed-mouth template (see the file comment), or an
//! empty closure if `upper_inner` and `lower_inner` share no edge (an open template's mouth), if
//! upper_inner is not above lower_inner, or if the band does not close at two corners within a
//! tenth of the template's faces (then the template's mouth is not such a band).
MouthClosure find_mouth_closure(const Mesh& mesh, std::uint32_t upper_inner, std::uint32_t lower_inner,
                                const Vec3f& up = {0, 1, 0});

}  // namespace skinbank
