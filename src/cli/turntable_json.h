// JSON and report of the known-angle turntable fit for `magcal calibrate
// --method turntable` (include/magcal/turntable_fit.h).
#ifndef MAGCAL_CLI_TURNTABLE_JSON_H_
#define MAGCAL_CLI_TURNTABLE_JSON_H_

#include <nlohmann/json.hpp>
#include <ostream>

#include "magcal/sweep_data.h"
#include "magcal/turntable_fit.h"

namespace magcal::cli {

// The `turntable` object of the calibrate JSON, present with --method turntable or all:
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
nlohmann::json TurntableJson(const TurntableFitResult& r);
void TurntableReport(const TurntableFitResult& r, std::ostream& out);

// Runs the fit on `data` and adds json["turntable"], the report section and
// any warnings (prefixed "turntable: "). Free-rotation data get a
// turntable.failure and no fit. Returns true and sets *calibration when the
// fit is usable.
bool AddTurntableFit(const Dataset& data, const TurntableFitOptions& options,
                     nlohmann::json* json, nlohmann::json* warnings,
                     std::ostream& report, Calibration* calibration);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_TURNTABLE_JSON_H_
