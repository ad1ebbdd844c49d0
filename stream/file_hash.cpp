#include "stream/file_hash.h"

#include <xxhash.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

#include "compute/core/errors.h"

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

std::string hash_file(const std::filesystem::path& path) {
  struct Closer {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::unique_ptr<std::FILE, Closer> f(std::fopen(path.c_str(), "rb"));
  if (!f) throw FormatError(path.string(), std::string("cannot open: ") + std::strerror(errno));
  std::vector<std::byte> buffer(std::size_t(1) << 18);
  StreamingHasher hasher;
  for (;;) {
    const std::size_t n = std::fread(buffer.data(), 1, buffer.size(), f.get());
    hasher.update(std::span<const std::byte>(buffer.data(), n));
    if (n < buffer.size()) break;
  }
  if (std::ferror(f.get())) throw FormatError(path.string(), "read error while hashing");
  return hasher.digest();
}

}  // namespace skinbank::stream
