#include "stream/detail/byte_source.h"

#include <cstring>

#include "core/errors.h"

namespace skinbank::stream::detail {

ByteSource::ByteSource(const std::filesystem::path& path, std::size_t buffer_size)
    : file_(path.string()),
      buffer_(std::make_unique_for_overwrite<std::byte[]>(buffer_size)),
      capacity_(buffer_size) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw FormatError(file_, "not a readable regular file");
  size_ = std::filesystem::file_size(path, ec);
  if (ec) throw FormatError(file_, "cannot determine file size: " + ec.message());
  fp_ = std::fopen(file_.c_str(), "rb");
  if (!fp_) throw FormatError(file_, std::string("cannot open: ") + std::strerror(errno));
  std::setvbuf(fp_, nullptr, _IONBF, 0);  // our own buffer is the only one
  pos_ = end_ = buffer_.get();
}

ByteSource::~ByteSource() {
  if (fp_) std::fclose(fp_);
}

void ByteSource::seek(std::uint64_t offset, std::uint64_t line) {
  if (offset > size_) offset = size_;
  line_ = line;
  // Stay inside the buffer when possible (rewinds to a header end are common).
  const std::uint64_t begin_offset = buffer_end_offset_ - std::uint64_t(end_ - buffer_.get());
  if (offset >= begin_offset && offset <= buffer_end_offset_) {
    pos_ = buffer_.get() + (offset - begin_offset);
    return;
  }
  if (fseeko(fp_, static_cast<off_t>(offset), SEEK_SET) != 0)
    throw FormatError(file_, FormatError::Unit::Byte, offset, "seek failed");
  buffer_end_offset_ = offset;
  pos_ = end_ = buffer_.get();
}

bool ByteSource::refill(std::size_t n) {
  if (n > capacity_) return false;
  const std::size_t kept = std::size_t(end_ - pos_);
  if (kept > 0 && pos_ != buffer_.get()) std::memmove(buffer_.get(), pos_, kept);
  pos_ = buffer_.get();
  end_ = pos_ + kept;
  while (std::size_t(end_ - pos_) < n) {
    const std::size_t want = capacity_ - std::size_t(end_ - buffer_.get());
    const std::size_t got = std::fread(end_, 1, want, fp_);
    end_ += got;
    buffer_end_offset_ += got;
    if (got == 0) {
      if (std::ferror(fp_))
        throw FormatError(file_, FormatError::Unit::Byte, buffer_end_offset_, "read error");
      return false;
    }
  }
  return true;
}

bool ByteSource::read(void* dst, std::size_t n) {
  auto* out = static_cast<std::byte*>(dst);
  while (n > 0) {
    if (pos_ == end_ && !refill(1)) return false;
    const std::size_t k = std::min(n, std::size_t(end_ - pos_));
    std::memcpy(out, pos_, k);
    pos_ += k;
    out += k;
    n -= k;
  }
  return true;
}

bool ByteSource::skip(std::uint64_t n) {
  const std::uint64_t here = tell();
  if (n > size_ - here) return false;
  if (n <= std::uint64_t(end_ - pos_)) {
    pos_ += n;
    return true;
  }
  seek(here + n, line_);
  return true;
}

ByteSource::LineStatus ByteSource::read_line(std::string_view& line) {
  std::size_t scanned = 0;
  for (;;) {
    const std::size_t avail = std::size_t(end_ - pos_);
    if (const void* nl = std::memchr(pos_ + scanned, '\n', avail - scanned)) {
      const auto* begin = reinterpret_cast<const char*>(pos_);
      std::size_t len = std::size_t(static_cast<const std::byte*>(nl) - pos_);
      pos_ += len + 1;
      ++line_;
      if (len > 0 && begin[len - 1] == '\r') --len;
      line = std::string_view(begin, len);
      return LineStatus::Ok;
    }
    scanned = avail;
    if (avail == capacity_) return LineStatus::TooLong;
    if (!refill(avail + 1)) {
      // Last line without a newline (or nothing left).
      const std::size_t left = std::size_t(end_ - pos_);
      if (left == 0) return LineStatus::End;
      const auto* begin = reinterpret_cast<const char*>(pos_);
      std::size_t len = left;
      pos_ = end_;
      ++line_;  // so that line() - 1 is always the line just returned
      if (begin[len - 1] == '\r') --len;
      line = std::string_view(begin, len);
      return LineStatus::Ok;
    }
  }
}

namespace {
inline bool is_space(std::byte b) {
  const auto c = static_cast<unsigned char>(b);
  return c == ' ' || c == '\n' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}
}  // namespace

ByteSource::LineStatus ByteSource::token(std::string_view& tok) {
  // Skip whitespace.
  for (;;) {
    if (pos_ == end_ && !refill(1)) return LineStatus::End;
    if (!is_space(*pos_)) break;
    if (*pos_ == std::byte('\n')) ++line_;
    ++pos_;
  }
  std::size_t len = 0;
  for (;;) {
    while (pos_ + len < end_ && !is_space(pos_[len])) ++len;
    if (pos_ + len < end_) break;  // stopped at whitespace
    if (len == capacity_) return LineStatus::TooLong;
    if (!refill(len + 1)) break;  // the token ends at the end of the file
  }
  tok = std::string_view(reinterpret_cast<const char*>(pos_), len);
  pos_ += len;
  return LineStatus::Ok;
}

}  // namespace skinbank::stream::detail
