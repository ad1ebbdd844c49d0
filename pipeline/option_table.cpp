// The checks and texts of option descriptions (pipeline/option_table.h).
#include "pipeline/option_table.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>

namespace skinbank::pipeline {
namespace {

std::string number_text(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<long long>(v));
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string words(const std::vector<std::string>& items) {
  std::string s;
  for (std::size_t i = 0; i < items.size(); ++i)
    s += (i == 0 ? "" : i + 1 == items.size() ? " or " : ", ") + items[i];
  return s;
}

double as_number(const OptionValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return double(*i);
  return std::get<double>(v);
}

OptionValue check_range(const OptionSpec& spec, OptionValue v) {
  const double x = as_number(v);
  const bool below = spec.low_open ? !(x > spec.low) : !(x >= spec.low);
  if (below || !(x <= spec.high))
    throw OptionError(spec.name, "must be " + option_range_text(spec) + ", not " + option_text(v));
  return v;
}

}  // namespace

const char* option_kind_name(OptionKind k) {
  switch (k) {
    case OptionKind::Flag:
      return "flag";
    case OptionKind::Integer:
      return "integer";
    case OptionKind::Real:
      return "number";
    case OptionKind::Choice:
      return "choice";
    case OptionKind::Text:
      return "text";
    case OptionKind::List:
      return "list";
    case OptionKind::Path:
      return "file";
  }
  return "text";
}

std::string dashed(std::string_view name) {
  std::string s(name);
  std::replace(s.begin(), s.end(), '_', '-');
  return s;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

namespace detail {
std::string join_list(const std::vector<std::string>& items) {
  std::string s;
  for (const std::string& i : items) s += (s.empty() ? "" : ",") + i;
  return s;
}

std::vector<std::string> split_list_text(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}
}  // namespace detail

std::string option_text(const OptionValue& v) {
  struct Text {
    std::string operator()(std::monostate) const { return ""; }
    std::string operator()(bool b) const { return b ? "yes" : "no"; }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const { return number_text(d); }
    std::string operator()(const std::string& s) const { return s; }
  };
  return std::visit(Text{}, v);
}

std::string option_range_text(const OptionSpec& spec) {
  if (spec.kind == OptionKind::Choice) return words(spec.choices);
  if (spec.kind != OptionKind::Integer && spec.kind != OptionKind::Real) return "";
  const bool low = std::isfinite(spec.low), high = std::isfinite(spec.high);
  if (low && high) {
    if (spec.kind == OptionKind::Integer && spec.high - spec.low == 1)
      return number_text(spec.low) + " or " + number_text(spec.high);
    return (spec.low_open ? "above " + number_text(spec.low) + " up " : number_text(spec.low) + " ") + "to " +
           number_text(spec.high);
  }
  if (low) {
    if (spec.low == 0) return spec.low_open ? "positive" : "at least 0";
    return (spec.low_open ? "above " : "at least ") + number_text(spec.low);
  }
  if (high) return "at most " + number_text(spec.high);
  return spec.kind == OptionKind::Real ? "finite" : "";
}

OptionValue check_option(const OptionSpec& spec, OptionValue v) {
  if (std::holds_alternative<std::monostate>(v)) return v;
  const auto wrong_type = [&]() -> OptionValue {
    throw OptionError(spec.name, std::string("must be a ") + option_kind_name(spec.kind));
  };
  switch (spec.kind) {
    case OptionKind::Flag:
      if (!std::holds_alternative<bool>(v)) return wrong_type();
      return v;
    case OptionKind::Integer:
      if (!std::holds_alternative<std::int64_t>(v)) return wrong_type();
      return check_range(spec, v);
    case OptionKind::Real: {
      if (const auto* i = std::get_if<std::int64_t>(&v)) v = double(*i);
      const double* d = std::get_if<double>(&v);
      if (!d) return wrong_type();
      if (!std::isfinite(*d)) throw OptionError(spec.name, option_text(v) + " is not a finite number");
      return check_range(spec, v);
    }
    case OptionKind::Choice: {
      const std::string* s = std::get_if<std::string>(&v);
      if (!s) return wrong_type();
      if (std::find(spec.choices.begin(), spec.choices.end(), *s) == spec.choices.end())
        throw OptionError(spec.name, "must be " + words(spec.choices) + ", not '" + *s + "'");
      return v;
    }
    case OptionKind::Text:
    case OptionKind::List:
    case OptionKind::Path: {
      const std::string* s = std::get_if<std::string>(&v);
      if (!s) return wrong_type();
      if (spec.kind == OptionKind::Path && s->empty()) throw OptionError(spec.name, "the file name is empty");
      if (spec.check)
        if (const std::string problem = spec.check(*s); !problem.empty())
          throw OptionError(spec.name, problem);
      return v;
    }
  }
  return v;
}

OptionValue parse_option_text(const OptionSpec& spec, const std::string& text) {
  switch (spec.kind) {
    case OptionKind::Flag:
      if (text == "1" || text == "yes" || text == "true") return true;
      if (text == "0" || text == "no" || text == "false") return false;
      throw OptionError(spec.name, "'" + text + "' is not yes or no (1 or 0, true or false)");
    case OptionKind::Integer: {
      char* end = nullptr;
      errno = 0;
      const long long n = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || errno == ERANGE)
        throw OptionError(spec.name, "'" + text + "' is not a whole number");
      return check_option(spec, std::int64_t(n));
    }
    case OptionKind::Real: {
      char* end = nullptr;
      const double d = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0') throw OptionError(spec.name, "'" + text + "' is not a number");
      return check_option(spec, d);
    }
    default:
      return check_option(spec, text);
  }
}

std::string option_help(const OptionSpec& spec, const OptionValue& default_value) {
  std::vector<std::string> notes;
  if (!spec.unit.empty()) notes.push_back(spec.unit);
  if (!spec.default_text.empty())
    notes.push_back("default: " + spec.default_text);
  else if (spec.kind != OptionKind::Flag && !std::holds_alternative<std::monostate>(default_value) &&
           !option_text(default_value).empty())
    notes.push_back("default " + option_text(default_value));
  if (spec.kind == OptionKind::Integer || spec.kind == OptionKind::Real)
    if (const std::string range = option_range_text(spec); !range.empty() && range != "finite")
      notes.push_back(range);
  std::string s = spec.help;
  if (!notes.empty()) {
    s += " (";
    for (std::size_t i = 0; i < notes.size(); ++i) s += (i ? "; " : "") + notes[i];
    s += ")";
  }
  return s;
}

std::string nearest_name(std::string_view typed, const std::vector<std::string>& names) {
  std::string best;
  std::size_t best_distance = std::string::npos;
  for (const std::string& name : names) {
    // Levenshtein distance, one row at a time.
    std::vector<std::size_t> row(name.size() + 1);
    for (std::size_t j = 0; j <= name.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= typed.size(); ++i) {
      std::size_t diagonal = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= name.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (typed[i - 1] == name[j - 1] ? 0 : 1)});
        diagonal = up;
      }
    }
    if (row[name.size()] < best_distance) {
      best_distance = row[name.size()];
      best = name;
    }
  }
  const std::size_t longest = std::max(typed.size(), best.size());
  if (best.empty() || best_distance == 0 || 3 * best_distance > longest) return "";
  return best;
}

std::string format_number(double v, int precision) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

}  // namespace skinbank::pipeline
