// magcal imu FILE.csv [--accel-columns ax,ay,az] [--gravity G] [--axis +y]
// [--json OUT|-]: the magnetometer calibrated with its accelerometer
// (magcal/imu_fit.h), one row of the file a static pose.
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands/commands.h"
#include "cli/io.h"
#include "cli/views/format.h"
#include "magcal/csv.h"
#include "magcal/error.h"
#include "magcal/imu_fit.h"

namespace magcal::cli {
namespace {

struct ImuArgs {
  std::string input;
  std::string json_path;
  std::vector<std::string> accel_columns = {"ax", "ay", "az"};
  double gravity = 1.0;
  int accel_sign = 1;
  double field_magnitude = 0.0;
  std::string axis;
  bool quiet = false;
  InputOptions input_options;
};

// "+x", "-y", ...: the body axis, or throws CLI::ValidationError.
Eigen::Vector3d AxisOf(const std::string& text) {
  if (text.size() == 2 && (text[0] == '+' || text[0] == '-') &&
      text[1] >= 'x' && text[1] <= 'z') {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e(text[1] - 'x') = text[0] == '+' ? 1.0 : -1.0;
    return e;
  }
  throw CLI::ValidationError(
      "--axis", "expected +x, -x, +y, -y, +z or -z, found '" + text + "'");
}

void AddImuOptions(CLI::App* cmd, ImuArgs* args) {
  cmd->add_option(
         "file", args->input,
         "Input CSV: one row a static pose, the field's columns (bx,by,bz) and "
         "the accelerometer's (ax,ay,az)")
      ->required();
  cmd->add_option("--accel-columns", args->accel_columns,
                  "The accelerometer's three columns (default ax,ay,az)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--gravity", args->gravity,
                  "|g| in the accelerometer's units: 1 for g (default), "
                  "9.80665 for m/s^2")
      ->check(CLI::PositiveNumber);
  cmd->add_option(
         "--accel-sign", args->accel_sign,
         "1 (default): the accelerometer reads +g on the axis pointing up (the "
         "specific force); -1: it reads the gravity vector (+g pointing down), "
         "and its columns are negated before the fit")
      ->check(CLI::IsMember({1, -1}));
  cmd->add_option(
         "--field", args->field_magnitude,
         "Local field magnitude F in output units; omitted: F = 1 (relative)")
      ->check(CLI::PositiveNumber);
  cmd->add_option(
      "--axis", args->axis,
      "A body axis (+x, -y, ...): its azimuth and inclination at every pose");
  AddJsonOption(cmd, &args->json_path);
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the report");
  AddInputOptions(cmd, &args->input_options);
}

// The poses of `path`: its field columns and its accelerometer columns,
// row by row. Throws InputError for turntable columns.
std::vector<ImuPose> ReadPoses(const ImuArgs& args) {
  ReadOptions read = args.input_options.Resolve();
  read.binning = Binning::kOff;  // a row is a pose
  // Positions would name the field's columns for both reads.
  if (read.no_header || read.field_positions != std::array<int, 3>{0, 0, 0}) {
    throw CLI::ValidationError(
        "--columns",
        "imu reads its columns by name: the file needs a header, and "
        "--columns names (not positions)");
  }
  for (const std::string& c : args.accel_columns) {
    for (const std::string& f : read.field_columns) {
      if (c == f) {
        throw CLI::ValidationError("--accel-columns",
                                   "'" + c + "' is also a field column");
      }
    }
  }
  const Dataset field = ReadCsv(args.input, read);
  if (field.kind != DataKind::kFreeRotation) {
    throw InputError(args.input, 0, 0,
                     "expected one row a pose (bx,by,bz,ax,ay,az), found "
                     "turntable columns (" +
                         read.sweep_column + "," + read.angle_column + ")");
  }
  ReadOptions accel = read;
  accel.units = FieldUnits::kRaw;
  for (int j = 0; j < 3; ++j) accel.field_columns[j] = args.accel_columns[j];
  Dataset a;
  try {
    a = ReadCsv(args.input, accel);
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
  if (a.samples.size() != field.samples.size()) {
    throw InputError(args.input, 0, 0,
                     "the field's and the accelerometer's columns give " +
                         std::to_string(field.samples.size()) + " and " +
                         std::to_string(a.samples.size()) +
                         " rows: expected one pose a row");
  }
  std::vector<ImuPose> poses;
  for (std::size_t i = 0; i < field.samples.size(); ++i) {
    if (a.samples[i].line != field.samples[i].line) {
      throw InputError(args.input, field.samples[i].line, 0,
                       "the accelerometer's row is line " +
                           std::to_string(a.samples[i].line) +
                           ": expected the field's and the accelerometer's "
                           "columns on one line");
    }
    ImuPose p;
    p.b = field.samples[i].b;
    p.a = static_cast<double>(args.accel_sign) * a.samples[i].b;
    p.line = field.samples[i].line;
    poses.push_back(p);
  }
  return poses;
}

nlohmann::json ImuJson(const ImuArgs& args, const std::vector<ImuPose>& poses,
                       const ImuFitResult& r) {
  const bool usable = r.IsSolutionUsable();
  nlohmann::json j;
  j["method"] = "imu";
  j["source"] = args.input;
  j["poses"] = poses.size();
  j["status"] = ToString(r.status);
  j["failure"] = usable ? nlohmann::json(nullptr) : nlohmann::json(r.message);
  j["calibration"] =
      usable ? CalibrationJson(r.magnetometer) : nlohmann::json(nullptr);
  if (usable) {
    j["calibration"]["field"] =
        args.field_magnitude > 0.0 ? args.field_magnitude : 1.0;
    j["calibration"]["field_given"] = args.field_magnitude > 0.0;
    j["calibration"]["offset_std"] = Numbers(r.mag_offset_std);
    j["calibration"]["noise"] = Number(r.mag_noise);
    j["calibration"]["residual_rms"] = Number(r.mag_residual_rms);
    j["accelerometer"] = CalibrationJson(r.accelerometer);
    j["accelerometer"]["gravity"] = args.gravity;
    j["accelerometer"]["sign"] = args.accel_sign;
    j["accelerometer"]["offset_std"] = Numbers(r.accel_offset_std);
    j["accelerometer"]["noise"] = Number(r.accel_noise);
    j["accelerometer"]["residual_rms"] = Number(r.accel_residual_rms);
    j["alignment"] = {{"matrix", ToJson(r.alignment)},
                      {"rotation_vector_deg", ToJson(r.alignment_deg)},
                      {"rotation_vector_std_deg", Numbers(r.alignment_std_deg)},
                      {"angle_deg", Number(r.alignment_angle_deg)}};
    j["dip_deg"] = Number(r.dip_deg);
    j["dip_std_deg"] = Number(r.dip_std_deg);
    j["heading"] = {{"error_rms_deg", Number(r.heading_error_rms_deg)},
                    {"error_max_deg", Number(r.heading_error_max_deg)}};
    if (!args.axis.empty()) {
      nlohmann::json per_pose = nlohmann::json::array();
      const std::vector<AxisDirection> d = AxisDirections(r, AxisOf(args.axis));
      for (std::size_t i = 0; i < d.size(); ++i) {
        per_pose.push_back({{"line", poses[i].line},
                            {"azimuth_deg", Number(d[i].azimuth_deg)},
                            {"inclination_deg", Number(d[i].inclination_deg)}});
      }
      j["heading"]["axis"] = args.axis;
      j["heading"]["per_pose"] = per_pose;
    }
  }
  return j;
}

std::string ImuReport(const ImuArgs& args, const ImuFitResult& r) {
  std::ostringstream out;
  char buf[256];
  out << "magcal imu: " << args.input << ", " << r.poses << " poses\n";
  if (!r.IsSolutionUsable()) {
    out << "  NO CALIBRATION (" << ToString(r.status) << "): " << r.message
        << "\n";
    return out.str();
  }
  out << "  magnetometer into the accelerometer's axes, B = M (b - o):\n"
      << "    M = "
      << FormatVector(r.magnetometer.matrix.row(0).transpose(), " %13.6g")
      << "\n"
      << "        "
      << FormatVector(r.magnetometer.matrix.row(1).transpose(), " %13.6g")
      << "\n"
      << "        "
      << FormatVector(r.magnetometer.matrix.row(2).transpose(), " %13.6g")
      << "\n"
      << "    o = " << FormatVector(r.magnetometer.offset, " %13.6g") << "\n";
  std::snprintf(
      buf, sizeof buf,
      "  rotation to the accelerometer %.3f deg; dip %.3f +- %.3f deg\n"
      "  predicted heading error (level, 1 sigma): RMS %.3f deg, max %.3f "
      "deg\n",
      r.alignment_angle_deg, r.dip_deg, r.dip_std_deg, r.heading_error_rms_deg,
      r.heading_error_max_deg);
  out << buf;
  return out.str();
}

int RunImu(const ImuArgs& args) {
  RefuseOverwritingInputs({args.input}, {{"--json", args.json_path}});
  if (!args.axis.empty()) AxisOf(args.axis);  // a bad --axis before any work
  const std::vector<ImuPose> poses = ReadPoses(args);
  ImuFitOptions o;
  o.field_magnitude = args.field_magnitude;
  o.gravity = args.gravity;
  const ImuFitResult r = FitImu(poses, o);
  WriteResults(args.json_path, ImuJson(args, poses, r), args.quiet,
               ImuReport(args, r));
  return r.IsSolutionUsable() ? 0 : 3;
}

}  // namespace

Runner AddImuCommand(CLI::App& app) {
  return AddCommand<ImuArgs>(app, "imu",
                             "Calibrate a magnetometer with its accelerometer "
                             "from static poses (one row a "
                             "pose: bx,by,bz,ax,ay,az): both sensors, the "
                             "rotation between them, the dip and "
                             "the predicted heading error",
                             AddImuOptions, RunImu);
}

}  // namespace magcal::cli
