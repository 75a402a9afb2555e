// The formatting helpers the views share: numbers, vectors and matrices as text and JSON.
#include "cli/views/format.h"

#include <cmath>

#include "internal/text_format.h"

namespace magcal::cli {

std::string Fmt(const char* format, double v) {
  return magcal::internal::Format(format, v);
}

std::string FormatVector(const Eigen::Vector3d& v, const char* format) {
  std::string s;
  for (int j = 0; j < 3; ++j) s += Fmt(format, v(j));
  return s;
}

nlohmann::json ToJson(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v(0), v(1), v(2)});
}

nlohmann::json ToJson(const Eigen::Matrix3d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    rows.push_back(nlohmann::json::array({m(i, 0), m(i, 1), m(i, 2)}));
  }
  return rows;
}

nlohmann::json Number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json Numbers(const Eigen::Vector3d& v) {
  return nlohmann::json::array({Number(v(0)), Number(v(1)), Number(v(2))});
}

nlohmann::json CalibrationJson(const Calibration& c) {
  return {{"matrix", ToJson(c.matrix)},
          {"offset", ToJson(c.offset)},
          {"bias", ToJson(c.Bias())}};
}

}  // namespace magcal::cli
