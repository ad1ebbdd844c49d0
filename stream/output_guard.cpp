#include "stream/output_guard.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

namespace skinbank::stream {
namespace {

std::filesystem::path resolved(const std::filesystem::path& p) {
  std::error_code ec;
  std::filesystem::path abs = std::filesystem::absolute(p, ec);
  if (ec) return p.lexically_normal();
  std::filesystem::path r = std::filesystem::weakly_canonical(abs, ec);
  return ec ? abs.lexically_normal() : r;
}

}  // namespace

InputFiles::InputFiles(std::initializer_list<std::pair<std::filesystem::path, std::string>> inputs) {
  for (const auto& [path, what] : inputs) add(path, what);
}

void InputFiles::add(const std::filesystem::path& input, const std::string& what) {
  Entry e;
  e.path = input;
  e.resolved = resolved(input);
  e.what = what;
  struct stat st {};
  if (::stat(input.c_str(), &st) == 0) {
    e.exists = true;
    e.dev = st.st_dev;
    e.ino = st.st_ino;
  }
  inputs_.push_back(std::move(e));
}

const InputFiles::Entry* InputFiles::find(const std::filesystem::path& output) const {
  for (const std::filesystem::path& candidate :
       {output, std::filesystem::path(output.string() + ".partial")}) {
    const std::filesystem::path r = resolved(candidate);
    struct stat st {};
    const bool exists = ::stat(candidate.c_str(), &st) == 0;
    for (const Entry& e : inputs_) {
      if (e.resolved == r) return &e;
      if (exists && e.exists && e.dev == st.st_dev && e.ino == st.st_ino) return &e;
    }
  }
  return nullptr;
}

const std::filesystem::path* InputFiles::overwritten_by(const std::filesystem::path& output) const {
  const Entry* e = find(output);
  return e ? &e->path : nullptr;
}

void InputFiles::check_output(const std::filesystem::path& output, const std::string& option) const {
  if (const Entry* e = find(output))
    throw InvalidInput(output.string() + ": " + option + " names the " + e->what +
                       (e->path == output ? std::string() : " " + e->path.string()) +
                       "; refusing to overwrite an input");
}

std::filesystem::path path_inside(const std::filesystem::path& dir, const std::filesystem::path& path) {
  const std::filesystem::path joined = path.is_absolute() ? path : dir / path;
  const std::filesystem::path base = resolved(dir), target = resolved(joined);
  // Inside when base is a proper prefix of target, component by component.
  auto b = base.begin(), t = target.begin();
  for (; b != base.end(); ++b, ++t)
    if (t == target.end() || *b != *t) break;
  if (b != base.end() || t == target.end())
    throw InvalidInput(path.string() + ": resolves outside the output folder " + dir.string());
  return joined;
}

void require_regular_file(const std::filesystem::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    throw FormatError(path.string(), err == ENOENT ? std::string("no such file") : std::strerror(err));
  }
  if (S_ISREG(st.st_mode)) return;
  const char* kind = S_ISDIR(st.st_mode)    ? "a directory"
                     : S_ISFIFO(st.st_mode) ? "a FIFO"
                     : S_ISCHR(st.st_mode)  ? "a character device"
                     : S_ISBLK(st.st_mode)  ? "a block device"
                     : S_ISSOCK(st.st_mode) ? "a socket"
                                            : "not a plain file";
  throw FormatError(path.string(), std::string("not a regular file (") + kind + ")");
}

}  // namespace skinbank::stream
