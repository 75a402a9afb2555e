// The joint fit's readable report (cli/commands/imu.cc): what the poses
// were, the reader's and the fit's warnings, both calibrations, the dip,
// the predicted heading errors and the rolls.
#ifndef MAGCAL_CLI_COMMANDS_IMU_TEXT_H_
#define MAGCAL_CLI_COMMANDS_IMU_TEXT_H_

#include <string>
#include <vector>

#include "cli/commands/commands.h"
#include "cli/commands/imu_input.h"
#include "magcal/imu_fit.h"
#include "magcal/warning.h"

namespace magcal::cli {

// The reader's warnings, then the fit's.
std::vector<Warning> AllWarnings(const ImuInput& input, const ImuFitResult& r);

// " (each a turntable step's means)", ...: how the poses were made.
std::string PosesFrom(const ImuInput& input);

// The text `magcal imu` prints for the fit r of `source`'s poses under
// `imu` (|g| resolved) and `field` (0: relative).
std::string ImuText(const std::string& source, const ImuCliOptions& imu,
                    double field, const ImuInput& input, const ImuFitResult& r);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_IMU_TEXT_H_
