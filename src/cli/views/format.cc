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
