// The JSON of `magcal calibrate --json`, the contract documented in the
// README, as a pure function of the pipeline's results.
#ifndef MAGCAL_CLI_VIEWS_JSON_VIEW_H_
#define MAGCAL_CLI_VIEWS_JSON_VIEW_H_

#include <nlohmann/json.hpp>

#include "magcal/pipeline.h"
#include "magcal/static_detect.h"

namespace magcal::cli {

// The whole result: closed_form {literal, sine_fit} (turntable data),
// ellipsoid, fit, turntable (as the method asks), calibration (the chosen
// one with its method; the identity with method "none" when there is none),
// nonlinearity (null without a calibration), noise, warnings.
nlohmann::json ToJson(const CalibrateResults& results);

// closed_form.literal / closed_form.sine_fit: additive [3], multiplicative
// [3], sweeps {x|y|z: offset, amplitude, steps, span_deg}, failure.
nlohmann::json ClosedFormJson(const ClosedFormResult& r);

// "fit":
//   matrix [3][3] (M, row-major, in `gauge`), offset [3] (o), bias [3]
//   (b0 = -M o), field (F), field_given, gauge ("triangular"|"symmetric"),
//   start ("sine_fit"|"ellipsoid"|"given"), model ("full"|"diagonal"|
//   "sphere"|"offset_only"), model_reason (null or why not the model asked
//   for), sensitivity [3],
//   nonorthogonality_deg {xy, xz, yz}, offset_std [3], sensitivity_std [3],
//   nonorthogonality_std_deg {xy, xz, yz} (null when the covariance
//   failed, or where the model holds the quantity), residual_rms, residual_max (|B| - F after the fit, field
//   units), residual_rms_start, residual_max_start, reduced_chi_square,
//   weighted, points, coverage, robust ("none"|"huber"|"cauchy"),
//   discounted, loss_scale, iterations, converged, termination (Ceres'),
//   failure (null or too_few_points | single_sweep | coplanar |
//   start_failed | not_positive_definite | no_convergence), message.
nlohmann::json FitJson(const FitResult& r);

// "ellipsoid": matrix, offset, bias, field, field_given, gauge, sensitivity,
// nonorthogonality_deg, residual_rms, residual_max, points, coverage,
// failure (null or too_few_points | coplanar | not_positive_definite),
// message.
nlohmann::json EllipsoidJson(const EllipsoidFitResult& r);

// "turntable", the known-angle fit:
//   status                  TurntableFitStatus: converged, large_residuals,
//                           angles_reversed, no_convergence, too_few_sweeps,
//                           start_failed, not_run
//   failure                 null when usable, else the named reason
//   matrix                  M = W^-1, [3][3] row-major (B = M (b - o))
//   sensor_matrix           W, [3][3] row-major (b = W B + o)
//   offset, offset_std      o and its standard error [3], raw units
//   bias                    b0 = -M o [3] (eq 1)
//   sensitivity(_std)       s_j = sqrt((W W^T)_jj) [3]
//   misalignment_deg(_std)  rotation vector of R_mis in M = R_mis U_M, deg
//                           [3] (null when det W <= 0)
//   field_magnitude         F used (1 when --field was not given)
//   field_elevation_deg(_std)  the field's angle out of the turning plane
//   angle_zero_deg          {x, y, z} each sweep's angle zero (gauge phi = 0)
//   residual_rms_per_sweep  {x, y, z} RMS residual, raw units
//   step_noise_per_sweep    {x, y, z} RMS residual of the sine fits
//   reduced_chi2, iterations
// A fit that was not run (free-rotation data) has status and failure only.
nlohmann::json TurntableJson(const TurntableFitResult& r);

// Calibrated units unless marked raw; null for a value that cannot be
// computed:
//   nonlinearity            null when no calibration was made
//     .calibration          which calibration was applied ("sine_fit", ...),
//                           added by ToJson(CalibrateResults)
//     .<x|y|z>              the best circle of each present sweep:
//       .max_deviation, .max_deviation_percent (of the radius),
//       .angle_deg_at_max (table angle; null without angles),
//       .polar_angle_deg_at_max, .rms_deviation, .noise_floor, .radial_noise,
//       .radius, .centre [3], .radial_harmonics [4] (orders 1..4 of the
//       deviation against the point's polar angle), .axial_stddev,
//       .turning_channels [2], .points, .iterations, .status,
//       .harmonics {h2 [3], h3 [3] (relative to the fundamental; null for
//       the axial channel), h1_raw [3], residual_rms_raw [3]} (null
//       without angles)
//     .sphere               the best sphere over all data: the same keys
//                           without angles, harmonics, turning channels;
//                           .direction_at_max [3] instead of an angle
//     .noise_used [3]       per-sample noise behind the noise floors
nlohmann::json NonlinearityJson(const NonlinearityResult& r);

//   noise.per_channel [3]   1 sigma of one sample, raw units, pooled
//                           within-step scatter (null without steps)
//   noise.degrees_of_freedom, noise.steps_used
nlohmann::json NoiseJson(const NoiseEstimate& e);

// "static_detect" (--static-detect): intervals (how many), samples
// [n] and duration_s [n] (null without time stamps) of each interval, begin
// [n] (0-based sample index of each), dropped_short, dropped [{begin, end,
// reason}], moving_samples, transitions, quiet_level, threshold (window
// variance summed over the channels, squared raw units), summary.
nlohmann::json StaticDetectJson(const StaticDetection& d);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_VIEWS_JSON_VIEW_H_
