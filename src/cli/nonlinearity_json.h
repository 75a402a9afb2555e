// The nonlinearity and noise part of `magcal calibrate`: JSON keys
// nonlinearity.<x|y|z> (circles), nonlinearity.sphere, noise.per_channel,
// and the report section. Called from RunCalibrate.
#ifndef MAGCAL_CLI_NONLINEARITY_JSON_H_
#define MAGCAL_CLI_NONLINEARITY_JSON_H_

#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

#include "magcal/calibration.h"
#include "magcal/nonlinearity.h"
#include "magcal/sweep_data.h"

namespace magcal::cli {

nlohmann::json NonlinearityJson(const NonlinearityResult& r);
nlohmann::json NoiseJson(const NoiseEstimate& e);
void NonlinearityReport(const NonlinearityResult& r, const std::string& method,
                        std::ostream& out);

// Sets json["noise"] always and json["nonlinearity"] (null when `method` is
// "none": the circles and the sphere need a calibration), writes the report
// section, and appends the analysis' warnings to `warnings`.
void AddNonlinearity(const Dataset& data, const Calibration& calibration,
                     const std::string& method, nlohmann::json* json,
                     nlohmann::json* warnings, std::ostream& report);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_NONLINEARITY_JSON_H_
