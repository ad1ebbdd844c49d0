#pragma once
// 3MF files (3D Manufacturing Format, the 3MF Consortium's core and materials specifications) through
// lib3mf: one mesh object, one build item, in millimetres, with a colour per triangle corner (a colour
// group of the materials extension) when the mesh has vertex colours. Slicers read the unit from the
// file, so a print needs no scale on import, unlike STL. lib3mf's headers stay in threemf_file.cpp.
#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/types.h"

namespace skinbank::stream {

using Rgb8 = std::array<std::uint8_t, 3>;

//! Writes the mesh (coordinates in mm) as a 3MF package named `name`, with `colours` (empty, or one
//! per vertex) given to each triangle's corners; to `<path>.partial`, then renamed.
//! \throw InvalidInput when colours has neither 0 nor vertices.size() entries, or a face index is out of
//! range; FormatError naming the file when lib3mf cannot write it.
void write_3mf(const std::filesystem::path& path, std::span<const Vec3f> vertices, std::span<const Tri> faces,
               std::span<const Rgb8> colours = {}, const std::string& name = "");

//! What a 3MF file holds, as lib3mf reads it back: the mesh objects' geometry concatenated.
struct ThreeMfContents {
  std::string unit;  //!< "millimeter", "micron", "centimeter", "inch", "foot" or "meter"
  std::uint64_t objects = 0;
  Mesh mesh;
  //! Per triangle, its corners' colours, for triangles that have a colour property (else empty).
  std::vector<std::array<Rgb8, 3>> corner_colours;
  bool manifold_and_oriented = false;  //!< lib3mf's own check, of every object
};

//! Reads a 3MF file with lib3mf. \throw FormatError naming the file when lib3mf cannot read it.
ThreeMfContents read_3mf(const std::filesystem::path& path);

//! The version of lib3mf, e.g. "1.8.1".
std::string lib3mf_version();

}  // namespace skinbank::stream
