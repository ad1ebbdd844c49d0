#pragma once
// A scan-sized array of 64-bit words that does not live in memory: it is kept in an unlinked
// temporary file (nothing is left behind when the process ends or dies), written and rewritten in
// sequential passes through a small buffer, and read at random through a direct-mapped block cache.
// Memory is bounded by the buffer (kBufferWords, while appending) and the cache (an eighth of the
// array, between kMinSlots and kSlots blocks), whatever the length; an array of at most kMinSlots
// blocks is cached whole, in as much memory as it takes.
//
// Its user is the out-of-core vertex clustering (vertex_clustering.h), whose per-vertex words
// (8 bytes per scan vertex) would otherwise be the one scan-sized allocation of `skinbank add`.
// Random reads there follow a scan's triangles, which refer to vertices in locally coherent runs, so
// a small cache serves nearly all of them (docs/design-notes.md, "Spilled words"). An incoherent file
// (triangles in random order) is still correct, only slower.
//
// The file is made in $TMPDIR (else /tmp) with O_TMPFILE, or with mkstemp and an immediate unlink.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <vector>

namespace skinbank {

class SpilledWords {
 public:
  //! Opens the temporary file. \throw Error naming the directory if it cannot be created.
  SpilledWords();
  ~SpilledWords();
  SpilledWords(const SpilledWords&) = delete;
  SpilledWords& operator=(const SpilledWords&) = delete;

  //! Appends one word (buffered). \throw Error on a failed write (e.g. the disk is full).
  void push_back(std::uint64_t word);
  std::uint64_t size() const { return size_; }

  //! Calls f(block) on every word in order, in blocks (read-only pass; flushes pending appends).
  void for_each(const std::function<void(std::span<const std::uint64_t>)>& f);
  //! Calls f(block) on every word in order and writes the block back (read-modify-write pass).
  void transform(const std::function<void(std::span<std::uint64_t>)>& f);
  //! Word i (i < size()), through the block cache.
  std::uint64_t operator[](std::uint64_t i) {
    const std::uint64_t block = i >> kBlockBits;
    std::size_t slot = std::size_t(block & slot_mask_);
    if (tags_[slot] != block) slot = load(block);
    return cache_[(slot << kBlockBits) | std::size_t(i & ((1u << kBlockBits) - 1))];
  }

  //! Cache misses since construction (for tests and benchmarks).
  std::uint64_t misses() const { return misses_; }

 private:
  static constexpr int kBlockBits = 10;                  // 1,024 words = 8 KiB per block
  static constexpr std::size_t kSlots = 512;             // 4 MiB of cache at most (see load)
  static constexpr std::size_t kMinSlots = 256;          // 2 MiB
  static constexpr std::size_t kBufferWords = 1u << 17;  // 1 MiB sequential buffer

  void flush();
  //! flush(), and the sequential buffer is freed: reads usually end the appends (the clustering's
  //! vertex phase), and a later push_back allocates it again.
  void end_appends();
  std::size_t load(std::uint64_t block);  // returns the block's slot
  void read_at(std::uint64_t first, std::span<std::uint64_t> out) const;
  void write_at(std::uint64_t first, std::span<const std::uint64_t> in) const;
  void io_at(std::uint64_t first, void* data, std::size_t bytes, bool write) const;  // the pread/pwrite loop
  //! One sequential pass over all words in blocks, each written back when write_back.
  void pass(const std::function<void(std::span<std::uint64_t>)>& f, bool write_back);
  [[noreturn]] void fail(const char* what) const;

  int fd_ = -1;
  std::filesystem::path dir_;
  std::uint64_t size_ = 0;     // words appended (in the file or in buffer_)
  std::uint64_t flushed_ = 0;  // words in the file
  std::vector<std::uint64_t> buffer_;
  std::vector<std::uint64_t> cache_;
  std::vector<std::uint64_t> tags_;
  std::uint64_t slot_mask_ = kSlots - 1;
  std::uint64_t misses_ = 0;
};

}  // namespace skinbank
