#include "compute/spilled_words.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include "core/errors.h"

namespace skinbank {
namespace {

//! $TMPDIR as given (a bad one is reported, not silently replaced), else /tmp.
std::filesystem::path temp_dir() {
  const char* dir = std::getenv("TMPDIR");
  return dir && *dir ? std::filesystem::path(dir) : std::filesystem::path("/tmp");
}

constexpr std::uint64_t kNoBlock = std::numeric_limits<std::uint64_t>::max();

}  // namespace

SpilledWords::SpilledWords() : dir_(temp_dir()) {
#ifdef O_TMPFILE
  fd_ = ::open(dir_.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
#endif
  if (fd_ < 0) {  // no O_TMPFILE on this file system: a named file, unlinked at once
    std::string name = (dir_ / "skinbank-words-XXXXXX").string();
    fd_ = ::mkstemp(name.data());
    if (fd_ >= 0) ::unlink(name.c_str());
  }
  if (fd_ < 0) fail("cannot create");
  tags_.assign(kSlots, kNoBlock);
}

SpilledWords::~SpilledWords() {
  if (fd_ >= 0) ::close(fd_);
}

void SpilledWords::fail(const char* what) const {
  throw Error("vertex clustering: " + std::string(what) + " its temporary file in " + dir_.string() + ": " +
              std::strerror(errno) + " (set TMPDIR to a directory with room for 8 bytes per scan vertex)");
}

void SpilledWords::push_back(std::uint64_t word) {
  if (!cache_.empty()) {  // appending after reads: the cache is sized again at the next read
    cache_ = std::vector<std::uint64_t>();
    std::fill(tags_.begin(), tags_.end(), kNoBlock);
    slot_mask_ = kSlots - 1;
  }
  if (buffer_.capacity() == 0) buffer_.reserve(kBufferWords);
  buffer_.push_back(word);
  ++size_;
  if (buffer_.size() == kBufferWords) flush();
}

void SpilledWords::flush() {
  if (buffer_.empty()) return;
  write_at(flushed_, buffer_);
  flushed_ += buffer_.size();
  buffer_.clear();
}

void SpilledWords::end_appends() {
  flush();
  buffer_ = std::vector<std::uint64_t>();  // (`= {}` would keep the capacity)
}

void SpilledWords::write_at(std::uint64_t first, std::span<const std::uint64_t> in) const {
  // pwrite only reads the buffer.
  io_at(first, const_cast<std::uint64_t*>(in.data()), in.size_bytes(), true);
}

void SpilledWords::read_at(std::uint64_t first, std::span<std::uint64_t> out) const {
  io_at(first, out.data(), out.size_bytes(), false);
}

void SpilledWords::io_at(std::uint64_t first, void* data, std::size_t bytes, bool write) const {
  auto* p = static_cast<char*>(data);
  off_t at = off_t(first * sizeof(std::uint64_t));
  while (bytes > 0) {
    const ssize_t n = write ? ::pwrite(fd_, p, bytes, at) : ::pread(fd_, p, bytes, at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // Nothing written: no room; nothing read: shorter than what was written (the file was damaged).
      if (n == 0) errno = write ? ENOSPC : EIO;
      fail(write ? "cannot write" : "cannot read");
    }
    p += n, bytes -= std::size_t(n), at += n;
  }
}

void SpilledWords::for_each(const std::function<void(std::span<const std::uint64_t>)>& f) {
  pass([&](std::span<std::uint64_t> block) { f(block); }, false);
}

void SpilledWords::transform(const std::function<void(std::span<std::uint64_t>)>& f) {
  std::fill(tags_.begin(), tags_.end(), kNoBlock);  // the cached blocks would be stale
  pass(f, true);
}

void SpilledWords::pass(const std::function<void(std::span<std::uint64_t>)>& f, bool write_back) {
  end_appends();
  std::vector<std::uint64_t> block(std::min<std::uint64_t>(kBufferWords, size_));
  for (std::uint64_t first = 0; first < size_; first += block.size()) {
    const std::span<std::uint64_t> part(block.data(),
                                        std::size_t(std::min<std::uint64_t>(block.size(), size_ - first)));
    read_at(first, part);
    f(part);
    if (write_back) write_at(first, part);
  }
}

std::size_t SpilledWords::load(std::uint64_t block) {
  end_appends();  // appends still buffered go to the file first
  if (cache_.empty()) {
    // Sized at the first read: an array of at most kMinSlots blocks gets one slot per block (block i
    // in slot i, never evicted), in no more memory than the array's own size; a longer one an eighth
    // of its blocks, between kMinSlots and kSlots (a power of two).
    const std::uint64_t blocks = (size_ + (std::uint64_t(1) << kBlockBits) - 1) >> kBlockBits;
    if (blocks <= kMinSlots) {
      slot_mask_ = ~std::uint64_t(0);
      cache_.assign(std::size_t(size_), 0);
    } else {
      const std::size_t slots =
          std::clamp<std::size_t>(std::bit_floor(std::size_t(blocks / 8)), kMinSlots, kSlots);
      slot_mask_ = slots - 1;
      cache_.assign(slots << kBlockBits, 0);
    }
  }
  const std::size_t slot = std::size_t(block & slot_mask_);
  ++misses_;
  const std::uint64_t first = block << kBlockBits;
  const std::size_t n = std::size_t(std::min<std::uint64_t>(std::uint64_t(1) << kBlockBits, size_ - first));
  read_at(first, std::span(cache_).subspan(slot << kBlockBits, n));
  tags_[slot] = block;
  return slot;
}

}  // namespace skinbank
