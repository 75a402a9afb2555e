// The calibrate pipeline behind `magcal calibrate`, callable without the
// command line (tests, fuzzers): estimators, JSON (the contract documented in
// the README) and the readable report.
#ifndef MAGCAL_CLI_CALIBRATE_H_
#define MAGCAL_CLI_CALIBRATE_H_

#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

#include "magcal/calibration.h"
#include "magcal/fit.h"
#include "magcal/sweep_data.h"

namespace magcal::cli {

struct CalibrateOptions {
  // The estimator whose result becomes `calibration`: "sine_fit" or
  // "literal" (closed forms, turntable data), "ellipsoid", "fit" (default),
  // "turntable" (the known-angle fit, with the norm fit beside it and as the
  // fallback), or "all" (every estimator; the calibration is the known-angle
  // fit's where it is usable, else the norm fit's).
  std::string method = "fit";
  // The fit's gauge, field magnitude (0: unknown, F = 1) and robust loss.
  Gauge gauge = Gauge::kUpperTriangular;
  double field_magnitude = 0.0;
  RobustLoss robust = RobustLoss::kNone;
  // The fit's second-order bias correction (magcal/fit.h): auto runs the
  // bootstrap where the noise makes the bias matter.
  BiasCorrection bias_correction = BiasCorrection::kAuto;
  // The known-angle fit (method "turntable" or "all"): the table turns the
  // other way than MATH.md section 2 (--reverse-angles).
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

// {matrix [3][3], offset [3], bias [3]} of a calibration, the keys every
// estimator's object and `calibration` share.
nlohmann::json CalibrationJson(const Calibration& c);

// Three numbers side by side for the readable reports, each printed with
// `format` (a printf format for one double).
std::string FormatVector(const Eigen::Vector3d& v, const char* format = "%12.6g");

// Runs the ellipsoid fit and the full fit as options.method asks, adds
// "ellipsoid" / "fit" to `json` and their reports to `report`, and replaces
// *calibration and *method with the fit's (or the ellipsoid's) when it
// succeeds. Defined in fit_json.cc.
void RunFitEstimators(const Dataset& data, const CalibrateOptions& options,
                      nlohmann::json* json, std::ostream& report,
                      nlohmann::json* warnings, Calibration* calibration,
                      std::string* method);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_CALIBRATE_H_
