#pragma once
// OpenEXR images of one float channel "Y" (displacement maps at full precision), through the OpenEXR
// library; ZIP-compressed scanlines, string attributes in the header.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"

namespace skinbank::stream {

using ExrAttribute = std::pair<std::string, std::string>;

//! Writes width*height 32-bit float values (rows top to bottom) as channel "Y", with the attributes as
//! string attributes of the header; to `<path>.partial`, then renamed.
//! \throw InvalidInput when values.size() != width*height; FormatError naming the file on failure.
void write_exr_float(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
                     std::span<const float> values, std::span<const ExrAttribute> attributes = {});

struct ExrFloatImage {
  std::uint32_t width = 0, height = 0;
  std::vector<float> values;             //!< rows top to bottom
  std::vector<ExrAttribute> attributes;  //!< the header's string attributes
};

//! Reads channel "Y" of an OpenEXR file as float. \throw FormatError naming the file when it cannot be
//! read or has no channel "Y".
ExrFloatImage read_exr_float(const std::filesystem::path& path);

}  // namespace skinbank::stream
