#pragma once
// Reconstitution from a bank to a mesh file, shared by `reconstitute` and `print bank.h5 ...`.
#include <filesystem>
#include <optional>
#include <string>

#include "compute/reconstitution.h"

namespace skinbank::cli {

struct ReconstituteOptions {
  std::filesystem::path bank, output;
  std::string skin;    //!< subject whose skin is used
  std::string shape;   //!< subject whose base model is used (empty = the skin's)
  std::string center;  //!< comma-separated center-face subjects (empty = all)
  double exaggerate = 0;
  //! The shape given instead of read from the bank (augment: a fresh fit of a scan that is not in the
  //! bank; steered exaggeration: an already exaggerated base). It stands for subject `shape`, which then
  //! need not be in the bank; when `shape` is empty it is in the skin's frame.
  std::optional<FramedBase> base;
  std::size_t chunk = 1 << 16;
  int threads = 0;
};

struct ReconstituteSummary {
  std::uint64_t vertices = 0, unmapped = 0, triangles = 0, triangles_dropped = 0;
  double seconds = 0;
};

//! Streams the reconstituted face to o.output (format from its extension). \throw on bad input.
ReconstituteSummary reconstitute_to_file(const ReconstituteOptions& o);

}  // namespace skinbank::cli
