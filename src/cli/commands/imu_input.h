// The joint fit's poses (cli/commands/imu.cc) from what the user has: a CSV
// file with one row a pose, a turntable's steps (sweep and angle columns)
// with both sensors, a recording's still intervals (--static-detect), or a
// flight-controller log's magnetometer and accelerometer matched in time on
// their still intervals.
#ifndef MAGCAL_CLI_COMMANDS_IMU_INPUT_H_
#define MAGCAL_CLI_COMMANDS_IMU_INPUT_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "cli/commands/commands.h"
#include "cli/io.h"
#include "magcal/flight_log.h"
#include "magcal/imu_fit.h"
#include "magcal/static_detect.h"
#include "magcal/sweep_data.h"
#include "magcal/warning.h"

namespace magcal::cli {

// How the poses were made.
enum class ImuPoseSource {
  kRows,          // one row a pose
  kSteps,         // a turntable's steps: each step's means, weight its count
  kIntervals,     // a CSV recording's still intervals (--static-detect)
  kLogIntervals,  // a log's still intervals, both sensors
};
const char* ToString(ImuPoseSource source);  // "rows", "steps", ...

struct ImuInput {
  std::vector<ImuPose> poses;  // accelerometer readings mapped: P a
  FieldUnits units = FieldUnits::kRaw;
  ImuPoseSource source = ImuPoseSource::kRows;
  // A log's poses (whose accelerometer is in m/s^2).
  bool IsLog() const { return source == ImuPoseSource::kLogIntervals; }
  // The still intervals (kIntervals, kLogIntervals).
  StaticDetection detection;
  // A log's series: "sensor_mag instance 0", "sensor_accel instance 0".
  std::string mag_series, accel_series;
  std::vector<Warning> warnings;  // the reader's (a log's)
  std::vector<GpsFix> gps;        // a log's GNSS fixes
  // A log's magnetometer series by --list's index, and the one read.
  std::vector<std::string> magnetometers;
  int instance = 0;
};

// The signed permutation P (body = P a) of --accel-sign and --accel-axes.
Eigen::Matrix3d AccelAxes(const ImuCliOptions& imu);

// Reads `path` as the options say. Throws InputError (naming the file, the
// line and what was expected) and CLI::ValidationError (naming the option).
ImuInput ReadImuInput(const std::string& path, const InputOptions& input,
                      const ImuCliOptions& imu);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_IMU_INPUT_H_
