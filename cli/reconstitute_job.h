#pragma once
// Reconstitution from a bank to a mesh file, shared by `reconstitute` and `print bank.h5 ...`.
#include <filesystem>
#include <string>

namespace skinbank::cli {

struct ReconstituteOptions {
  std::filesystem::path bank, output;
  std::string skin;    //!< subject whose skin is used
  std::string shape;   //!< subject whose base model is used (empty = the skin's)
  std::string center;  //!< comma-separated center-face subjects (empty = all)
  double exaggerate = 0;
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
