// The Python module magcal._magcal: what its source files share. Arrays
// come in as numpy arrays of float64 (any strides: read in place, never
// copied to another layout first) and are checked for their shape and for
// finite values; bad ones raise ValueError naming the argument.
#ifndef MAGCAL_PYTHON_BINDINGS_H_
#define MAGCAL_PYTHON_BINDINGS_H_

#include <initializer_list>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "magcal/calibration.h"
#include "magcal/direction_cells.h"
#include "magcal/fit.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"
#include "magcal/step_noise.h"
#include "magcal/units.h"

namespace magcal::python {

namespace py = pybind11;

// The array `obj` (or a sequence numpy converts to float64) as a float64
// array of `ndim` dimensions whose last one is `last` (0: any), without a
// copy for a float64 array. Raises ValueError naming `name` (and `shape`,
// the expected shape in words, where given) for another dtype, number of
// dimensions or shape, or a non-finite entry.
py::array_t<double> FloatArray(py::handle obj, const std::string& name, int ndim,
                               py::ssize_t last, const char* shape = nullptr);
// (n, 3) field readings, n >= 1 unless allow_empty.
py::array_t<double> FieldArray(py::handle obj, const std::string& name,
                               bool allow_empty = false);
// Row i of an (n, 3) array from FieldArray.
inline Eigen::Vector3d Row(const py::detail::unchecked_reference<double, 2>& a,
                           py::ssize_t i) {
  return Eigen::Vector3d(a(i, 0), a(i, 1), a(i, 2));
}
// A 3-vector: a (3,) array, or a number for all three where `scalar_ok`.
Eigen::Vector3d Vector3(py::handle obj, const std::string& name, bool scalar_ok);
// A (3, 3) matrix.
Eigen::Matrix3d Matrix3(py::handle obj, const std::string& name);
// A finite number.
double Finite(py::handle obj, const std::string& name);

// New numpy arrays holding copies.
py::array_t<double> ToArray(const Eigen::Vector3d& v);
py::array_t<double> ToArray(const Eigen::Matrix3d& m);
py::array_t<double> ToArray(const Eigen::MatrixXd& m);
py::array_t<double> ToArray(const std::vector<double>& v);

// Parses `text` with the enum's FromString, or raises ValueError
// "NAME='TEXT' is not one of A, B, C" (the names of `values` by the
// library's ToString, then `also`).
template <typename Enum>
Enum ParseEnum(const std::string& name, const std::string& text,
               bool (*from_string)(const std::string&, Enum*),
               std::initializer_list<Enum> values, const char* also = "") {
  Enum e{};
  if (!from_string(text, &e)) {
    std::string accepted;
    for (Enum v : values) accepted += (accepted.empty() ? "" : ", ") + std::string(ToString(v));
    throw py::value_error(name + "='" + text + "' is not one of " + accepted + also);
  }
  return e;
}

// The sensor of the simulators and bounds from the keyword arguments
// matrix (W, (3, 3); identity when None), offset ((3,); zero), noise, k2,
// k3 ((3,) or a number; zero).
SensorModel SensorFromArgs(py::handle matrix, py::handle offset, py::handle noise,
                           py::handle k2, py::handle k3);

void BindDataset(py::module_& m);
void BindCalibrate(py::module_& m);
void BindAnalysis(py::module_& m);
void BindImu(py::module_& m);

}  // namespace magcal::python

#endif  // MAGCAL_PYTHON_BINDINGS_H_
