#pragma once
// The `center` operation (paper 000 section 6: the bank's center face, the vertex-wise mean of the
// subjects' base models in the template's normalized frame) and `regions` (the template-side regions
// file that steers exaggeration, docs/regions.md).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "compute/face_regions.h"
#include "pipeline/progress.h"

namespace skinbank::pipeline {

struct CenterOptions {
  std::filesystem::path bank, output;  //!< output mesh (.ply, .obj, .stl)
  std::vector<std::string> subjects;   //!< subjects to average (empty = all)
  std::string frame;                   //!< write in this subject's scan frame (empty = normalized frame)
};
struct CenterResult {
  std::vector<std::string> subjects;  //!< those averaged
  std::uint64_t vertices = 0, triangles = 0;
  std::vector<std::string> provenance;  //!< what made the file (its header comments)
};
//! \throw InvalidInput for an unknown subject or subjects of different levels, StoreError.
CenterResult center(const CenterOptions& o, Progress& progress = quiet_progress());

struct RegionsResult {
  FaceRegions regions;
};
//! Grows the template's face regions from its feature points and writes them as JSON to `output`.
RegionsResult write_regions(const std::filesystem::path& bank, const std::filesystem::path& output,
                            const RegionGrowthOptions& growth);

}  // namespace skinbank::pipeline
