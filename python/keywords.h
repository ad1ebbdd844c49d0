#pragma once
// Keyword arguments of the Python module, made from an operation's one description of its options
// (pipeline/option_table.h): a keyword's value is checked as the command line checks a flag's, and an
// operation's docstring lists its keywords with their types, units, defaults and ranges.
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/option_table.h"

namespace skinbank::python {

namespace py = pybind11;

//! A keyword's value as the option it sets is typed; a value of another Python type is refused naming
//! the option (bool is not taken for a number, nor a number for a bool).
inline pipeline::OptionValue keyword_value(const pipeline::OptionSpec& spec, const py::handle& v) {
  const std::string type = py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>();
  const bool is_bool = py::isinstance<py::bool_>(v), is_int = py::isinstance<py::int_>(v) && !is_bool;
  const auto refuse = [&](const char* expected) -> pipeline::OptionValue {
    throw pipeline::OptionError(spec.name, std::string("must be ") + expected + ", not " + type);
  };
  const py::object path_like = py::module_::import("os").attr("PathLike");
  switch (spec.kind) {
    case pipeline::OptionKind::Flag:
      return is_bool ? pipeline::OptionValue(v.cast<bool>()) : refuse("True or False");
    case pipeline::OptionKind::Integer:
      if (!is_int) return refuse("an int");
      try {
        return v.cast<std::int64_t>();
      } catch (const py::cast_error&) {
        return refuse("an int of at most 64 bits");
      }
    case pipeline::OptionKind::Real:
      if (is_int) return double(v.cast<py::int_>().cast<double>());
      return py::isinstance<py::float_>(v) ? pipeline::OptionValue(v.cast<double>()) : refuse("a number");
    case pipeline::OptionKind::Path:
      if (py::isinstance(v, path_like))
        return py::str(py::module_::import("os").attr("fspath")(v)).cast<std::string>();
      return py::isinstance<py::str>(v) ? pipeline::OptionValue(v.cast<std::string>())
                                        : refuse("a str or a path");
    case pipeline::OptionKind::List:
      if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
        std::string joined;
        for (const py::handle item : v) {
          if (!py::isinstance<py::str>(item)) return refuse("a str or a list of str");
          joined += (joined.empty() ? "" : ",") + item.cast<std::string>();
        }
        return joined;
      }
      return py::isinstance<py::str>(v) ? pipeline::OptionValue(v.cast<std::string>())
                                        : refuse("a str or a list of str");
    default:
      if (py::isinstance<py::dict>(v)) {  // region=weight pairs; repr keeps every digit of a float
        std::string joined;
        for (const auto& [key, value] : v.cast<py::dict>())
          joined += (joined.empty() ? "" : ",") + py::str(key).cast<std::string>() + "=" +
                    py::repr(value).cast<std::string>();
        return joined;
      }
      if (py::isinstance(v, path_like) && spec.kind == pipeline::OptionKind::Text)
        return py::str(py::module_::import("os").attr("fspath")(v)).cast<std::string>();
      return py::isinstance<py::str>(v) ? pipeline::OptionValue(v.cast<std::string>()) : refuse("a str");
  }
}

//! Keyword arguments applied through an operation's option table, checked as the command line checks
//! its flags. None leaves an option at its default. The names in `positional` are the operation's
//! arguments, not keywords. \throw InvalidInput naming an unknown keyword; OptionError for a bad value.
template <class O>
void apply_keywords(const pipeline::OptionTable<O>& table, O& o, const py::kwargs& keywords,
                    const std::string& operation, const std::vector<std::string>& positional = {}) {
  for (const auto& [key, value] : keywords) {
    const std::string name = py::cast<std::string>(key);
    const pipeline::Option<O>* opt = table.find(name);
    const bool taken =
        opt && std::find(positional.begin(), positional.end(), opt->spec.name) != positional.end();
    if (!opt || taken || !(opt->spec.uses & pipeline::kPython) || name.find('-') != std::string::npos) {
      std::vector<std::string> names;
      for (const std::string& n : table.names(pipeline::kPython))
        if (std::find(positional.begin(), positional.end(), n) == positional.end()) names.push_back(n);
      const std::string near = taken ? std::string() : pipeline::nearest_name(name, names);
      throw InvalidInput(operation + ": unknown option '" + name + "'" +
                         (taken ? " (it is an argument)" : "") +
                         (near.empty() ? "" : " (did you mean '" + near + "'?)"));
    }
    if (value.is_none()) continue;
    opt->set(o, pipeline::check_option(opt->spec, keyword_value(opt->spec, value)));
  }
}

//! The keywords of `keywords` that `table` offers to Python, moved into a kwargs of their own: for an
//! operation whose keywords belong to two tables.
template <class O>
py::kwargs take_keywords(const pipeline::OptionTable<O>& table, py::kwargs& keywords) {
  py::kwargs taken;
  for (const auto& [key, value] : keywords) {
    const pipeline::Option<O>* opt = table.find(py::cast<std::string>(key));
    if (opt && (opt->spec.uses & pipeline::kPython)) taken[key] = value;
  }
  for (const auto& [key, value] : taken) {
    (void)value;
    PyDict_DelItem(keywords.ptr(), key.ptr());
  }
  return taken;
}

//! One docstring line per keyword of `table` (those in `skip` left out).
template <class O>
std::string keyword_lines(const pipeline::OptionTable<O>& table, const std::vector<std::string>& skip = {}) {
  std::string doc;
  for (const pipeline::Option<O>& opt : table.options) {
    if (!(opt.spec.uses & pipeline::kPython)) continue;
    if (std::find(skip.begin(), skip.end(), opt.spec.name) != skip.end()) continue;
    doc += "  " + opt.spec.name + " (" + pipeline::option_kind_name(opt.spec.kind);
    if (const std::string range = pipeline::option_range_text(opt.spec); !range.empty()) doc += ", " + range;
    doc += "): " + pipeline::option_help(opt.spec, table.default_value(opt)) + "\n";
  }
  return doc;
}

//! The docstring of an operation: its summary, then one line per keyword from the option table.
template <class O>
std::string keyword_doc(const std::string& summary, const pipeline::OptionTable<O>& table,
                        const std::vector<std::string>& skip = {}) {
  return summary + "\n\nKeyword options:\n" + keyword_lines(table, skip);
}

}  // namespace skinbank::python
