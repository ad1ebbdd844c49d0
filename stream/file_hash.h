#pragma once
// Content hashes of input files (recorded in the skin bank so a subject can be traced to its scan):
// XXH3-64 of the file's bytes, written "xxh3-64:<16 lowercase hex digits>".
#include <atomic>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <span>
#include <string>

namespace skinbank::stream {

//! Hash of the whole file, read in 256 KiB blocks. A caller running it alongside other work passes
//! `cancel`: once it is set the hash stops at the next block (and throws), so an error elsewhere
//! never waits for the rest of a large file.
//! \throw FormatError naming the file when it cannot be opened or read, when it is not a regular
//!        file (a FIFO or a device never ends; it is refused without reading), or when cancelled.
std::string hash_file(const std::filesystem::path& path, const std::atomic<bool>* cancel = nullptr);

//! The same hash for callers that already read the bytes (e.g. while parsing): update() with
//! consecutive pieces; digest() may be called at any time and does not end the stream.
class StreamingHasher {
 public:
  StreamingHasher();
  ~StreamingHasher();
  StreamingHasher(const StreamingHasher&) = delete;
  StreamingHasher& operator=(const StreamingHasher&) = delete;
  StreamingHasher(StreamingHasher&&) noexcept;
  StreamingHasher& operator=(StreamingHasher&&) noexcept;

  void update(std::span<const std::byte> bytes);
  std::string digest() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace skinbank::stream
