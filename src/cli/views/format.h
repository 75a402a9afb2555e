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

nlohmann::json ToJson(const Eigen::Vector3d& v);
nlohmann::json ToJson(const Eigen::Matrix3d& m);  // row-major [3][3]

// A number, or null where it is not finite (JSON has no NaN); three of them.
nlohmann::json Number(double v);
nlohmann::json Numbers(const Eigen::Vector3d& v);

// {matrix [3][3], offset [3], bias [3]} of a calibration, the keys every
// estimator's object and `calibration` share.
nlohmann::json CalibrationJson(const Calibration& c);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_VIEWS_FORMAT_H_
