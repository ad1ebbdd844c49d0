#pragma once
// Internal: a read-only file seen through one fixed-size buffer (1 MiB by default), so a reader's
// memory never depends on the file's size. Binary readers ask for short contiguous runs of bytes
// (peek/skip); text readers ask for lines or whitespace-separated tokens. Nothing here throws for a
// short file: callers see nullptr/false and report the FormatError with their own context.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace skinbank::stream::detail {

class ByteSource {
 public:
  static constexpr std::size_t kDefaultBuffer = std::size_t(1)
                                                << 18;  // 256 KiB: a few of these are open at once

  //! \throw FormatError (file) when the file cannot be opened or its size cannot be determined.
  explicit ByteSource(const std::filesystem::path& path, std::size_t buffer_size = kDefaultBuffer);
  ~ByteSource();
  ByteSource(const ByteSource&) = delete;
  ByteSource& operator=(const ByteSource&) = delete;

  const std::string& file() const { return file_; }
  std::uint64_t size() const { return size_; }
  //! Offset of the next unread byte.
  std::uint64_t tell() const { return buffer_end_offset_ - (end_ - pos_); }
  std::uint64_t remaining() const { return size_ - tell(); }
  //! 1-based line of the next unread byte, counted by read_line() and token() (and by seek()'s caller).
  std::uint64_t line() const { return line_; }
  std::size_t buffer_size() const { return capacity_; }

  //! Moves to offset (<= size()); `line` is what line() reports there.
  void seek(std::uint64_t offset, std::uint64_t line = 1);

  //! n (<= buffer_size()) contiguous bytes at the current position without consuming them, or
  //! nullptr when fewer than n bytes are left in the file.
  const std::byte* peek(std::size_t n) {
    if (std::size_t(end_ - pos_) >= n) return pos_;
    return refill(n) ? pos_ : nullptr;
  }
  //! Consumes n bytes that peek() returned.
  void consume(std::size_t n) { pos_ += n; }
  //! Copies n bytes (any n) out; false (position unspecified) when the file ends first.
  bool read(void* dst, std::size_t n);
  //! Skips n bytes; false when that passes the end of the file.
  bool skip(std::uint64_t n);

  //! The next byte, or -1 at the end of the file.
  int get() {
    if (pos_ == end_ && !refill(1)) return -1;
    return static_cast<unsigned char>(*pos_++);
  }

  enum class LineStatus { Ok, End, TooLong };
  //! The next line without its '\n' (and a trailing '\r'); valid until the next call. A last line
  //! without '\n' is returned too. TooLong when a line does not fit in the buffer.
  LineStatus read_line(std::string_view& line);

  //! The next whitespace-separated token (valid until the next call), counting newlines.
  //! End at the end of the file, TooLong when a token does not fit in the buffer.
  LineStatus token(std::string_view& tok);

 private:
  //! Moves the unread bytes to the front and reads more until at least n are buffered or the file
  //! ends; returns whether n bytes are available.
  bool refill(std::size_t n);

  std::string file_;
  std::FILE* fp_ = nullptr;
  std::uint64_t size_ = 0;
  std::unique_ptr<std::byte[]> buffer_;  //!< uninitialised: every byte is read before use
  std::size_t capacity_ = 0;
  std::byte* pos_ = nullptr;
  std::byte* end_ = nullptr;
  std::uint64_t buffer_end_offset_ = 0;  //!< file offset of end_
  std::uint64_t line_ = 1;
};

}  // namespace skinbank::stream::detail
