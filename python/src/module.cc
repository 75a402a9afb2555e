// magcal._magcal, the extension behind the Python package magcal: the
// exception for bad input and the parts bound in the other files.
#include <pybind11/stl.h>

#include "bindings.h"
#include "magcal/error.h"

namespace magcal::python {
namespace {

// magcal.InputError, a ValueError with file, line, column and message.
PyObject* input_error = nullptr;

}  // namespace
}  // namespace magcal::python

PYBIND11_MODULE(_magcal, m) {
  namespace py = pybind11;
  using magcal::python::input_error;
  m.doc() = "The C++ core of the magcal package (import magcal, not this module).";
  input_error = PyErr_NewExceptionWithDoc(
      "magcal.InputError",
      "Input that cannot be used (a file, a line, a column): a ValueError with the "
      "attributes file, line and column (1-based; 0 where not applicable) and message "
      "(without the location); str() is 'FILE:LINE:COLUMN: MESSAGE'.",
      PyExc_ValueError, nullptr);
  if (input_error == nullptr) throw py::error_already_set();
  m.add_object("InputError", py::handle(input_error));
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const magcal::InputError& e) {
      py::object type = py::reinterpret_borrow<py::object>(input_error);
      py::object exc = type(e.what());
      exc.attr("file") = e.file();
      exc.attr("line") = e.line();
      exc.attr("column") = e.column();
      exc.attr("message") = e.message();
      PyErr_SetObject(input_error, exc.ptr());
    }
  });
  magcal::python::BindDataset(m);
  magcal::python::BindCalibrate(m);
  magcal::python::BindAnalysis(m);
  magcal::python::BindImu(m);
}
