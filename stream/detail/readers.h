#pragma once
// Internal: the format-specific readers behind MeshReader::open, plus small parsing helpers they share.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>

#include "stream/mesh_reader.h"

namespace skinbank::stream::detail {

std::unique_ptr<MeshReader> open_ply(const std::filesystem::path& path, const ReaderOptions& options);
std::unique_ptr<MeshReader> open_obj(const std::filesystem::path& path, const ReaderOptions& options);
std::unique_ptr<MeshReader> open_stl(const std::filesystem::path& path, const ReaderOptions& options);

//! Whole-token integer parse (no sign for unsigned types, no trailing characters).
template <class T>
inline bool parse_int(std::string_view s, T& value) {
  if (s.empty()) return false;
  const char* b = s.data();
  if (*b == '+') ++b;  // from_chars does not accept a leading '+'
  auto [p, ec] = std::from_chars(b, s.data() + s.size(), value);
  return ec == std::errc() && p == s.data() + s.size();
}

//! Whole-token floating-point parse; accepts "nan"/"inf" (callers reject them with their own message).
inline bool parse_double(std::string_view s, double& value) {
  if (s.empty()) return false;
  const char* b = s.data();
  if (*b == '+') ++b;
  auto [p, ec] = std::from_chars(b, s.data() + s.size(), value, std::chars_format::general);
  if (ec == std::errc::result_out_of_range && p == s.data() + s.size()) {
    // Overflow or underflow: strtod gives +-HUGE_VAL (rejected by callers as non-finite) or 0.
    value = std::strtod(std::string(s).c_str(), nullptr);
    return true;
  }
  return ec == std::errc() && p == s.data() + s.size();
}

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

//! Splits off the next blank-separated word of a line; empty at the end.
inline std::string_view next_word(std::string_view& rest) {
  std::size_t i = 0;
  while (i < rest.size() && is_blank(rest[i])) ++i;
  std::size_t j = i;
  while (j < rest.size() && !is_blank(rest[j])) ++j;
  std::string_view w = rest.substr(i, j - i);
  rest.remove_prefix(j);
  return w;
}

}  // namespace skinbank::stream::detail
