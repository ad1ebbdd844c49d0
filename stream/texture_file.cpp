#include "stream/texture_file.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

#include "stream/output_guard.h"
#include "stream/partial_files.h"

namespace skinbank::stream {

TextureOutput parse_texture_output(const std::string& text) {
  if (text == "copy") return TextureOutput::Copy;
  if (text == "link") return TextureOutput::Link;
  if (text == "none") return TextureOutput::None;
  throw InvalidInput("texture output '" + text + "': expected copy, link or none");
}

std::filesystem::path texture_path(const std::filesystem::path& mesh, const std::string& name) {
  const std::filesystem::path p(name);
  std::error_code ec;
  const std::filesystem::path joined = p.is_absolute() ? p : mesh.parent_path() / p;
  const std::filesystem::path abs = std::filesystem::absolute(joined, ec);
  return (ec ? joined : abs).lexically_normal();
}

void check_texture_file(const std::filesystem::path& path) {
  require_regular_file(path);
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw FormatError(path.string(), "cannot read the texture image: " + ec.message());
  if (size > kMaxTextureBytes)
    throw FormatError(path.string(), "texture image of " + std::to_string(size) + " bytes, more than the " +
                                         std::to_string(kMaxTextureBytes) + " a texture may have");
}

std::filesystem::path texture_beside(const std::filesystem::path& output, const std::string& name) {
  return output.parent_path() / std::filesystem::path(name).filename();
}

namespace {

bool same_file(const std::filesystem::path& a, const std::filesystem::path& b) {
  struct stat sa {
  }, sb{};
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

void copy_bytes(const std::filesystem::path& source, const std::filesystem::path& partial,
                const std::filesystem::path& target) {
  std::FILE* in = std::fopen(source.c_str(), "rb");
  if (!in)
    throw FormatError(source.string(), std::string("cannot open the texture image: ") + std::strerror(errno));
  std::FILE* out = std::fopen(partial.c_str(), "wb");
  if (!out) {
    const int err = errno;
    std::fclose(in);
    throw FormatError(target.string(), std::string("cannot create file: ") + std::strerror(err));
  }
  std::vector<char> buffer(std::size_t(1) << 20);
  std::uint64_t total = 0;
  bool ok = true;
  int err = 0;
  for (std::size_t n; ok && (n = std::fread(buffer.data(), 1, buffer.size(), in)) > 0;) {
    total += n;
    // The size was checked before; a file that grows while it is copied is refused as well.
    if (total > kMaxTextureBytes || std::fwrite(buffer.data(), 1, n, out) != n) ok = false, err = errno;
  }
  const bool read_failed = std::ferror(in) != 0;
  std::fclose(in);
  if (std::fflush(out) != 0 && ok) ok = false, err = errno;
  if (std::fclose(out) != 0 && ok) ok = false, err = errno;
  if (read_failed) throw FormatError(source.string(), "cannot read the texture image");
  if (total > kMaxTextureBytes)
    throw FormatError(source.string(), "the texture image grew while it was copied");
  if (!ok) throw FormatError(target.string(), std::string("write failed: ") + std::strerror(err));
}

}  // namespace

void place_texture(const std::filesystem::path& source, const std::filesystem::path& target,
                   TextureOutput how) {
  if (how == TextureOutput::None) return;
  check_texture_file(source);
  if (same_file(source, target)) return;
  const std::filesystem::path partial = target.string() + ".partial";
  const PartialFile registration(partial);
  std::error_code ec;
  std::filesystem::remove(partial, ec);
  try {
    if (how == TextureOutput::Copy) {
      copy_bytes(source, partial, target);
    } else {
      std::filesystem::create_symlink(std::filesystem::absolute(source), partial, ec);
      if (ec)
        throw FormatError(target.string(), "cannot make the link to the texture image: " + ec.message());
    }
    std::filesystem::rename(partial, target, ec);
    if (ec) throw FormatError(target.string(), "cannot rename the texture image into place: " + ec.message());
  } catch (...) {
    std::filesystem::remove(partial, ec);
    throw;
  }
}

}  // namespace skinbank::stream
