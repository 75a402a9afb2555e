// calibrate's current compensation (--current-compensation): the field
// that follows a log's battery current fitted (magcal/
// current_compensation.h) and taken out of the readings before the
// calibration, its JSON ("current_compensation"), report line and export.
#ifndef MAGCAL_CLI_COMMANDS_CURRENT_CHECK_H_
#define MAGCAL_CLI_COMMANDS_CURRENT_CHECK_H_

#include <cstddef>
#include <string>

#include "cli/calibrate.h"
#include "cli/input.h"
#include "cli/location.h"
#include "magcal/current_compensation.h"
#include "magcal/firmware_export.h"
#include "magcal/sweep_data.h"

namespace magcal::cli {

struct CurrentRun {
  bool fitted = false;   // the log has a current and the fit was run
  bool applied = false;  // the readings calibrated had k I taken out
  // --current-compensation on, and k not determined: no export, exit 3.
  bool failed = false;
  CurrentFitResult fit;
  std::size_t left_out = 0;  // samples without a current (applied only)
  std::size_t without_current = 0;  // readings without a current
  Dataset corrected;         // the readings at zero current, where applied
};

// `choice` (auto, on, off): off fits nothing; auto fits where the log has a
// battery current and applies k where determined and significant (the
// chi-square test of CurrentFitResult) and the current covers at least 90 %
// of the readings; on applies it where determined,
// else fails. Throws CLI::ValidationError for on with a file that has no
// battery current. The start is an ellipsoid fit of the readings; the
// heading error takes the model's inclination where the model was used.
CurrentRun CompensateCurrent(const std::string& choice, const Dataset& data,
                             const LogContents& log, const ModelField& model);

// The JSON's current_compensation (in the readings' units), its warning
// (current_not_compensated) and the report's line; nothing where no fit ran.
void AddCurrentCompensation(const CurrentRun& run, FieldUnits units,
                            CalibrateOutput* out);

// k into the export where applied; zeros where not and the log's
// firmware had its compensation on (CAL_MAG_COMP_TYP, COMPASS_MOTCT not 0:
// the readings are raw, the stored coefficients would apply on top).
void AddCurrentToExport(const CurrentRun& run, const LogContents& log,
                        ExportInput* in);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_CURRENT_CHECK_H_
