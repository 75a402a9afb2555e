// Formatting shared by the program's views: numbers and vectors as text,
// vectors, matrices and calibrations as JSON.
#ifndef MAGCAL_CLI_VIEWS_FORMAT_H_
#define MAGCAL_CLI_VIEWS_FORMAT_H_

#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "magcal/calibration.h"

namespace magcal::cli {

// One double printed with `format` (a printf format for one double).
std::string Fmt(const char* format, double v);

// Three numbers side by side, each printed with `format`.
std::string FormatVector(const Eigen::Vector3d& v, const char* format = "%12.6g");

// A column vector as [n], any other matrix row-major as [rows][cols].
template <typename Derived>
nlohmann::json ToJson(const Eigen::MatrixBase<Derived>& m) {
  nlohmann::json out = nlohmann::json::array();
  if (m.cols() == 1) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) out.push_back(m(i, 0));
    return out;
  }
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    out.push_back(row);
  }
  return out;
}

// A number, or null where it is not finite (JSON has no NaN); three of them.
nlohmann::json Number(double v);
nlohmann::json Numbers(const Eigen::Vector3d& v);

// {matrix [3][3], offset [3], bias [3]} of a calibration, the keys every
// estimator's object and `calibration` share.
nlohmann::json CalibrationJson(const Calibration& c);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_VIEWS_FORMAT_H_
