#pragma once
// JSON text from files and bank attributes, parsed with a nesting limit: nlohmann::json prints and
// compares nested values recursively, so a value nested a hundred thousand deep (in a damaged or
// hostile file) would overflow the stack long after parsing it succeeded. And numbers written into
// JSON, which has no NaN. Header-only; a target that includes it links nlohmann_json.
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <string_view>

#include "core/errors.h"

namespace skinbank {

//! `v`, or null where it is NaN or infinite (a figure not measured: JSON has no such numbers, and
//! nlohmann::json would print them as null without saying so).
inline nlohmann::json json_number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

//! Deepest nesting of arrays and objects accepted by parse_json.
inline constexpr int kMaxJsonDepth = 64;

namespace detail {
//! Thrown out of the parser's callback to stop at the first level beyond the limit.
struct JsonTooDeep {};
}  // namespace detail

//! Parses text as JSON. \throw FormatError "<source>: not JSON: ..." on a syntax error, or
//! "<source>: JSON nested deeper than <max_depth> levels".
inline nlohmann::json parse_json(std::string_view text, const std::string& source,
                                 int max_depth = kMaxJsonDepth) {
  const nlohmann::json::parser_callback_t limit = [max_depth](int depth, nlohmann::json::parse_event_t event,
                                                              nlohmann::json&) {
    if ((event == nlohmann::json::parse_event_t::object_start ||
         event == nlohmann::json::parse_event_t::array_start) &&
        depth >= max_depth)
      throw detail::JsonTooDeep{};
    return true;
  };
  try {
    return nlohmann::json::parse(text, limit);
  } catch (const detail::JsonTooDeep&) {
    throw FormatError(source, "JSON nested deeper than " + std::to_string(max_depth) + " levels");
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(source, std::string("not JSON: ") + e.what());
  }
}

}  // namespace skinbank
