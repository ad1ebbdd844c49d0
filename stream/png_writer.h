#pragma once
// PNG output through libpng (non-interlaced): 8-bit RGBA pictures, and 16-bit grayscale images
// (displacement maps) with text chunks, which read_png_gray16() reads back.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"

namespace skinbank::stream {

//! \throw InvalidInput unless path ends in .png (any case): the only format written, so a name such
//! as out.jpg would hold bytes its extension does not promise.
void check_png_path(const std::filesystem::path& path);

//! Writes width*height RGBA pixels, rows top to bottom. Written to `<path>.partial`, then renamed.
//! \throw InvalidInput when the path fails check_png_path() or rgba.size() != 4*width*height; FormatError
//! naming the file on I/O failure.
void write_png(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
               std::span<const std::uint8_t> rgba);

//! A (key, text) pair stored as a PNG tEXt chunk (key 1-79 Latin-1 characters).
using PngText = std::pair<std::string, std::string>;

//! Writes width*height 16-bit gray values, rows top to bottom, with the given text chunks; written to
//! `<path>.partial`, then renamed. \throw InvalidInput when gray.size() != width*height or a key is
//! empty or longer than 79 characters; FormatError naming the file on I/O failure.
void write_png_gray16(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
                      std::span<const std::uint16_t> gray, std::span<const PngText> texts = {});

struct Gray16Image {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint16_t> gray;  //!< width*height, rows top to bottom
  std::vector<PngText> texts;
};

//! Reads a 16-bit grayscale PNG and its text chunks. \throw FormatError naming the file when it is not
//! a PNG, not 16-bit grayscale, or damaged.
Gray16Image read_png_gray16(const std::filesystem::path& path);

struct Rgba8Image {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  //!< 4*width*height sRGB bytes, rows top to bottom
};

//! Reads any PNG (grey, palette, RGB, with or without alpha, 8 or 16 bits) as 8-bit sRGB RGBA, as a
//! texture is drawn. 	hrow FormatError naming the file when it is not a regular file, not a PNG,
//! damaged, or more than max_pixels pixels.
Rgba8Image read_png_rgba8(const std::filesystem::path& path, std::uint64_t max_pixels = std::uint64_t(1)
                                                                                        << 28);

}  // namespace skinbank::stream
