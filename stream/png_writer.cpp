#include "stream/png_writer.h"

#include <png.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "stream/output_guard.h"
#include "stream/partial_files.h"

namespace skinbank::stream {

void check_png_path(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext != ".png")
    throw InvalidInput(path.string() + ": pictures are written as PNG only; name the output *.png" +
                       (ext.empty() ? std::string() : " (not " + path.extension().string() + ")"));
}

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

struct PngWrite {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngWrite() { png_destroy_write_struct(&png, &info); }
};

struct PngRead {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngRead() { png_destroy_read_struct(&png, &info, nullptr); }
};

// The libpng calls of a write, apart from anything with a destructor: libpng reports errors by
// longjmp. False when libpng failed.
bool write_body(std::FILE* file, std::uint32_t width, std::uint32_t height, int bit_depth, int color_type,
                const png_const_bytep* rows, png_text* chunks, int chunk_count) {
  PngWrite w;
  w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (!w.png) return false;
  w.info = png_create_info_struct(w.png);
  if (!w.info) return false;
  if (setjmp(png_jmpbuf(w.png))) return false;
  png_init_io(w.png, file);
  png_set_IHDR(w.png, w.info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (chunk_count > 0) png_set_text(w.png, w.info, chunks, chunk_count);
  png_write_info(w.png, w.info);
  png_write_rows(w.png, const_cast<png_bytepp>(rows), height);
  png_write_end(w.png, nullptr);
  return true;
}

// Writes rows (each in PNG byte order) to `<path>.partial` and renames it onto path.
void write_rows(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height, int bit_depth,
                int color_type, const std::vector<png_const_bytep>& rows, std::span<const PngText> texts) {
  check_png_path(path);
  std::vector<png_text> chunks(texts.size());
  for (std::size_t i = 0; i < texts.size(); ++i) {
    if (texts[i].first.empty() || texts[i].first.size() > 79)
      throw InvalidInput("write_png: " + path.string() + ": a text key must have 1 to 79 characters");
    chunks[i].compression = PNG_TEXT_COMPRESSION_NONE;
    chunks[i].key = const_cast<char*>(texts[i].first.c_str());
    chunks[i].text = const_cast<char*>(texts[i].second.c_str());
    chunks[i].text_length = texts[i].second.size();
  }
  const auto partial = std::filesystem::path(path.string() + ".partial");
  const PartialFile registration(partial);
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(partial.c_str(), "wb"));
  if (!file) throw FormatError(path.string(), "cannot create file");
  if (!write_body(file.get(), width, height, bit_depth, color_type, rows.data(), chunks.data(),
                  int(chunks.size()))) {
    file.reset();
    std::filesystem::remove(partial);
    throw FormatError(path.string(), "PNG write failed");
  }
  if (std::fflush(file.get()) != 0) {
    file.reset();
    std::filesystem::remove(partial);
    throw FormatError(path.string(), "write failed (disk full?)");
  }
  file.reset();
  std::filesystem::rename(partial, path);
}

// The libpng calls of a read of a 16-bit grayscale image: 1 done, 0 not that kind of PNG, -1 damaged.
// The buffers are sized from the header.
int read_body(std::FILE* file, std::uint32_t* width, std::uint32_t* height, std::vector<std::uint8_t>* bytes,
              std::vector<png_bytep>* rows, std::vector<PngText>* texts) {
  PngRead r;
  r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (!r.png) return -1;
  r.info = png_create_info_struct(r.png);
  if (!r.info) return -1;
  if (setjmp(png_jmpbuf(r.png))) return -1;
  png_init_io(r.png, file);
  png_set_sig_bytes(r.png, 8);
  png_read_info(r.png, r.info);
  *width = png_get_image_width(r.png, r.info);
  *height = png_get_image_height(r.png, r.info);
  if (png_get_bit_depth(r.png, r.info) != 16 || png_get_color_type(r.png, r.info) != PNG_COLOR_TYPE_GRAY ||
      png_get_interlace_type(r.png, r.info) != PNG_INTERLACE_NONE || *width == 0 || *height == 0 ||
      std::uint64_t(*width) * *height > (std::uint64_t(1) << 30))
    return 0;
  bytes->resize(std::size_t(*width) * *height * 2);
  rows->resize(*height);
  for (std::uint32_t y = 0; y < *height; ++y) (*rows)[y] = bytes->data() + std::size_t(y) * *width * 2;
  png_read_image(r.png, rows->data());
  png_read_end(r.png, r.info);
  png_textp text = nullptr;
  int count = 0;
  png_get_text(r.png, r.info, &text, &count);
  for (int i = 0; i < count; ++i)
    texts->emplace_back(text[i].key, std::string(text[i].text, text[i].text_length));
  return 1;
}

}  // namespace

