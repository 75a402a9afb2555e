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

// "fit":
//   matrix [3][3] (M, row-major, in `gauge`), offset [3] (o), bias [3]
//   (b0 = -M o), field (F), field_given, gauge ("triangular"|"symmetric"),
//   start ("sine_fit"|"ellipsoid"|"given"), sensitivity [3],
//   nonorthogonality_deg {xy, xz, yz}, offset_std [3], sensitivity_std [3],
//   nonorthogonality_std_deg {xy, xz, yz} (null when ceres::Covariance
//   failed), residual_rms, residual_max (|B| - F after the fit, field
//   units), residual_rms_start, residual_max_start, reduced_chi_square,
//   weighted, points, coverage, robust ("none"|"huber"|"cauchy"),
//   discounted, loss_scale, iterations, converged, termination (Ceres'),
//   failure (null or too_few_points | single_sweep | coplanar |
//   start_failed | not_positive_definite | no_convergence), message.
nlohmann::json FitJson(const FitResult& r);
void FitReport(const FitResult& r, std::ostream& out);

// "ellipsoid": matrix, offset, bias, field, field_given, gauge, sensitivity,
// nonorthogonality_deg, residual_rms, residual_max, points, coverage,
// failure (null or too_few_points | coplanar | not_positive_definite),
// message.
nlohmann::json EllipsoidJson(const EllipsoidFitResult& r);
void EllipsoidReport(const EllipsoidFitResult& r, std::ostream& out);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_FIT_JSON_H_
