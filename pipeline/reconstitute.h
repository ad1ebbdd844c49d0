#pragma once
// Reconstitution from a bank: one code path for `reconstitute`, `render` (a bank's subjects), `print`
// (a bank input), `augment` (a bank skin on a fresh fit) and `verify` (the round trip of every
// subject). A skin on a base model (its own, exaggerated, or another subject's), streamed to a mesh
// writer; vertices in the scan's order so indices match the original file.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "compute/detail_correction.h"
#include "compute/reconstitution.h"
#include "pipeline/exaggeration.h"
#include "pipeline/progress.h"
#include "stream/mesh_writer.h"
#include "stream/texture_file.h"

namespace skinbank::pipeline {

//! Scan parts outside the template's coverage.
enum class Outside {
  Follow,  //!< kept, moved with the base model's change (a smooth RBF field)
  Crop,    //!< dropped with the faces touching them
};
//! "follow" or "crop". \throw InvalidInput for another name.
Outside parse_outside(const std::string& text);
//! "multiquadric" or "thin-plate". \throw InvalidInput for another name.
CorrectionKernel parse_kernel(const std::string& text);

//! Where the unmapped vertices go.
enum class Unmapped {
  Correct,   //!< placed by detail correction when the subject has correction data (`reconstitute`)
  AsStored,  //!< at their stored original position, and every stored triangle kept: the bank's
             //!< content as it is (render, `what` scan)
};

struct ReconstituteOptions {
  std::filesystem::path bank, output;
  std::string skin;   //!< subject whose skin is used
  std::string shape;  //!< subject whose base model is used (empty = the skin's)
  //! Exaggeration of the shape against the center face (factor 0: none).
  ExaggerationOptions exaggeration;
  //! Subjects stored without correction data ignore it (their unmapped vertices keep their stored
  //! position, faces touching them are dropped).
  Outside outside = Outside::Follow;
  CorrectionKernel kernel = CorrectionKernel::Multiquadric;  //!< detail correction kernel
  Unmapped unmapped = Unmapped::Correct;
  //! The shape given instead of read from the bank (augment: a fresh fit of a scan that is not in the
  //! bank). It stands for subject `shape`, which then need not be in the bank; when `shape` is empty it
  //! is in the skin's frame.
  std::optional<FramedBase> base;
  //! How `base` was made (augment: "shape: base model fitted to scan.ply, exaggerated ..."), for the
  //! output's provenance.
  std::string base_description;
  std::size_t chunk = 1 << 16;  //!< vertices per pipeline chunk
  //! Give the sink the skin subject's attributes (reconstitute_to_file sets it): its colours and
  //! texture coordinates as stored (they belong to the skin's scan vertices), its normals as stored for
  //! the subject's own round trip and recomputed from the result (area-weighted) for anything else (an
  //! exaggeration, another shape, a base given by the caller). Recomputing holds the output vertices,
  //! their normal sums and then their normals (at most 48 bytes per vertex) until they are written.
  bool attributes = false;
  //! reconstitute_to_file: how an output whose format names a texture (OBJ's material library, PLY's
  //! `comment TextureFile`) gets the skin subject's texture image: copied or linked beside it under
  //! the image's file name, from where the subject's scan had it (SubjectInfo::texture_source, checked
  //! against its hash), or not at all (the output then names no image).
  stream::TextureOutput texture = stream::TextureOutput::Copy;
};

//! What makes the output of `o`, a line each, for its header comments and the JSON summary: the tool
//! and its version, the bank, the skin (and its scan), the shape, the exaggeration (its center face's
//! subjects resolved), outside and kernel. \throw StoreError when the bank or a subject cannot be read.
std::vector<std::string> reconstitution_provenance(const ReconstituteOptions& o);

struct ReconstituteResult {
  std::uint64_t vertices = 0, unmapped = 0, triangles = 0, triangles_dropped = 0;
  int stages = 1;                      //!< the skin subject's parameterization (1 or 2 stages)
  bool corrected = false;              //!< the subject has correction data and it was applied
  std::uint64_t holes = 0;             //!< unmapped vertices inside the coverage, placed by detail correction
  std::uint64_t outside = 0;           //!< unmapped vertices outside the coverage
  std::uint64_t vertices_dropped = 0;  //!< outside vertices left out (crop)
  std::uint64_t clusters = 0, fallbacks = 0;  //!< hole networks solved; of them moved by their mean only
  ExaggerationReport exaggeration;            //!< what the exaggeration did (applied, checked, safe factor)
  std::vector<std::string> provenance;  //!< what made the output (reconstitution_provenance), when written
  double seconds = 0;
};

//! Where the reconstituted face goes: called once, when the counts of vertices and triangles that will
//! be written are known, with the attributes the vertices and triangles will carry (none unless
//! ReconstituteOptions::attributes).
using MeshSink = std::function<std::unique_ptr<stream::MeshWriter>(
    std::uint64_t vertices, std::uint64_t triangles, const stream::AttributeLayout& attributes)>;

//! Checks what can be checked without the bank (subject ids given, chunk size). \throw InvalidInput.
void validate(const ReconstituteOptions& o);

//! Reconstitutes into the writer `sink` makes (o.output is not used). `verify` passes a writer that
//! only checks what it is given, so that its round trip is exactly this code. \throw on bad input.
ReconstituteResult reconstitute(const ReconstituteOptions& o, const MeshSink& sink,
                                Progress& progress = quiet_progress());

//! Streams the reconstituted face to o.output (format from its extension), with its provenance as
//! header comments (PLY, OBJ), and places the texture image beside it (o.texture).
//! \throw on bad input; InvalidInput when the skin's texture image cannot be carried (not found when
//! its scan was added, or changed since) and o.texture is not None; FormatError naming the image when
//! it is gone or not a regular file of a texture's size.
ReconstituteResult reconstitute_to_file(const ReconstituteOptions& o, Progress& progress = quiet_progress());

//! The reconstituted face in memory (the vertices' vector has room for one more element, the padding
//! an Embree scene appends). \throw on bad input.
ReconstituteResult reconstitute_to_mesh(const ReconstituteOptions& o, Mesh& out,
                                        Progress& progress = quiet_progress());

}  // namespace skinbank::pipeline
