#pragma once
// What a mesh carries besides positions and triangles: vertex colours, normals, texture coordinates
// and the texture image they refer to. Shared by the mesh readers and writers (stream/) and the bank
// (store/), which keep them exactly as a scan stores them.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/types.h"

namespace skinbank {

//! (u, v) with v upward (OBJ's convention: v = 0 at the bottom of the image).
using TexCoord = std::array<float, 2>;
//! The texture coordinates of one triangle's three corners: u0, v0, u1, v1, u2, v2.
using CornerTexCoords = std::array<float, 6>;

//! How a file stores vertex colours: as 8-bit integers (0..255) or as floats (as given, usually 0..1).
enum class ColourType : std::uint8_t { None, UInt8, Float32 };
//! Where texture coordinates live: one per vertex, or one per triangle corner (a chart with seams).
enum class TexCoordKind : std::uint8_t { None, PerVertex, PerCorner };

//! The attributes besides positions and triangles that a mesh carries and a reader reads (or a writer
//! writes). Values are kept exactly as stored: 8-bit colours stay 8-bit, floats stay floats.
struct AttributeLayout {
  ColourType colour = ColourType::None;
  int colour_channels = 0;  //!< 3 (RGB) or 4 (RGBA) when colour is not None
  bool normals = false;     //!< one float normal per vertex (nx, ny, nz) as stored, not renormalized
  TexCoordKind texcoords = TexCoordKind::None;
  //! The texture image the file names (OBJ: map_Kd of its material; PLY: `comment TextureFile`), as
  //! written there (usually relative to the mesh file); empty when none is named.
  std::string texture;

  bool any() const { return colour != ColourType::None || normals || texcoords != TexCoordKind::None; }
  bool operator==(const AttributeLayout&) const = default;
};

//! Attribute rows of consecutive vertices, in the layout of the reader or writer they go with: for n
//! vertices, n * colour_channels colour values in colour_u8 or colour_f32, n normals and (per-vertex
//! texture coordinates) n texcoords; the vectors of absent attributes are empty.
struct VertexAttributes {
  std::vector<std::uint8_t> colour_u8;
  std::vector<float> colour_f32;
  std::vector<Vec3f> normals;
  std::vector<TexCoord> texcoords;
  void clear() {
    colour_u8.clear();
    colour_f32.clear();
    normals.clear();
    texcoords.clear();
  }
};

}  // namespace skinbank
