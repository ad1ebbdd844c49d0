#include "python/errors.h"

#include <filesystem>
#include <new>
#include <string>

#include "core/errors.h"
#include "pipeline/option_table.h"

namespace skinbank::python {
namespace {

struct Classes {
  py::object error, invalid_input, option_error, fit_refused, format_error, store_error, solver_error;
};

// The classes live as long as the interpreter: they are the module's attributes.
Classes* classes = nullptr;

void raise(const py::object& type, const std::string& message, const char* attribute = nullptr,
           const std::string& value = {}) {
  py::object e = type(message);
  if (attribute) e.attr(attribute) = value;
  PyErr_SetObject(type.ptr(), e.ptr());
}

void translate(std::exception_ptr p) {
  if (!p || !classes) return;
  const Classes& c = *classes;
  try {
    std::rethrow_exception(p);
  } catch (const py::builtin_exception&) {
    throw;  // pybind11's own (a wrong argument type): its translator raises them
  } catch (const py::error_already_set&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;  // MemoryError
  } catch (const pipeline::OptionError& e) {
    raise(c.option_error, e.what(), "option", e.option());
  } catch (const FitRefused& e) {
    raise(c.fit_refused, e.what());
  } catch (const InvalidInput& e) {
    raise(c.invalid_input, e.what());
  } catch (const FormatError& e) {
    raise(c.format_error, e.what(), "file", e.file());
  } catch (const StoreError& e) {
    raise(c.store_error, e.what());
  } catch (const SolverError& e) {
    raise(c.solver_error, e.what());
  } catch (const Error& e) {
    raise(c.error, e.what());
  } catch (const std::filesystem::filesystem_error& e) {  // a file system call of the library
    raise(c.error, e.what());
  } catch (const std::exception& e) {
    raise(c.error, e.what());
  }
}

py::object define(py::module_& m, const char* name, const py::object& base, const char* doc) {
  py::object type = py::reinterpret_steal<py::object>(
      PyErr_NewExceptionWithDoc((std::string("skinbank.") + name).c_str(), doc, base.ptr(), nullptr));
  if (!type) throw py::error_already_set();
  m.attr(name) = type;
  return type;
}

}  // namespace

void define_errors(py::module_& m) {
  auto* c = new Classes;
  c->error = define(m, "Error", py::reinterpret_borrow<py::object>(PyExc_RuntimeError),
                    "Base of every error skinbank raises; str() is a complete sentence naming the input");
  c->invalid_input = define(m, "InvalidInput", c->error,
                            "An argument breaks a precondition: a bad option, wrong counts, NaN, an output "
                            "that would overwrite an input");
  c->option_error = define(m, "OptionError", c->invalid_input,
                           "A keyword's value the option refuses (the command line's usage error); "
                           "`option` is its name");
  c->fit_refused = define(m, "FitRefused", c->invalid_input,
                          "A scan the fit refuses: no face found, or the fit failed its quality check; "
                          "give its landmarks (landmarks=) or force=True");
  c->format_error = define(m, "FormatError", c->error,
                           "A file is malformed or cannot be read or written; `file` is its path");
  c->store_error = define(m, "StoreError", c->error,
                          "The bank cannot be opened, read or written: a missing subject, damage, a lock");
  c->solver_error = define(m, "SolverError", c->error, "A numerical method failed (a singular system)");
  classes = c;
  py::register_exception_translator(&translate);
}

void raise_errors_of_skinbank() {
  const py::module_ m = py::module_::import("skinbank");
  auto* c =
      new Classes{m.attr("Error"),       m.attr("InvalidInput"), m.attr("OptionError"), m.attr("FitRefused"),
                  m.attr("FormatError"), m.attr("StoreError"),   m.attr("SolverError")};
  classes = c;
  py::register_exception_translator(&translate);
}

}  // namespace skinbank::python
