#pragma once
// Reconstitution from a bank to a mesh file, shared by `reconstitute` and `print bank.h5 ...`.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "compute/reconstitution.h"
#include "stream/mesh_writer.h"

namespace skinbank::cli {

struct ReconstituteOptions {
  std::filesystem::path bank, output;
  std::string skin;    //!< subject whose skin is used
  std::string shape;   //!< subject whose base model is used (empty = the skin's)
  std::string center;  //!< comma-separated center-face subjects (empty = all)
  double exaggerate = 0;
  //! Scan parts outside the template's coverage: "follow" keeps them and moves them with the base
  //! model's change (RBF), "crop" drops them and the faces touching them. Subjects stored without
  //! correction data ignore it (their unmapped vertices keep their stored position, faces touching
  //! them are dropped, as before issue 4).
  std::string outside = "follow";
  std::string kernel = "multiquadric";  //!< detail correction kernel: multiquadric or thin-plate
  //! The shape given instead of read from the bank (augment: a fresh fit of a scan that is not in the
  //! bank; steered exaggeration: an already exaggerated base). It stands for subject `shape`, which then
  //! need not be in the bank; when `shape` is empty it is in the skin's frame.
  std::optional<FramedBase> base;
  std::size_t chunk = 1 << 16;
  int threads = 0;
};

struct ReconstituteSummary {
  std::uint64_t vertices = 0, unmapped = 0, triangles = 0, triangles_dropped = 0;
  int stages = 1;                      //!< the skin subject's parameterization (1 or 2 stages)
  bool corrected = false;              //!< the subject has correction data and it was applied
  std::uint64_t holes = 0;             //!< unmapped vertices inside the coverage, placed by detail correction
  std::uint64_t outside = 0;           //!< unmapped vertices outside the coverage
  std::uint64_t vertices_dropped = 0;  //!< outside vertices left out (crop)
  std::uint64_t clusters = 0, fallbacks = 0;  //!< hole networks solved; of them moved by their mean only
  double seconds = 0;
};

//! Where the reconstituted face goes: called once, when the counts of vertices and triangles that will
//! be written are known.
using MeshSink = std::function<std::unique_ptr<stream::MeshWriter>(std::uint64_t vertices, std::uint64_t triangles)>;

//! Reconstitutes into the writer `sink` makes (o.output is not used). `verify` passes a writer that
//! only checks what it is given, so that its round trip is exactly this code. \throw on bad input.
ReconstituteSummary reconstitute(const ReconstituteOptions& o, const MeshSink& sink);

//! Streams the reconstituted face to o.output (format from its extension). \throw on bad input.
ReconstituteSummary reconstitute_to_file(const ReconstituteOptions& o);

}  // namespace skinbank::cli
