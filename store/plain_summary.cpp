#include "store/detail/plain_summary.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace skinbank::store::detail {
namespace {

// A reader of JSON's plain subset: strings of printable ASCII with the short escapes, numbers in
// JSON's grammar, true, false, null and arrays of numbers. Every function returns false at anything
// else, and the caller gives up.
class Plain {
 public:
  explicit Plain(std::string_view text) : s_(text) {}

  bool eat(char c) {
    skip_space();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  bool at_end() {
    skip_space();
    return i_ == s_.size();
  }

  bool string(std::string& out) {
    if (!eat('"')) return false;
    out.clear();
    while (i_ < s_.size()) {
      // The run of plain characters up to a quote, a backslash or a byte outside printable ASCII.
      std::size_t j = i_;
      while (j < s_.size() && s_[j] != '"' && s_[j] != '\\' && s_[j] >= 0x20 && s_[j] < 0x7F) ++j;
      out.append(s_, i_, j - i_);
      i_ = j;
      if (i_ == s_.size()) return false;
      const char c = s_[i_++];
      if (c == '"') return true;
      if (c != '\\' || i_ == s_.size()) return false;  // a control character, DEL or a non-ASCII byte
      switch (s_[i_++]) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case '/':
          out += '/';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        default:
          return false;  // \u and anything else
      }
    }
    return false;
  }

  //! A number token in JSON's grammar: -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?
  bool number_token(std::string_view& token, bool& integer) {
    skip_space();
    const std::size_t start = i_;
    if (i_ < s_.size() && s_[i_] == '-') ++i_;
    if (i_ < s_.size() && s_[i_] == '0')
      ++i_;
    else if (!digits())
      return false;
    integer = true;
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      if (!digits()) return false;
      integer = false;
    }
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      ++i_;
      if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) ++i_;
      if (!digits()) return false;
      integer = false;
    }
    token = s_.substr(start, i_ - start);
    return true;
  }

  //! A non-negative integer that fits `limit`.
  bool unsigned_integer(std::uint64_t& out, std::uint64_t limit) {
    std::string_view token;
    bool integer = false;
    if (!number_token(token, integer) || !integer || token[0] == '-') return false;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
    return ec == std::errc() && end == token.data() + token.size() && out <= limit;
  }

  //! A number as nlohmann::json's get<double>() gives it: an integer that fits 64 bits converted
  //! from that integer (so "-0" is 0), any other the nearest double (as strtod gives it); a finite
  //! one. Or null as NaN.
  bool real(double& out, bool null_allowed) {
    if (null_allowed && word("null")) {
      out = NAN;
      return true;
    }
    std::string_view token;
    bool integer = false;
    if (!number_token(token, integer)) return false;
    const char* first = token.data();
    const char* last = token.data() + token.size();
    if (integer) {
      if (token[0] == '-') {
        std::int64_t v = 0;
        if (const auto [end, ec] = std::from_chars(first, last, v); ec == std::errc() && end == last)
          return out = double(v), true;
      } else {
        std::uint64_t v = 0;
        if (const auto [end, ec] = std::from_chars(first, last, v); ec == std::errc() && end == last)
          return out = double(v), true;
      }
    }
    const auto [end, ec] = std::from_chars(first, last, out);
    return ec == std::errc() && end == last && std::isfinite(out);
  }

  bool boolean(bool& out) {
    if (word("true")) return out = true, true;
    if (word("false")) return out = false, true;
    return false;
  }

  template <std::size_t N>
  bool reals(std::array<double, N>& out) {
    if (!eat('[')) return false;
    for (std::size_t k = 0; k < N; ++k)
      if ((k > 0 && !eat(',')) || !real(out[k], false)) return false;
    return eat(']');
  }

 private:
  void skip_space() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  bool digits() {
    const std::size_t start = i_;
    while (i_ < s_.size() && s_[i_] >= '0' && s_[i_] <= '9') ++i_;
    return i_ > start;
  }
  bool word(std::string_view w) {
    skip_space();
    if (s_.substr(i_, w.size()) != w) return false;
    i_ += w.size();
    return true;
  }

  std::string_view s_;
  std::size_t i_ = 0;
};

}  // namespace

