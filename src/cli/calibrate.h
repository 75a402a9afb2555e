// The calibrate pipeline behind `magcal calibrate`, callable without the
// command line (tests, fuzzers): estimators, JSON (the contract documented in
// the README) and the readable report.
#ifndef MAGCAL_CLI_CALIBRATE_H_
#define MAGCAL_CLI_CALIBRATE_H_

#include <string>

#include <nlohmann/json.hpp>

#include "magcal/sweep_data.h"

namespace magcal::cli {

struct CalibrateOptions {
  // Reserved for the estimators of later issues (--method, --gauge, ...).
  // --turntable: also run the known-angle fit (turntable_fit.h).
  bool turntable = false;
  // --field: the field magnitude F; <= 0 = unknown (the known-angle fit then
  // fixes F = 1).
  double field_magnitude = 0.0;
  // --reverse-angles: the table turns the other way than MATH.md section 2.
  bool reverse_angles = false;
};

struct CalibrateOutput {
  nlohmann::json json;
  std::string report;  // readable text
};

CalibrateOutput RunCalibrate(const Dataset& data,
                             const CalibrateOptions& options);

// JSON helpers shared by the commands.
nlohmann::json ToJson(const Eigen::Vector3d& v);
nlohmann::json ToJson(const Eigen::Matrix3d& m);  // row-major [3][3]

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_CALIBRATE_H_
