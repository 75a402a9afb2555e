// numpy arrays in and out of the module, checked.
#include <cmath>
#include <sstream>

#include "bindings.h"

namespace magcal::python {
namespace {

std::string ShapeText(const py::array& a) {
  std::ostringstream out;
  out << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) {
    out << (i ? ", " : "") << a.shape(i);
  }
  out << (a.ndim() == 1 ? ",)" : ")");
  return out.str();
}

std::string ExpectedShape(int ndim, py::ssize_t last) {
  const std::string tail = last > 0 ? std::to_string(last) : "m";
  if (ndim == 1) return last > 0 ? "(" + tail + ",)" : "(n,)";
  return "(n, " + tail + ")";
}

}  // namespace

py::array_t<double> FloatArray(py::handle obj, const std::string& name, int ndim,
                               py::ssize_t last, const char* shape) {
  const std::string expected = shape ? std::string(shape) : ExpectedShape(ndim, last);
  py::array a;
  if (py::isinstance<py::array>(obj)) {
    a = py::reinterpret_borrow<py::array>(obj);
    if (!a.dtype().is(py::dtype::of<double>())) {
      throw py::value_error(name + " must be a float64 array; got dtype " +
                            py::str(a.dtype()).cast<std::string>() +
                            " (convert it with .astype(numpy.float64))");
    }
  } else {
    try {
      a = py::array_t<double, py::array::forcecast>::ensure(obj);
    } catch (const py::error_already_set&) {
      a = py::array();
    }
    if (!a) {
      PyErr_Clear();
      throw py::value_error(name + " must be a float64 array of shape " + expected +
                            "; got " +
                            py::str(py::type::handle_of(obj)).cast<std::string>());
    }
  }
  if (a.ndim() != ndim || (last > 0 && a.shape(ndim - 1) != last)) {
    throw py::value_error(name + " must have shape " + expected + "; got shape " +
                          ShapeText(a));
  }
  // float64 already: no copy, whatever the strides.
  py::array_t<double> d = py::array_t<double>::ensure(a);
  if (ndim == 1) {
    auto r = d.unchecked<1>();
    for (py::ssize_t i = 0; i < r.shape(0); ++i) {
      if (!std::isfinite(r(i))) {
        throw py::value_error(name + "[" + std::to_string(i) + "] is " +
                              py::str(py::float_(r(i))).cast<std::string>() +
                              ": expected finite values");
      }
    }
  } else {
    auto r = d.unchecked<2>();
    for (py::ssize_t i = 0; i < r.shape(0); ++i) {
      for (py::ssize_t j = 0; j < r.shape(1); ++j) {
        if (!std::isfinite(r(i, j))) {
          throw py::value_error(name + "[" + std::to_string(i) + ", " + std::to_string(j) +
                                "] is " + py::str(py::float_(r(i, j))).cast<std::string>() +
                                ": expected finite values");
        }
      }
    }
  }
  return d;
}

py::array_t<double> FieldArray(py::handle obj, const std::string& name, bool allow_empty) {
  py::array_t<double> a = FloatArray(obj, name, 2, 3);
  if (!allow_empty && a.shape(0) == 0) {
    throw py::value_error(name + " has no rows: expected an array of shape (n, 3), n >= 1");
  }
  return a;
}

Eigen::Vector3d Vector3(py::handle obj, const std::string& name, bool scalar_ok) {
  if (scalar_ok && (py::isinstance<py::float_>(obj) || py::isinstance<py::int_>(obj) ||
                    (py::isinstance<py::array>(obj) &&
                     py::reinterpret_borrow<py::array>(obj).ndim() == 0))) {
    return Eigen::Vector3d::Constant(Finite(obj, name));
  }
  const py::array_t<double> a = FloatArray(obj, name, 1, 3);
  auto r = a.unchecked<1>();
  return Eigen::Vector3d(r(0), r(1), r(2));
}

Eigen::Matrix3d Matrix3(py::handle obj, const std::string& name) {
  const py::array_t<double> a = FloatArray(obj, name, 2, 3, "(3, 3)");
  auto r = a.unchecked<2>();
  if (r.shape(0) != 3) {
    throw py::value_error(name + " must have shape (3, 3); got shape (" +
                          std::to_string(r.shape(0)) + ", 3)");
  }
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m(i, j) = r(i, j);
  }
  return m;
}

double Finite(py::handle obj, const std::string& name) {
  double v = 0.0;
  try {
    v = py::float_(py::reinterpret_borrow<py::object>(obj)).cast<double>();
  } catch (const py::error_already_set&) {
    throw py::value_error(name + " must be a number; got " +
                          py::str(py::type::handle_of(obj)).cast<std::string>());
  }
  if (!std::isfinite(v)) {
    throw py::value_error(name + " is " + py::str(py::float_(v)).cast<std::string>() +
                          ": expected a finite number");
  }
  return v;
}

py::array_t<double> ToArray(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  auto w = a.mutable_unchecked<1>();
  for (int i = 0; i < 3; ++i) w(i) = v(i);
  return a;
}

py::array_t<double> ToArray(const Eigen::Matrix3d& m) {
  return ToArray(Eigen::MatrixXd(m));
}

py::array_t<double> ToArray(const Eigen::MatrixXd& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  auto w = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) w(i, j) = m(i, j);
  }
  return a;
}

py::array_t<double> ToArray(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  auto w = a.mutable_unchecked<1>();
  for (std::size_t i = 0; i < v.size(); ++i) w(static_cast<py::ssize_t>(i)) = v[i];
  return a;
}

SensorModel SensorFromArgs(py::handle matrix, py::handle offset, py::handle noise,
                           py::handle k2, py::handle k3) {
  SensorModel s;
  if (!matrix.is_none()) s.w = Matrix3(matrix, "matrix");
  if (!offset.is_none()) s.offset = Vector3(offset, "offset", false);
  if (!noise.is_none()) s.noise = Vector3(noise, "noise", true);
  if (!k2.is_none()) s.k2 = Vector3(k2, "k2", true);
  if (!k3.is_none()) s.k3 = Vector3(k3, "k3", true);
  if ((s.noise.array() < 0.0).any()) {
    throw py::value_error("noise must not be negative");
  }
  return s;
}

}  // namespace magcal::python
