// The joint fit's poses (cli/commands/imu_input.h): rows, turntable steps,
// still intervals of a CSV recording or of a log.
#include "cli/commands/imu_input.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/commands/imu_options.h"
#include "cli/input.h"
#include "internal/enum_table.h"
#include "magcal/csv.h"
#include "magcal/error.h"
#include "magcal/flight_log.h"

namespace magcal::cli {
namespace {

// The field's read options: by name (the accelerometer's columns are read
// by name beside them), none of them also an accelerometer column.
ReadOptions FieldReadOptions(const InputOptions& input,
                             const ImuCliOptions& imu) {
  ReadOptions read = input.Resolve();
  read.binning = Binning::kOff;  // a row is a pose, or a sample of one
  // Positions would name the field's columns for both reads.
  if (read.no_header || read.field_positions != std::array<int, 3>{0, 0, 0}) {
    throw CLI::ValidationError(
        "--columns",
        "imu reads its columns by name: the file needs a header, and "
        "--columns names (not positions)");
  }
  for (const std::string& c : imu.accel_columns) {
    for (const std::string& f : read.field_columns) {
      if (c == f) {
        throw CLI::ValidationError("--accel-columns",
                                   "'" + c + "' is also a field column");
      }
    }
  }
  return read;
}

// The accelerometer's columns of `path`, read as the field's were.
Dataset ReadAccelerometer(const std::string& path, const ReadOptions& field,
                          const ImuCliOptions& imu) {
  ReadOptions accel = field;
  accel.units = FieldUnits::kRaw;
  for (int j = 0; j < 3; ++j) accel.field_columns[j] = imu.accel_columns[j];
  try {
    return ReadCsv(path, accel);
  } catch (const InputError& e) {
    // The reader's hint names --columns, the field's option.
    std::string message = e.message();
    if (message.rfind("header has no column", 0) == 0) {
      message = message.substr(0, message.find(": try --columns")) +
                ": name the accelerometer's columns with --accel-columns";
    }
    throw InputError(e.file(), e.line(), e.column(),
                     "the accelerometer's columns: " + message);
  }
}

// A row for every sample of `field` in `a`, on the same lines.
void CheckSameRows(const std::string& path, const std::vector<Sample>& field,
                   const std::vector<Sample>& a) {
  if (a.size() != field.size()) {
    throw InputError(path, 0, 0,
                     "the field's and the accelerometer's columns give " +
                         std::to_string(field.size()) + " and " +
                         std::to_string(a.size()) +
                         " rows: expected both on every row");
  }
  for (std::size_t i = 0; i < field.size(); ++i) {
    if (a[i].line != field[i].line) {
      throw InputError(path, field[i].line, 0,
                       "the accelerometer's row is line " +
                           std::to_string(a[i].line) +
                           ": expected the field's and the accelerometer's "
                           "columns on one line");
    }
  }
}

// Each still interval's means as a pose, weighted by its sample count.
std::vector<ImuPose> IntervalPoses(const StaticDetection& d,
                                   const std::vector<Sample>& field,
                                   const std::vector<Eigen::Vector3d>& accel,
                                   const Eigen::Matrix3d& p) {
  std::vector<ImuPose> poses;
  for (const StaticInterval& s : d.intervals) {
    Eigen::Vector3d a = Eigen::Vector3d::Zero();
    for (int i = s.begin; i < s.end; ++i) a += accel[i];
    ImuPose q;
    q.b = s.mean;
    q.a = p * (a / static_cast<double>(s.count));
    q.weight = static_cast<double>(s.count);
    q.line = field[s.begin].line;
    poses.push_back(q);
  }
  return poses;
}

StaticDetection Detect(const std::string& source,
                       const std::vector<Sample>& field,
                       const std::vector<Eigen::Vector3d>& accel) {
  try {
    return DetectStaticIntervals(field, &accel);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError("--static-detect", source + ": " + e.what());
  }
}

// A log's series are chosen by --instance and --accel-instance, a CSV
// file's columns by name: the options of the other are usage errors.
void RefuseOptionsOfTheOtherInput(const std::string& path, bool is_log,
                                  const InputOptions& input,
                                  const ImuCliOptions& imu) {
  const auto refuse = [&path](const std::string& option,
                              const std::string& why) {
    throw CLI::ValidationError(option, path + " is " + why);
  };
  if (is_log) {
    const char* what =
        "a flight-controller log: its series are chosen by "
        "--instance and --accel-instance (--list shows them)";
    if (!input.columns.empty()) refuse("--columns", what);
    if (imu.accel_columns != std::vector<std::string>{"ax", "ay", "az"}) {
      refuse("--accel-columns", what);
    }
    if (!input.delimiter.empty()) refuse("--delimiter", what);
    if (input.read.no_header) refuse("--no-header", what);
    if (input.read.skip_lines > 0) refuse("--skip-lines", what);
    if (input.read.skip_rows > 0) refuse("--skip-rows", what);
    return;
  }
  const char* what =
      "a CSV file, not a log: its columns are named by "
      "--columns and --accel-columns";
  if (imu.instance != 0) refuse("--instance", what);
  if (imu.accel_instance >= 0) refuse("--accel-instance", what);
}

ImuInput FromLog(const std::string& path, const InputOptions& input,
                 const ImuCliOptions& imu, const Eigen::Matrix3d& p) {
  ImuInput out;
  out.source = ImuPoseSource::kLogIntervals;
  const FlightLog log = ReadFlightLog(path);
  const Dataset mag = DatasetFromLog(log, imu.instance);
  CheckLogUnits(path, mag, input.Resolve());
  out.units = mag.units;
  out.warnings = mag.warnings;
  out.gps = log.gps;
  for (const LogSeries& s : log.magnetometers)
    out.magnetometers.push_back(SeriesLabel(s));
  out.instance = imu.instance;
  out.mag_series = log.magnetometers[imu.instance].name + " instance " +
                   std::to_string(log.magnetometers[imu.instance].instance);
  if (log.accelerometers.empty()) {
    throw InputError(path, 0, 0,
                     "the log has no accelerometer series (--list shows its "
                     "series): the joint fit needs both sensors");
  }
  const int k = std::max(imu.accel_instance, 0);
  if (static_cast<std::size_t>(k) >= log.accelerometers.size()) {
    throw InputError(path, 0, 0,
                     "no accelerometer series " + std::to_string(k) +
                         " (--accel-instance); the log has " +
                         std::to_string(log.accelerometers.size()) +
                         " (--list shows them)");
  }
  const LogSeries& series = log.accelerometers[static_cast<std::size_t>(k)];
  out.accel_series =
      series.name + " instance " + std::to_string(series.instance);
  const std::vector<Eigen::Vector3d> accel = SeriesAt(series, mag);
  if (accel.empty()) {
    throw InputError(
        path, 0, 0,
        "the accelerometer series " + out.accel_series +
            " does not span the magnetometer's samples (" + out.mag_series +
            "; --list shows the log's series, --accel-instance picks "
            "another): the joint fit needs both sensors at every sample");
  }
  // The series a flight controller logs after its own calibration.
  if (series.name.rfind("sensor_combined", 0) == 0 ||
      series.name.rfind("IMU", 0) == 0) {
    out.warnings.push_back(
        {WarningCode::kCalibratedInput,
         series.name +
             " is logged after the firmware's own accelerometer calibration "
             "(PX4's CAL_ACC*, ArduPilot's INS_ACC*): the accelerometer "
             "fitted and exported is relative to the parameters in force"});
  }
  out.detection = Detect(mag.source, mag.samples, accel);
  out.poses = IntervalPoses(out.detection, mag.samples, accel, p);
  return out;
}

ImuInput FromCsv(const std::string& path, const InputOptions& input,
                 const ImuCliOptions& imu, const Eigen::Matrix3d& p) {
  const ReadOptions read = FieldReadOptions(input, imu);
  const Dataset field = ReadCsv(path, read);
  const Dataset a = ReadAccelerometer(path, read, imu);
  ImuInput out;
  out.units = field.units;
  out.warnings = field.warnings;
  if (field.kind == DataKind::kTurntable) {
    if (imu.static_detect) {
      throw CLI::ValidationError(
          "--static-detect",
          path +
              " is turntable data (sweep and angle columns): its steps are "
              "its positions already");
    }
    // Each step a pose: both sensors' means over the step's rows.
    out.source = ImuPoseSource::kSteps;
    if (a.steps.size() != field.steps.size()) {
      throw InputError(path, 0, 0,
                       "the field's and the accelerometer's columns give " +
                           std::to_string(field.steps.size()) + " and " +
                           std::to_string(a.steps.size()) +
                           " steps: expected both on every row");
    }
    for (std::size_t i = 0; i < field.steps.size(); ++i) {
      const Step& f = field.steps[i];
      const Step& s = a.steps[i];
      if (s.first_line != f.first_line || s.count != f.count) {
        throw InputError(path, f.first_line, 0,
                         "the accelerometer's step starts on line " +
                             std::to_string(s.first_line) +
                             ": expected both sensors on every row");
      }
      ImuPose q;
      q.b = f.mean;
      q.a = p * s.mean;
      q.weight = static_cast<double>(f.count);
      q.line = f.first_line;
      out.poses.push_back(q);
    }
    return out;
  }
  CheckSameRows(path, field.samples, a.samples);
  if (imu.static_detect) {
    out.source = ImuPoseSource::kIntervals;
    std::vector<Eigen::Vector3d> accel;
    accel.reserve(a.samples.size());
    for (const Sample& s : a.samples) accel.push_back(s.b);
    out.detection = Detect(field.source, field.samples, accel);
    out.poses = IntervalPoses(out.detection, field.samples, accel, p);
    return out;
  }
  for (std::size_t i = 0; i < field.samples.size(); ++i) {
    ImuPose q;
    q.b = field.samples[i].b;
    q.a = p * a.samples[i].b;
    q.line = field.samples[i].line;
    out.poses.push_back(q);
  }
  return out;
}

constexpr internal::EnumName<ImuPoseSource> kPoseSourceNames[] = {
    {ImuPoseSource::kRows, "rows"},
    {ImuPoseSource::kSteps, "steps"},
    {ImuPoseSource::kIntervals, "intervals"},
    {ImuPoseSource::kLogIntervals, "log_intervals"},
};

}  // namespace

const char* ToString(ImuPoseSource source) {
  return internal::NameOf(source, kPoseSourceNames);
}

Eigen::Matrix3d AccelAxes(const ImuCliOptions& imu) {
  return static_cast<double>(imu.accel_sign) * AccelAxesOf(imu.accel_axes);
}

ImuInput ReadImuInput(const std::string& path, const InputOptions& input,
                      const ImuCliOptions& imu) {
  const Eigen::Matrix3d p = AccelAxes(imu);
  const bool is_log = DetectLogFormat(path) != LogFormat::kNotALog;
  RefuseOptionsOfTheOtherInput(path, is_log, input, imu);
  ImuInput out;
  if (is_log) {
    out = FromLog(path, input, imu, p);
  } else {
    out = FromCsv(path, input, imu, p);
  }
  if (AccelAxesOf(imu.accel_axes).determinant() < 0.0) {
    out.warnings.push_back(
        {WarningCode::kLeftHanded,
         "--accel-axes " + imu.accel_axes +
             " mirrors the accelerometer's axes (determinant -1): right for "
             "an accelerometer whose own axes are left-handed; otherwise the "
             "body is left-handed and the dip comes out negative"});
  }
  return out;
}

}  // namespace magcal::cli
