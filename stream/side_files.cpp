#include "stream/detail/side_files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/errors.h"
#include "stream/output_guard.h"

namespace skinbank::stream {

std::optional<std::string> read_side_file(const std::filesystem::path& mesh, const std::string& name,
                                          std::string& why, std::size_t max_bytes) {
  const std::filesystem::path folder = mesh.parent_path().empty() ? "." : mesh.parent_path();
  std::filesystem::path path;
  try {
    path = path_inside(folder, name);
  } catch (const InvalidInput&) {
    why = "not beside the scan";
    return std::nullopt;
  }
  // Non-blocking, so that opening a FIFO returns at once; the kind of file is then checked on the
  // descriptor itself, not on a name that could change in between.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) {
    why = errno == ENOENT ? std::string("no such file") : std::strerror(errno);
    return std::nullopt;
  }
  struct stat st {};
  std::optional<std::string> bytes;
  if (::fstat(fd, &st) != 0) {
    why = std::strerror(errno);
  } else if (!S_ISREG(st.st_mode)) {
    why = S_ISFIFO(st.st_mode)  ? "not a regular file (a FIFO)"
          : S_ISDIR(st.st_mode) ? "not a regular file (a directory)"
          : S_ISCHR(st.st_mode) ? "not a regular file (a character device)"
                                : "not a regular file";
  } else if (std::uint64_t(st.st_size) > max_bytes) {
    why = "larger than " + std::to_string(max_bytes) + " bytes";
  } else {
    // Read at most max_bytes + 1: a file that grows meanwhile is refused, not read without end.
    std::string data(max_bytes + 1, '\0');
    std::size_t got = 0;
    while (got < data.size()) {
      const ssize_t n = ::read(fd, data.data() + got, data.size() - got);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      got += std::size_t(n);
    }
    if (got > max_bytes) {
      why = "larger than " + std::to_string(max_bytes) + " bytes";
    } else {
      data.resize(got);
      bytes = std::move(data);
    }
  }
  ::close(fd);
  return bytes;
}

}  // namespace skinbank::stream
