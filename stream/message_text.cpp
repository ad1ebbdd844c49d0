#include "stream/message_text.h"

#include <cstdio>

namespace skinbank::stream {
namespace {

//! Length of the valid UTF-8 sequence starting at s[i] (2 to 4), or 0.
std::size_t utf8_sequence(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  std::size_t n = 0;
  if (c >= 0xc2 && c <= 0xdf)
    n = 2;
  else if (c >= 0xe0 && c <= 0xef)
    n = 3;
  else if (c >= 0xf0 && c <= 0xf4)
    n = 4;
  if (n == 0 || i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k)
    if ((b(i + k) & 0xc0) != 0x80) return 0;
  // Overlong, surrogate and beyond-U+10FFFF forms.
  if (c == 0xe0 && b(i + 1) < 0xa0) return 0;
  if (c == 0xed && b(i + 1) > 0x9f) return 0;
  if (c == 0xf0 && b(i + 1) < 0x90) return 0;
  if (c == 0xf4 && b(i + 1) > 0x8f) return 0;
  return n;
}

std::string escaped(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += char(c);
      ++i;
    } else if (c == '\n') {
      out += "\\n";
      ++i;
    } else if (c == '\t') {
      out += "\\t";
      ++i;
    } else if (const std::size_t n = c >= 0x80 ? utf8_sequence(s, i) : 0; n > 0) {
      out.append(s.substr(i, n));
      i += n;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
      ++i;
    }
  }
  return out;
}

//! The largest prefix length <= n that does not end inside a UTF-8 sequence.
std::size_t char_boundary(std::string_view s, std::size_t n) {
  while (n > 0 && n < s.size() && (static_cast<unsigned char>(s[n]) & 0xc0) == 0x80) --n;
  return n;
}

}  // namespace

std::string printable_message(std::string_view text, std::size_t max_bytes) {
  // Only a bounded part of a huge text is escaped: the kept head and tail.
  const std::size_t head_bytes = max_bytes / 2, tail_bytes = max_bytes - head_bytes;
  if (text.size() <= max_bytes) {
    std::string out = escaped(text);
    if (out.size() <= max_bytes) return out;
    text = out;  // escaping made it longer: cut the escaped form
    const std::size_t head = char_boundary(text, head_bytes);
    const std::size_t tail = text.size() - char_boundary(text, text.size() - tail_bytes);
    return std::string(text.substr(0, head)) + " [... " + std::to_string(text.size() - head - tail) +
           " bytes cut ...] " + std::string(text.substr(text.size() - tail));
  }
  const std::size_t head = char_boundary(text, head_bytes);
  const std::size_t tail_start = char_boundary(text, text.size() - tail_bytes);
  std::string h = escaped(text.substr(0, head)), t = escaped(text.substr(tail_start));
  if (h.size() > head_bytes) h.resize(char_boundary(h, head_bytes));
  if (t.size() > tail_bytes) t = t.substr(char_boundary(t, t.size() - tail_bytes));
  return h + " [... " + std::to_string(tail_start - head) + " bytes cut ...] " + t;
}

}  // namespace skinbank::stream
