#pragma once
// PNG output through libpng (8-bit RGBA, non-interlaced).
#include <cstdint>
#include <filesystem>
#include <span>

#include "compute/core/errors.h"

namespace skinbank::stream {

//! Writes width*height RGBA pixels, rows top to bottom. Written to `<path>.partial`, then renamed.
//! \throw InvalidInput when rgba.size() != 4*width*height; FormatError naming the file on I/O failure.
void write_png(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
               std::span<const std::uint8_t> rgba);

}  // namespace skinbank::stream
