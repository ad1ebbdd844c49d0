#include "stream/file_hash.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

#include "core/errors.h"

namespace skinbank::stream {

struct StreamingHasher::State {
  XXH3_state_t* xxh = nullptr;
  State() : xxh(XXH3_createState()) {
    if (!xxh) throw std::bad_alloc();
    XXH3_64bits_reset(xxh);
  }
  ~State() { XXH3_freeState(xxh); }
};

StreamingHasher::StreamingHasher() : state_(std::make_unique<State>()) {}
StreamingHasher::~StreamingHasher() = default;
StreamingHasher::StreamingHasher(StreamingHasher&&) noexcept = default;
StreamingHasher& StreamingHasher::operator=(StreamingHasher&&) noexcept = default;

void StreamingHasher::update(std::span<const std::byte> bytes) {
  XXH3_64bits_update(state_->xxh, bytes.data(), bytes.size());
}

std::string StreamingHasher::digest() const {
  const XXH64_hash_t h = XXH3_64bits_digest(state_->xxh);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return std::string("xxh3-64:") + hex;
}

std::string hash_file(const std::filesystem::path& path, const std::atomic<bool>* cancel) {
  // O_NONBLOCK: opening a FIFO without a writer returns at once (to be refused below) instead of
  // waiting for one; it has no effect on reading a regular file.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw FormatError(path.string(), std::string("cannot open: ") + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0)
    throw FormatError(path.string(), std::string("cannot stat: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw FormatError(path.string(), "not a regular file");
  std::vector<std::byte> buffer(std::size_t(1) << 18);
  StreamingHasher hasher;
  for (;;) {
    if (cancel && cancel->load(std::memory_order_relaxed))
      throw FormatError(path.string(), "hashing cancelled");
    const ssize_t n = ::read(fd, buffer.data(), buffer.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      throw FormatError(path.string(), std::string("read error while hashing: ") + std::strerror(errno));
    }
    if (n == 0) break;
    hasher.update(std::span<const std::byte>(buffer.data(), std::size_t(n)));
  }
  return hasher.digest();
}

}  // namespace skinbank::stream
