#pragma once
// One description of an operation's options (after FFmpeg's AVOption tables): each option's name, type,
// unit, default, range, choices and one line of help, given once. The command line's flags and help,
// the Python keywords and docstrings, the manifest columns, the stored parameters and the validation
// are all made from it, so that every front end checks a value the same way and the library reports an
// option by its one name (each front end shows it in its own spelling: `--max-offset`, `max_offset=`).
#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "core/errors.h"

namespace skinbank::pipeline {

enum class OptionKind {
  Flag,     //!< yes or no
  Integer,  //!< a whole number within [low, high]
  Real,     //!< a finite number within the range
  Choice,   //!< one of `choices`
  Text,     //!< free text (checked by `check` when given)
  List,     //!< comma-separated names
  Path,     //!< a file
};
//! "flag", "integer", "number", "choice", "text", "list", "file".
const char* option_kind_name(OptionKind k);

//! Where an option is offered; every option is validated wherever its value comes from.
enum OptionUse : unsigned {
  kCommandLine = 1u,  //!< a flag of the command
  kPython = 2u,       //!< a keyword of the Python module
  kManifest = 4u,     //!< a column of the build / augment manifest
  kStored = 8u,       //!< a key of the subject's stored parameters (and of `info`)
  kFrontEnds = kCommandLine | kPython,
};

//! A value as it is set: absent (an optional option left unset), or typed. Text from a flag or a
//! manifest field is turned into one by parse_option_text.
using OptionValue = std::variant<std::monostate, bool, std::int64_t, double, std::string>;

//! A value an option does not accept. what() is "<name>: <problem>"; a front end shows problem()
//! after its own spelling of the option.
class OptionError : public InvalidInput {
 public:
  OptionError(std::string option, std::string problem)
      : InvalidInput(option + ": " + problem), option_(std::move(option)), problem_(std::move(problem)) {}
  const std::string& option() const { return option_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string option_, problem_;
};

struct OptionSpec {
  std::string name;  //!< the one name, lower case with '_' (a flag has '-' instead)
  OptionKind kind = OptionKind::Text;
  std::string help;  //!< one line, without the default or the range (those are added)
  std::string unit;  //!< what a number is measured in ("" for a count or a plain factor)
  double low = -std::numeric_limits<double>::infinity();
  double high = std::numeric_limits<double>::infinity();
  bool low_open = false;             //!< low itself is refused (e.g. "positive")
  std::vector<std::string> choices;  //!< Choice
  std::vector<std::string> aliases;  //!< older names, still accepted
  //! Said instead of the default value (an automatic default, e.g. "an eighth of the scan's triangles").
  std::string default_text;
  unsigned uses = kFrontEnds;
  std::string stored_as;    //!< the stored parameter's key when the bank has always spelled it otherwise
  bool reads_file = false;  //!< Path: a file the operation reads (a front end checks it exists)
  //! Extra check of a Text value; returns the problem ("" when it is fine).
  std::function<std::string(const std::string&)> check;
};

//! "max_offset" -> "max-offset".
std::string dashed(std::string_view name);

//! Turns text (a flag's argument, a manifest field) into the option's value and checks it (a Flag
//! reads 1/0, yes/no, true/false). \throw OptionError naming spec.name.
OptionValue parse_option_text(const OptionSpec& spec, const std::string& text);

//! Checks a typed value and brings it to the option's type (an integer given for a number becomes a
//! double): finiteness, range, choices, `check`. \throw OptionError naming spec.name.
OptionValue check_option(const OptionSpec& spec, OptionValue value);

//! The value as text ("" when absent; lists and choices as they are written).
std::string option_text(const OptionValue& v);

//! The range or the choices in words ("> 0", "0 to 4", "mm, cm or m"; "" when there is none).
std::string option_range_text(const OptionSpec& spec);

//! The help line of a front end: help, then unit, default and range, e.g. "Largest |d| (relative to
//! the domain diagonal; default 0.02; > 0)".
std::string option_help(const OptionSpec& spec, const OptionValue& default_value);

//! The name among `names` nearest to `typed` by edit distance, when it is a plausible typo (at most a
//! third of its letters differ); "" otherwise.
std::string nearest_name(std::string_view typed, const std::vector<std::string>& names);

//! One option of an options struct O: its description and how its value is set and read.
template <class O>
struct Option {
  OptionSpec spec;
  std::function<void(O&, const OptionValue&)> set;  //!< with a value check_option accepted
  std::function<OptionValue(const O&)> get;
};

//! The options of one operation, in the order its help lists them.
template <class O>
class OptionTable {
 public:
  std::vector<Option<O>> options;

