#pragma once
// The library's errors as Python exceptions: skinbank.Error and a subclass for each kind of
// core/errors.h (and pipeline::OptionError), with the library's messages. The module `skinbank`
// defines the classes; its companion module raises the same ones.
#include <pybind11/pybind11.h>

namespace skinbank::python {

namespace py = pybind11;

//! Defines skinbank.Error and its subclasses in `module` and translates the library's exceptions
//! into them.
void define_errors(py::module_& module);

//! Translates the library's exceptions into the classes the module `skinbank` defined (imported).
void raise_errors_of_skinbank();

}  // namespace skinbank::python
