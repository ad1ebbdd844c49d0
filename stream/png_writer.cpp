#include "stream/png_writer.h"

#include <png.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "stream/partial_files.h"

namespace skinbank::stream {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

struct PngWrite {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngWrite() { png_destroy_write_struct(&png, &info); }
};

}  // namespace

void check_png_path(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext != ".png")
    throw InvalidInput(path.string() + ": pictures are written as PNG only; name the output *.png" +
                       (ext.empty() ? std::string() : " (not " + path.extension().string() + ")"));
}

void write_png(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
               std::span<const std::uint8_t> rgba) {
  if (width == 0 || height == 0 || rgba.size() != std::size_t(width) * height * 4)
    throw InvalidInput("write_png: " + path.string() + ": pixel buffer does not match " + std::to_string(width) +
                       "x" + std::to_string(height) + " RGBA");
  check_png_path(path);
  const auto partial = std::filesystem::path(path.string() + ".partial");
  const PartialFile registration(partial);
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(partial.c_str(), "wb"));
  if (!file) throw FormatError(path.string(), "cannot create file");
  {
    PngWrite w;
    w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    if (!w.png) throw FormatError(path.string(), "libpng initialisation failed");
    w.info = png_create_info_struct(w.png);
    if (!w.info) throw FormatError(path.string(), "libpng initialisation failed");
    std::vector<png_const_bytep> rows(height);
    for (std::uint32_t y = 0; y < height; ++y) rows[y] = rgba.data() + std::size_t(y) * width * 4;
    // libpng reports errors by longjmp; no C++ object with a destructor is created between here and
    // the end of the block except those already constructed above.
    if (setjmp(png_jmpbuf(w.png))) {
      file.reset();
      std::filesystem::remove(partial);
      throw FormatError(path.string(), "PNG write failed");
    }
    png_init_io(w.png, file.get());
    png_set_IHDR(w.png, w.info, width, height, 8, PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(w.png, w.info);
    png_write_rows(w.png, const_cast<png_bytepp>(rows.data()), height);
    png_write_end(w.png, nullptr);
  }
  if (std::fflush(file.get()) != 0) {
    file.reset();
    std::filesystem::remove(partial);
    throw FormatError(path.string(), "write failed (disk full?)");
  }
  file.reset();
  std::filesystem::rename(partial, path);
}

}  // namespace skinbank::stream
