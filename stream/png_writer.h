#pragma once
// PNG output through libpng (8-bit RGBA, non-interlaced).
#include <cstdint>
#include <filesystem>
#include <span>

#include "compute/core/errors.h"

namespace skinbank::stream {

//! \throw InvalidInput unless path ends in .png (any case): the only format written, so a name such
//! as out.jpg would hold bytes its extension does not promise.
void check_png_path(const std::filesystem::path& path);

//! Writes width*height RGBA pixels, rows top to bottom. Written to `<path>.partial`, then renamed.
//! \throw InvalidInput when the path fails check_png_path() or rgba.size() != 4*width*height; FormatError naming the file on I/O failure.
void write_png(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
               std::span<const std::uint8_t> rgba);

}  // namespace skinbank::stream
