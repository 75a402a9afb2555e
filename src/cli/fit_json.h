// JSON and report of the ellipsoid fit and the full-matrix fit for
// `magcal calibrate` (the keys are documented in the README's JSON
// contract), and the command-line options that configure them.
#ifndef MAGCAL_CLI_FIT_JSON_H_
#define MAGCAL_CLI_FIT_JSON_H_

#include <ostream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "magcal/ellipsoid_fit.h"
#include "magcal/fit.h"

namespace magcal::cli {

struct CalibrateOptions;

// --method, --gauge, --field, --robust.
void AddFitOptions(CLI::App* cmd, CalibrateOptions* options);

// The FitOptions that the calibrate options ask for.
FitOptions MakeFitOptions(const CalibrateOptions& options);
EllipsoidFitOptions MakeEllipsoidFitOptions(const CalibrateOptions& options);

// "fit": matrix, offset, bias, field, sensitivity, nonorthogonality_deg,
// standard errors, residuals, iterations, converged, gauge, failure, ...
nlohmann::json FitJson(const FitResult& r);
void FitReport(const FitResult& r, std::ostream& out);

// "ellipsoid": matrix, offset, bias, field, gauge, residuals, failure.
nlohmann::json EllipsoidJson(const EllipsoidFitResult& r);
void EllipsoidReport(const EllipsoidFitResult& r, std::ostream& out);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_FIT_JSON_H_
