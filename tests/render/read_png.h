#pragma once
// Reading a PNG back in tests (libpng's simplified API), to check what the renderer wrote.
#include <png.h>

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <vector>

namespace skinbank::testing {

struct Png {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  //!< 8-bit RGBA, rows top to bottom
};

inline Png read_png(const std::filesystem::path& path) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) throw std::runtime_error(image.message);
  image.format = PNG_FORMAT_RGBA;
  Png out;
  out.width = image.width;
  out.height = image.height;
  out.rgba.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.rgba.data(), 0, nullptr))
    throw std::runtime_error(image.message);
  return out;
}

}  // namespace skinbank::testing