std::optional<SubjectInfo> parse_plain_summary(std::string_view text) {
  SubjectInfo info;
  Plain p(text);
  constexpr std::uint64_t kU64 = std::numeric_limits<std::uint64_t>::max();
  constexpr std::uint64_t kU32 = std::numeric_limits<std::uint32_t>::max();
  // The fields summary_text() writes, each once.
  const auto value = [&](std::string_view key) -> int {  // the field's number, or -1: not read here
    std::uint64_t u = 0;
    const auto u32 = [&](std::uint32_t& out) {
      return p.unsigned_integer(u, kU32) ? (out = std::uint32_t(u), true) : false;
    };
    if (key == "id") return p.string(info.id) ? 0 : -1;
    if (key == "source_file") return p.string(info.source_file) ? 1 : -1;
    if (key == "source_hash") return p.string(info.source_hash) ? 2 : -1;
    if (key == "vertex_count") return p.unsigned_integer(info.vertex_count, kU64) ? 3 : -1;
    if (key == "triangle_count") return p.unsigned_integer(info.triangle_count, kU64) ? 4 : -1;
    if (key == "mapped_count") return p.unsigned_integer(info.mapped_count, kU64) ? 5 : -1;
    if (key == "covered_count") return p.unsigned_integer(info.covered_count, kU64) ? 6 : -1;
    if (key == "base_loop_levels") return u32(info.base_loop_levels) ? 7 : -1;
    if (key == "domain_levels") return u32(info.domain_levels) ? 8 : -1;
    if (key == "fit_rms") return p.real(info.fit_rms, true) ? 9 : -1;
    if (key == "fit_max") return p.real(info.fit_max, true) ? 10 : -1;
    if (key == "parameters") return p.string(info.parameters_json) ? 11 : -1;
    if (key == "tool_version") return p.string(info.tool_version) ? 12 : -1;
    if (key == "created_utc") return p.string(info.created_utc) ? 13 : -1;
    if (key == "to_scan_scale") return p.real(info.to_scan.scale, true) ? 14 : -1;
    if (key == "to_scan_rotation") return p.reals(info.to_scan.rotation) ? 15 : -1;
    if (key == "to_scan_translation") return p.reals(info.to_scan.translation) ? 16 : -1;
    if (key == "fit_quality") return p.real(info.fit_quality, true) ? 17 : -1;
    if (key == "fit_coverage") return p.real(info.fit_coverage, true) ? 18 : -1;
    if (key == "landmark_residual") return p.real(info.landmark_residual, true) ? 19 : -1;
    if (key == "detection_score") return p.real(info.detection_score, true) ? 20 : -1;
    if (key == "landmark_method") return p.string(info.landmark_method) ? 21 : -1;
    if (key == "forced") return p.boolean(info.forced) ? 22 : -1;
    if (key == "texture_file") return p.string(info.texture_file) ? 23 : -1;
    if (key == "texture_source") return p.string(info.texture_source) ? 24 : -1;
    if (key == "texture_hash") return p.string(info.texture_hash) ? 25 : -1;
    return -1;
  };
  constexpr int kFields = 26;
  std::uint32_t seen = 0;
  if (!p.eat('{')) return std::nullopt;
  std::string key;
  for (int n = 0; n < kFields; ++n) {
    if ((n > 0 && !p.eat(',')) || !p.string(key) || !p.eat(':')) return std::nullopt;
    const int field = value(key);
    if (field < 0 || (seen & (1u << field))) return std::nullopt;
    seen |= 1u << field;
  }
  if (!p.eat('}') || !p.at_end() || seen != (1u << kFields) - 1) return std::nullopt;
  if (info.mapped_count > info.vertex_count || info.covered_count > info.vertex_count) return std::nullopt;
  return info;
}

}  // namespace skinbank::store::detail
