#pragma once
// A subject's 3D skin in the template's texture layout, and its displacement map
// (compute/displacement_map.h), read from a bank; shared by `skinbank export --displacement-map` and
// benchmarks/displacement_vs_skin.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "compute/displacement_map.h"
#include "compute/point_to_surface.h"
#include "store/bank.h"

namespace skinbank::pipeline {

//! The per-vertex texture coordinates of the template OBJ `obj`, checked to be the bank's template
//! (same vertex count, positions and faces). \throw InvalidInput naming the file when it is not;
//! FormatError when it has no per-vertex texture coordinates (stream/obj_texcoords.h).
std::vector<TexCoord> bank_template_texcoords(const store::TemplateRecord& tmpl,
                                              const std::filesystem::path& obj);

//! Every scan vertex of a one-stage subject on its own base model's domain.
struct SkinTexture {
  NormalMesh domain;                //!< the subject's base model after domain_levels Loop steps
  std::vector<TexCoord> domain_uv;  //!< per domain vertex
  std::vector<SkinTuple> tuples;    //!< per scan vertex
  std::vector<TexCoord> uv;         //!< per scan vertex: its foot's texture coordinate ({0, 0} unmapped)
  std::vector<float> d;             //!< per scan vertex: its offset, scan units (NaN unmapped)
};

//! Reads the subject's skin whole (28 bytes per scan vertex).
//! \throw InvalidInput for a two-stage subject (its tuples are on its simplified model, not on the
//!        base), StoreError from the bank.
SkinTexture read_skin_texture(const store::Bank& bank, const std::string& id,
                              std::span<const TexCoord> template_uv);

//! Bakes the subject's scan triangles (streamed from the bank) over `skin` into a size x size map.
//! With `normals`, the map's tangent-space normals too (compute/displacement_map.h): the scan's
//! area-weighted vertex normals, from its positions rebuilt from the skin and the stored unmapped
//! ones, which holds the scan's positions and faces whole (24 bytes per vertex, 12 per triangle).
DisplacementMap bake_displacement(const store::Bank& bank, const std::string& id, const SkinTexture& skin,
                                  std::uint32_t size, std::uint32_t padding = 4, bool normals = false);

}  // namespace skinbank::pipeline