void write_png(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
               std::span<const std::uint8_t> rgba) {
  if (width == 0 || height == 0 || rgba.size() != std::size_t(width) * height * 4)
    throw InvalidInput("write_png: " + path.string() + ": pixel buffer does not match " +
                       std::to_string(width) + "x" + std::to_string(height) + " RGBA");
  std::vector<png_const_bytep> rows(height);
  for (std::uint32_t y = 0; y < height; ++y) rows[y] = rgba.data() + std::size_t(y) * width * 4;
  write_rows(path, width, height, 8, PNG_COLOR_TYPE_RGBA, rows, {});
}

void write_png_gray16(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
                      std::span<const std::uint16_t> gray, std::span<const PngText> texts) {
  if (width == 0 || height == 0 || gray.size() != std::size_t(width) * height)
    throw InvalidInput("write_png: " + path.string() + ": pixel buffer does not match " +
                       std::to_string(width) + "x" + std::to_string(height) + " 16-bit gray");
  // PNG stores 16-bit samples big-endian.
  std::vector<std::uint8_t> bytes(gray.size() * 2);
  for (std::size_t i = 0; i < gray.size(); ++i) {
    bytes[2 * i] = std::uint8_t(gray[i] >> 8);
    bytes[2 * i + 1] = std::uint8_t(gray[i] & 0xff);
  }
  std::vector<png_const_bytep> rows(height);
  for (std::uint32_t y = 0; y < height; ++y) rows[y] = bytes.data() + std::size_t(y) * width * 2;
  write_rows(path, width, height, 16, PNG_COLOR_TYPE_GRAY, rows, texts);
}

Gray16Image read_png_gray16(const std::filesystem::path& path) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw FormatError(path.string(), "cannot open file");
  png_byte signature[8] = {};
  if (std::fread(signature, 1, 8, file.get()) != 8 || png_sig_cmp(signature, 0, 8) != 0)
    throw FormatError(path.string(), "not a PNG file");
  Gray16Image out;
  std::vector<std::uint8_t> bytes;
  std::vector<png_bytep> rows;
  const int status = read_body(file.get(), &out.width, &out.height, &bytes, &rows, &out.texts);
  if (status < 0) throw FormatError(path.string(), "damaged PNG");
  if (status == 0) throw FormatError(path.string(), "not a non-interlaced 16-bit grayscale PNG");
  out.gray.resize(bytes.size() / 2);
  for (std::size_t i = 0; i < out.gray.size(); ++i)
    out.gray[i] = std::uint16_t(bytes[2 * i] << 8 | bytes[2 * i + 1]);
  return out;
}

Rgba8Image read_png_rgba8(const std::filesystem::path& path, std::uint64_t max_pixels) {
  require_regular_file(path);
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str()))
    throw FormatError(path.string(), std::string("not a readable PNG: ") + image.message);
  struct Free {
    png_image* image;
    ~Free() { png_image_free(image); }
  } free_image{&image};
  if (std::uint64_t(image.width) * image.height > max_pixels)
    throw FormatError(path.string(), "a PNG of " + std::to_string(image.width) + " x " +
                                         std::to_string(image.height) + " pixels, more than " +
                                         std::to_string(max_pixels) + " are read");
  image.format = PNG_FORMAT_RGBA;
  Rgba8Image out;
  out.width = image.width;
  out.height = image.height;
  out.rgba.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.rgba.data(), 0, nullptr))
    throw FormatError(path.string(), std::string("damaged PNG: ") + image.message);
  return out;
}

}  // namespace skinbank::stream