  //! By name or alias (a '-' counts as '_'); nullptr when there is none.
  const Option<O>* find(std::string_view name) const {
    std::string n(name);
    for (char& c : n)
      if (c == '-') c = '_';
    for (const Option<O>& o : options) {
      if (o.spec.name == n) return &o;
      for (const std::string& a : o.spec.aliases)
        if (a == n) return &o;
    }
    return nullptr;
  }
  //! Names of the options offered where `use` says.
  std::vector<std::string> names(unsigned use) const {
    std::vector<std::string> out;
    for (const Option<O>& o : options)
      if (o.spec.uses & use) out.push_back(o.spec.name);
    return out;
  }
  //! Sets option `name` from text. \throw OptionError (bad value), InvalidInput (unknown name).
  void set_text(O& o, std::string_view name, const std::string& text) const {
    const Option<O>& opt = at(name);
    opt.set(o, parse_option_text(opt.spec, text));
  }
  //! Sets option `name` from a typed value. \throw OptionError, InvalidInput.
  void set_value(O& o, std::string_view name, OptionValue v) const {
    const Option<O>& opt = at(name);
    opt.set(o, check_option(opt.spec, std::move(v)));
  }
  //! Checks every option's value in o as it would be checked when given (an option left at its
  //! default passes: the defaults are valid, and some mean "automatic"). \throw OptionError.
  void validate(const O& o) const {
    const O defaults{};
    for (const Option<O>& opt : options) {
      const OptionValue v = opt.get(o);
      if (v != opt.get(defaults)) check_option(opt.spec, v);
    }
  }
  //! The default value of each option (from a default-constructed O).
  OptionValue default_value(const Option<O>& opt) const { return opt.get(O{}); }
  //! Every option marked kStored whose value is set, under its stored key.
  void store(const O& o, nlohmann::json& parameters) const {
    for (const Option<O>& opt : options) {
      if (!(opt.spec.uses & kStored)) continue;
      const std::string& key = opt.spec.stored_as.empty() ? opt.spec.name : opt.spec.stored_as;
      std::visit(
          [&](const auto& v) {
            if constexpr (!std::is_same_v<std::decay_t<decltype(v)>, std::monostate>) parameters[key] = v;
          },
          opt.get(o));
    }
  }

 private:
  const Option<O>& at(std::string_view name) const {
    if (const Option<O>* opt = find(name)) return *opt;
    const std::string near = nearest_name(name, names(~0u));
    throw InvalidInput("unknown option '" + std::string(name) + "'" +
                       (near.empty() ? std::string() : " (did you mean '" + near + "'?)"));
  }
};

//! Splits "a,b,c" into ids (empty entries dropped).
std::vector<std::string> split_list(const std::string& text);

namespace detail {
template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

std::string join_list(const std::vector<std::string>& items);
std::vector<std::string> split_list_text(const std::string& text);

template <class T>
OptionValue to_value(const T& v) {
  if constexpr (is_optional<T>::value) {
    if (!v) return std::monostate{};
    return to_value(*v);
  } else if constexpr (std::is_same_v<T, bool>) {
    return v;
  } else if constexpr (std::is_integral_v<T>) {
    return std::int64_t(v);
  } else if constexpr (std::is_floating_point_v<T>) {
    return double(v);
  } else if constexpr (std::is_same_v<T, std::filesystem::path>) {
    return v.string();
  } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
    return join_list(v);
  } else {
    return std::string(v);
  }
}

template <class T>
void from_value(T& out, const OptionValue& v) {
  if constexpr (is_optional<T>::value) {
    if (std::holds_alternative<std::monostate>(v)) {
      out.reset();
    } else {
      typename T::value_type inner{};
      from_value(inner, v);
      out = std::move(inner);
    }
  } else if constexpr (std::is_same_v<T, bool>) {
    out = std::get<bool>(v);
  } else if constexpr (std::is_integral_v<T>) {
    out = T(std::get<std::int64_t>(v));
  } else if constexpr (std::is_floating_point_v<T>) {
    out = T(std::get<double>(v));
  } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
    out = split_list_text(std::get<std::string>(v));
  } else {
    out = T(std::get<std::string>(v));
  }
}
}  // namespace detail

//! An option bound to a field of O: `field(o)` returns a reference to it (bool, a number, a string, a
//! path, a list of names, or an optional of one of these).
template <class O, class Field>
Option<O> bind(OptionSpec spec, Field field) {
  Option<O> opt;
  opt.spec = std::move(spec);
  opt.set = [field](O& o, const OptionValue& v) { detail::from_value(field(o), v); };
  // The accessor is written once for a mutable O; reading through it does not change o.
  opt.get = [field](const O& o) { return detail::to_value(field(const_cast<O&>(o))); };
  return opt;
}

//! An option bound to an enum field of O, named by `names` (the choices, in the order of the help).
template <class O, class E, class Field>
Option<O> bind_choice(OptionSpec spec, Field field, std::vector<std::pair<E, std::string>> names) {
  spec.kind = OptionKind::Choice;
  spec.choices.clear();
  for (const auto& n : names) spec.choices.push_back(n.second);
  Option<O> opt;
  opt.spec = std::move(spec);
  opt.set = [field, names](O& o, const OptionValue& v) {
    for (const auto& [e, n] : names)
      if (n == std::get<std::string>(v)) field(o) = e;
  };
  opt.get = [field, names](const O& o) -> OptionValue {
    for (const auto& [e, n] : names)
      if (e == field(const_cast<O&>(o))) return n;
    return std::monostate{};
  };
  return opt;
}

//! The options of table `inner` (over I) as options of O, reached through `part` (O's member of type I).
template <class O, class I>
void append_options(std::vector<Option<O>>& out, const OptionTable<I>& inner, I O::*part) {
  for (const Option<I>& opt : inner.options) {
    Option<O> o;
    o.spec = opt.spec;
    o.set = [part, set = opt.set](O& x, const OptionValue& v) { set(x.*part, v); };
    o.get = [part, get = opt.get](const O& x) { return get(x.*part); };
    out.push_back(std::move(o));
  }
}

}  // namespace skinbank::pipeline
