// The mounting rotation check of a log's compass (calibrate, issue 31 item
// 3): its calibrated field against the log's accelerometer
// (magcal/mounting.h), compared with the rotation the log's parameters set.
#ifndef MAGCAL_CLI_COMMANDS_MOUNTING_CHECK_H_
#define MAGCAL_CLI_COMMANDS_MOUNTING_CHECK_H_

#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/input.h"
#include "magcal/pipeline.h"
#include "magcal/warning.h"

namespace magcal::cli {

struct MountingResult {
  nlohmann::json json;            // the JSON's "mounting"; null: not a log
  std::string line;               // the report's line; empty: nothing to say
  std::vector<Warning> warnings;  // mounting_rotation_disagrees
  // PX4: the CAL_MAGn_ROT to export (an external compass whose rotation
  // the dip determines); -1: none.
  int export_rotation = -1;
};

// The check of the log's series `index` (read as `data`, calibrated as
// `calibration`) in slot `slot` of its firmware (-1: not known), its field
// taken in the symmetric gauge the firmware applies, each sample paired with
// the log's accelerometer nearest in time (samples whose |a| is more than
// 5 % from the median's left out: the vehicle accelerating). PX4: the field
// in the sensor's axes before CAL_MAGn_ROT, the accelerometer turned by
// SENS_BOARD_ROT; ArduPilot logs both in the body's axes, the external
// compass's after COMPASS_ORIENTn, which is undone. `inclination_deg`: the
// model's (NaN: each rotation scored by its dip's spread).
MountingResult CheckLogMounting(
    const Dataset& data, const ChosenCalibration& calibration,
    const LogContents& log, int index, int slot,
    double inclination_deg = std::numeric_limits<double>::quiet_NaN());

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_MOUNTING_CHECK_H_
