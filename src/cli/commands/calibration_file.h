// A calibration read back from the JSON that `magcal calibrate --json`
// writes (its "calibration" object) or that `magcal export --format json`
// writes (format "magcal-calibration"), for `export` and `apply`.
#ifndef MAGCAL_CLI_COMMANDS_CALIBRATION_FILE_H_
#define MAGCAL_CLI_COMMANDS_CALIBRATION_FILE_H_

#include <Eigen/Core>
#include <limits>
#include <string>

#include "magcal/calibration.h"
#include "magcal/firmware_export.h"
#include "magcal/units.h"

namespace magcal::cli {

struct CalibrationFile {
  Calibration calibration;
  FieldUnits units = FieldUnits::kRaw;
  double field_magnitude = 1.0;
  bool field_given = false;
  std::string method;  // "fit", "turntable", ... ("" when the file has none)
  std::string source;  // the data it came from, where the file says
  // The joint fit's ("imu"): its accelerometer (with its units' factor and
  // sign) and dip, from the file's "accelerometer" and "dip_deg".
  bool has_accelerometer = false;
  Calibration accelerometer;
  double accel_ms2_per_unit = 1.0;
  // The accelerometer's readings into the fit's axes (ExportInput::
  // accel_axes): the file's sign times its axes.
  Eigen::Matrix3d accel_axes = Eigen::Matrix3d::Identity();
  double dip_deg = std::numeric_limits<double>::quiet_NaN();
  // The field per ampere of the battery current taken out before the
  // calibration (calibrate's current_compensation where applied, the
  // export's current_per_amp): ExportInput::current_per_amp.
  bool has_current_compensation = false;
  Eigen::Vector3d current_per_amp = Eigen::Vector3d::Zero();
  // The ExportInput of this calibration (keeps_rotation for "turntable" and
  // "imu"; the accelerometer for "imu").
  ExportInput ToExportInput() const;
};

// Reads `path`. Throws InputError naming the file (and the byte offset of
// a JSON syntax error, or the key) for a file that is not such JSON, whose
// matrix or offset are missing or not 3x3 / 3 finite numbers, or that holds
// no calibration: then the message quotes the file's no_calibration_reason.
CalibrationFile ReadCalibrationFile(const std::string& path);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_CALIBRATION_FILE_H_
