#include "stream/font_file.h"

#include <cstdlib>
#include <fstream>
#include <iterator>

#include "stream/output_guard.h"

namespace skinbank::stream {

std::filesystem::path default_font_path() {
  if (const char* env = std::getenv("SKINBANK_FONT"); env && *env) return env;
  const std::filesystem::path dejavu = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  std::error_code ec;
  return std::filesystem::is_regular_file(dejavu, ec) ? dejavu : std::filesystem::path();
}

std::vector<std::uint8_t> read_font_file(const std::filesystem::path& path) {
  require_regular_file(path);
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size > (64u << 20)) throw FormatError(path.string(), "not a font file of at most 64 MiB");
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad() || bytes.size() != size) throw FormatError(path.string(), "cannot read the font file");
  return bytes;
}

}  // namespace skinbank::stream
