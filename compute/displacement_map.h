#pragma once
// Displacement maps: a subject's 3D-skin offsets d (method.md step 5: the signed distance along the
// domain's interpolated normal) baked into the template's texture layout, the form ZBrush, Mudbox and
// Blender take fine detail in (paper 000 section 1 contrasts it with 3D skin: one value per texel,
// sampled on the base surface, cannot hold what folds over it or is finer than a texel).
//
// The texture coordinates of the domain are the template's carried through the Loop steps linearly
// (an edge point at its edge's midpoint), so a point of the domain with tuple (I, u, v) has the
// barycentric blend of its triangle's corner coordinates. A texel holds d at its centre, linearly
// interpolated over the scan triangle that covers it there.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "compute/point_to_surface.h"
#include "core/errors.h"
#include "core/types.h"

namespace skinbank {

//! (u, v) in [0, 1]^2 with v upward (OBJ's convention); image row 0 is v = 1.
using TexCoord = std::array<float, 2>;

//! The texture coordinates of the vertices after `levels` Loop steps of the connectivity
//! (template_faces, template_uv.size() vertices), numbered as compute/loop_subdivision.h numbers them.
//! \throw InvalidInput as make_loop_steps, or when a face index is out of range.
std::vector<TexCoord> subdivide_texcoords(std::span<const Tri> template_faces,
                                          std::span<const TexCoord> template_uv, int levels);

//! The texture coordinate of a tuple's foot on the domain whose faces are `faces` and whose vertex
//! coordinates are `uv`. \pre t.mapped() and t.triangle < faces.size().
inline TexCoord tuple_texcoord(std::span<const Tri> faces, std::span<const TexCoord> uv, const SkinTuple& t) {
  const Tri& f = faces[t.triangle];
  const float w = 1.f - t.u - t.v;
  return {w * uv[f[0]][0] + t.u * uv[f[1]][0] + t.v * uv[f[2]][0],
          w * uv[f[0]][1] + t.u * uv[f[1]][1] + t.v * uv[f[2]][1]};
}

//! A square map of offsets, size x size texels, row-major from the top row (v = 1). Texel (i, j) is
//! centred at u = (i + 0.5) / size, v = 1 - (j + 0.5) / size.
struct DisplacementMap {
  std::uint32_t size = 0;
  std::vector<float> d;  //!< size * size offsets; NaN where no surface and no padding reached
  //! size * size unit tangent-space normals of the scan (x along +u, y along +v, z along the domain
  //! normal), from the same triangle as d; empty unless the baker was asked for them. Texels without
  //! a value hold {0, 0, 1}.
  std::vector<std::array<float, 3>> normals;
  std::uint64_t covered = 0;  //!< texels whose centre a scan triangle covers
  std::uint64_t padded = 0;   //!< texels filled by padding around the covered ones

  //! The bilinear interpolation of the four texels around (u, v) (clamped at the map's border);
  //! texels without a value are left out and the others' weights renormalised; NaN when all four lack one.
  float sample(float u, float v) const;
};

//! Rasterises scan triangles in texture space into a DisplacementMap, chunk by chunk.
class DisplacementBaker {
 public:
  //! With `normals`, add() takes per-vertex tangent-space normals too and finish() bakes them.
  //! \throw InvalidInput when size is 0 or above 32768.
  explicit DisplacementBaker(std::uint32_t size, bool normals = false);
  //! Adds triangles over per-vertex texture coordinates and offsets (indices into uv and d; a vertex
  //! with d NaN has no tuple and its triangles are skipped). Where triangles overlap in texture space
  //! (the scan folds over the base surface) a texel keeps the largest d: the outermost surface.
  //! `normals` (one per vertex) is required when the baker bakes normals, ignored otherwise.
  //! \throw InvalidInput when an index is out of range or the spans differ in size.
  void add(std::span<const Tri> faces, std::span<const TexCoord> uv, std::span<const float> d,
           std::span<const std::array<float, 3>> normals = {});
  //! The map, with `padding` rings of texels around the covered region filled by the mean of their
  //! filled neighbours (so that bilinear sampling and mipmaps near the border see no holes).
  DisplacementMap finish(std::uint32_t padding = 4) &&;

 private:
  std::uint32_t size_;
  std::vector<float> d_;
  std::vector<std::array<float, 3>> n_;
};

//! The tangent-space normal of every mapped scan vertex: its scan normal in the frame of its foot on
//! the domain, x along the direction of increasing u (projected into the tangent plane), y = z × x
//! flipped to increasing v where the texture is mirrored, z the interpolated domain normal (OpenGL's
//! convention, +y up, as Blender reads normal maps). Unmapped vertices get {0, 0, 1}.
//! \pre scan_normals.size() == tuples.size(); tuple triangles index domain.faces.
std::vector<std::array<float, 3>> tangent_space_normals(const NormalMesh& domain,
                                                        std::span<const TexCoord> domain_uv,
                                                        std::span<const SkinTuple> tuples,
                                                        std::span<const Vec3f> scan_normals);

//! A map in 16 bits: d = offset + scale * value. The range spans the map's values and 0; texels
//! without a value hold the value nearest to d = 0.
struct QuantizedMap {
  std::uint32_t size = 0;
  std::vector<std::uint16_t> values;
  double offset = 0, scale = 1;
  float min = 0, max = 0;  //!< of the map's values
};
//! \throw InvalidInput when the map has no value at all or a non-finite one.
QuantizedMap quantize(const DisplacementMap& map);
//! The map the 16-bit values describe (every texel has a value).
DisplacementMap dequantize(const QuantizedMap& q);

}  // namespace skinbank
