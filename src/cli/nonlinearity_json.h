// The nonlinearity and noise part of `magcal calibrate`, called from
// RunCalibrate. JSON (calibrated units unless marked raw; null for a value
// that cannot be computed):
//   nonlinearity            null when no calibration was made
//     .calibration          which calibration was applied ("sine_fit", ...)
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
//   noise.per_channel [3]   1 sigma of one sample, raw units, pooled
//                           within-step scatter (null without steps)
//   noise.degrees_of_freedom, noise.steps_used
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
