// magcal imu FILE.csv [--accel-columns ax,ay,az] [--gravity G] [--axis +y]
// [--json OUT|-]: the magnetometer calibrated with its accelerometer
// (magcal/imu_fit.h), one row of the file a static pose.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands/commands.h"
#include "cli/commands/imu_input.h"
#include "cli/commands/imu_options.h"
#include "cli/commands/imu_spreads.h"
#include "cli/commands/imu_text.h"
#include "cli/input.h"
#include "cli/io.h"
#include "cli/location.h"
#include "cli/report/html_report.h"
#include "cli/views/format.h"
#include "cli/views/json_view.h"
#include "internal/text_format.h"
#include "magcal/csv.h"
#include "magcal/error.h"
#include "magcal/firmware_export.h"
#include "magcal/imu_fit.h"
#include "magcal/units.h"
#include "magcal/warning.h"

namespace magcal::cli {
namespace {

// What one run of the joint fit reads and writes.
struct ImuArgs {
  std::string input;
  std::string json_path;
  double field_magnitude = 0.0;
  bool quiet = false;
  InputOptions input_options;
  ImuCliOptions imu;
  ExportCommandOptions export_options;
  std::string export_path = "-";
  std::string report_dir;
  std::string gnuplot = "gnuplot";
};

void AddImuFileOptions(CLI::App* cmd, ImuArgs* args) {
  cmd->add_option(
         "file", args->input,
         "Input CSV (one row a static pose, or a turntable's steps, or a "
         "recording with --static-detect: the field's columns bx,by,bz and "
         "the accelerometer's ax,ay,az), or a PX4 ULog or ArduPilot "
         "DataFlash log (its still intervals)")
      ->required();
  cmd->add_option(
         "--field", args->field_magnitude,
         "Local field magnitude F in output units; omitted: F = 1 (relative)")
      ->check(CLI::PositiveNumber);
  AddImuCliOptions(cmd, &args->imu);
  AddImuRecordingOptions(cmd, &args->imu);
  AddExportOptions(cmd, &args->export_options, "--export", "--export-instance");
  cmd->add_option("--export-file", args->export_path,
                  "Where --export writes ('-' = standard output, default; the "
                  "report then goes to standard error)");
  AddJsonOption(cmd, &args->json_path);
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the report");
  cmd->add_option("--report", args->report_dir,
                  "Also write the report (figures and HTML page) to this "
                  "folder");
  cmd->add_option("--gnuplot", args->gnuplot, "The gnuplot program")
      ->capture_default_str();
  AddInputOptions(cmd, &args->input_options);
}

// The accelerometer's units as its columns' names say them, all three
// alike: "g" for names like "ax_g" or "Accelerometer X (g)", "m/s2" for
// "ax_m_s2", "ax (m/s^2)", ...; "?mg" (the unit, after '?') for a unit of
// acceleration that is neither; "" where they do not say or disagree.
std::string AccelUnitsFromNames(const std::vector<std::string>& names) {
  std::string found;
  for (std::string n : names) {
    std::transform(n.begin(), n.end(), n.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    const auto ends = [&n](const std::string& tail) {
      return n.size() >= tail.size() &&
             n.compare(n.size() - tail.size(), tail.size(), tail) == 0;
    };
    // The unit as the name's last token: after '_', ' ', '(' or '[', up to
    // an optional closing ')' or ']' (so that "ax_rms2" or "(cm/s^2)" say
    // nothing).
    const bool m_s2 = ends("_m_s2") || ends("_m_s^2");
    if (!n.empty() && (n.back() == ')' || n.back() == ']')) n.pop_back();
    const std::size_t cut = n.find_last_of("_ ([");
    const std::string token = cut == std::string::npos ? "" : n.substr(cut + 1);
    std::string u;
    for (const char* ms2 : {"m/s^2", "m/s2", "ms2", "mps2"}) {
      if (token == ms2) u = "m/s2";
    }
    if (m_s2) u = "m/s2";
    if (token == "g") u = "g";
    // Units of acceleration that are neither: said, not guessed.
    for (const char* other :
         {"mg", "ug", "cm/s^2", "cm/s2", "mm/s^2", "mm/s2", "gal", "ft/s^2"}) {
      if (token == other) return "?" + token;
    }
    if (u.empty() || (!found.empty() && u != found)) return "";
    found = u;
  }
  return found;
}

// |g| and the units of the accelerometer: by --accel-units, --gravity,
// else by the columns' names, else g for a CSV file and m/s^2 for a log
// (whose accelerometers log m/s^2). Throws InputError for --accel-units g
// with a log.
void ResolveAccelerometerUnits(const std::string& path, bool is_log,
                               ImuCliOptions* imu) {
  if (is_log && imu->accel_units == "g") {
    throw InputError(path, 0, 0,
                     "the log's accelerometer is in m/s^2, not g "
                     "(--accel-units)");
  }
  if (imu->accel_units.empty() && is_log) imu->accel_units = "m/s2";
  if (imu->accel_units.empty() && !(imu->gravity > 0.0)) {
    imu->accel_units = AccelUnitsFromNames(imu->accel_columns);
    if (!imu->accel_units.empty() && imu->accel_units[0] == '?') {
      throw CLI::ValidationError(
          "--accel-units",
          "the accelerometer's columns say their units are '" +
              imu->accel_units.substr(1) +
              "', neither g nor m/s^2: give |g| in them with --gravity");
    }
    // Neither given nor named: a CSV file's accelerometer is taken in g.
    if (imu->accel_units.empty()) imu->accel_units = "g";
  }
  if (imu->gravity > 0.0) return;
  imu->gravity = imu->accel_units == "m/s2" ? kStandardGravity : 1.0;
}

nlohmann::json ImuJson(const ImuArgs& args, const ImuInput& input,
                       const ImuFitResult& r) {
  const std::vector<ImuPose>& poses = input.poses;
  const FieldUnits units = input.units;
  const bool usable = r.IsSolutionUsable();
  nlohmann::json j;
  j["method"] = "imu";
  j["source"] = args.input;
  j["poses"] = poses.size();
  j["poses_from"] = ToString(input.source);
  if (input.IsLog()) {
    j["series"] = {{"magnetometer", input.mag_series},
                   {"accelerometer", input.accel_series}};
  }
  if (input.source == ImuPoseSource::kIntervals ||
      input.source == ImuPoseSource::kLogIntervals) {
    j["static_detect"] = StaticDetectJson(input.detection);
  }
  j["status"] = ToString(r.status);
  j["failure"] = usable ? nlohmann::json(nullptr) : nlohmann::json(r.message);
  nlohmann::json warnings = nlohmann::json::array(),
                 codes = nlohmann::json::array();
  for (const Warning& w : AllWarnings(input, r)) {
    warnings.push_back(w.message);
    codes.push_back(ToString(w.code));
  }
  j["warnings"] = warnings;
  j["warning_codes"] = codes;
  j["information_ratio"] = Number(r.information_ratio);
  j["calibration"] =
      usable ? CalibrationJson(r.magnetometer) : nlohmann::json(nullptr);
  if (usable) {
    // null without --field (relative: |B| = 1), as calibrate's.
    j["calibration"]["field"] = args.field_magnitude > 0.0
                                    ? nlohmann::json(args.field_magnitude)
                                    : nlohmann::json(nullptr);
    j["calibration"]["field_given"] = args.field_magnitude > 0.0;
    // What `magcal export` and `apply` read back (cli/commands/
    // calibration_file.h): the method, the readings' units.
    j["calibration"]["method"] = "imu";
    j["calibration"]["units"] = ToString(units);
    j["calibration"]["offset_std"] = Numbers(r.mag_offset_std);
    j["calibration"]["noise"] = Number(r.mag_noise);
    j["calibration"]["residual_rms"] = Number(r.mag_residual_rms);
    j["accelerometer"] = CalibrationJson(r.accelerometer);
    j["accelerometer"]["gravity"] = args.imu.gravity;
    j["accelerometer"]["field_magnitude"] = args.imu.gravity;
    // "g", "m/s2" (given, from the names, or a log's); null where only |g|
    // was given.
    j["accelerometer"]["units"] = args.imu.accel_units.empty()
                                      ? nlohmann::json(nullptr)
                                      : nlohmann::json(args.imu.accel_units);
    j["accelerometer"]["sign"] = args.imu.accel_sign;
    j["accelerometer"]["axes"] =
        AxesMappingText(AccelAxesOf(args.imu.accel_axes));
    j["accelerometer"]["ms2_per_unit"] =
        AccelMs2PerUnit(args.imu.accel_units, args.imu.gravity);
    j["accelerometer"]["offset_std"] = Numbers(r.accel_offset_std);
    j["accelerometer"]["noise"] = Number(r.accel_noise);
    j["accelerometer"]["residual_rms"] = Number(r.accel_residual_rms);
    j["alignment"] = {{"matrix", ToJson(r.alignment)},
                      {"rotation_vector_deg", ToJson(r.alignment_deg)},
                      {"rotation_vector_std_deg", Numbers(r.alignment_std_deg)},
                      {"angle_deg", Number(r.alignment_angle_deg)},
                      {"angle_std_deg", Number(r.alignment_angle_std_deg)}};
    const Spreads spreads = SpreadsOf(r, poses, args.imu.gravity,
                                      args.field_magnitude > 0.0
                                          ? args.field_magnitude
                                          : 1.0);
    j["calibration"]["norm_spread"] = Number(spreads.mag_norm);
    j["accelerometer"]["norm_spread"] = Number(spreads.accel_norm);
    j["dip_deg"] = Number(r.dip_deg);
    j["dip_std_deg"] = Number(r.dip_std_deg);
    j["dip_spread_deg"] = Number(spreads.dip);
    j["dip_spread_raw_deg"] = Number(spreads.raw_dip);
    nlohmann::json dips = nlohmann::json::array();
    for (std::size_t i = 0; i < poses.size(); ++i) {
      dips.push_back({{"line", poses[i].line},
                      {"raw_deg", Number(spreads.raw_dips[i])},
                      {"deg", Number(spreads.dips[i])}});
    }
    j["dip_per_pose"] = dips;
    nlohmann::json by_heading = nlohmann::json::array();
    for (double e : r.heading_error_by_heading_deg)
      by_heading.push_back(Number(e));
    nlohmann::json at_poses = nlohmann::json::array();
    for (double e : r.azimuth_error_per_pose_deg) at_poses.push_back(Number(e));
    j["heading"] = {{"error_rms_deg", Number(r.heading_error_rms_deg)},
                    {"error_max_deg", Number(r.heading_error_max_deg)},
                    {"error_by_heading_deg", by_heading},
                    {"error_at_poses_axis", ToJson(r.azimuth_axis)},
                    {"error_at_poses_deg", at_poses}};
    if (!args.imu.axis.empty()) {
      // The axis (the fitted pointing axis with --rolls) at every pose, from
      // the pose's own readings.
      const Eigen::Vector3d axis = r.pointing_axis.allFinite()
                                       ? r.pointing_axis
                                       : AxisOf(args.imu.axis);
      nlohmann::json per_pose = nlohmann::json::array();
      for (std::size_t i = 0; i < poses.size(); ++i) {
        const ImuPose& q = poses[i];
        const AxisDirection d =
            AxisDirectionOf(r.accelerometer, r.magnetometer, q.a, q.b, axis);
        per_pose.push_back(
            {{"line", q.line},
             {"azimuth_deg", Number(d.azimuth_deg)},
             {"inclination_deg", Number(d.inclination_deg)},
             {"azimuth_error_deg", i < r.azimuth_error_per_pose_deg.size()
                                       ? Number(r.azimuth_error_per_pose_deg[i])
                                       : nlohmann::json(nullptr)}});
      }
      j["heading"]["axis"] = args.imu.axis;
      j["heading"]["per_pose"] = per_pose;
    }
    if (r.pointing_axis.allFinite()) {
      j["heading"]["pointing_axis"] = {
          {"body", ToJson(r.pointing_axis)},
          {"angle_deg", Number(r.pointing_axis_angle_deg)},
          {"std_deg", Number(r.pointing_axis_std_deg)}};
      nlohmann::json rolls = nlohmann::json::array();
      const std::vector<std::vector<std::size_t>> groups =
          RollsOf(args.imu.rolls, poses.size());
      for (std::size_t g = 0; g < groups.size() && g < r.targets.size(); ++g) {
        const RollSpread s = SpreadOf(r, poses, groups[g]);
        rolls.push_back(
            {{"poses", {groups[g].front() + 1, groups[g].back() + 1}},
             {"azimuth_deg", Number(r.targets[g].azimuth_deg)},
             {"inclination_deg", Number(r.targets[g].inclination_deg)},
             {"azimuth_spread_deg", Number(s.azimuth)},
             {"inclination_spread_deg", Number(s.inclination)}});
      }
      j["heading"]["rolls"] = rolls;
    }
  }
  return j;
}

// The export of the joint fit: the magnetometer into the body (its rotation
// to the accelerometer kept where the format holds one) and the
// accelerometer.
ExportInput ImuExportInput(const ImuArgs& args, const ImuFitResult& r,
                           FieldUnits units) {
  ExportInput in;
  in.calibration = r.magnetometer;
  in.units = units;
  in.field_given = args.field_magnitude > 0.0;
  in.field_magnitude = in.field_given ? args.field_magnitude : 1.0;
  in.keeps_rotation = true;
  in.rotation_to_accelerometer = true;
  in.dip_deg = r.dip_deg;
  in.has_accelerometer = true;
  in.accelerometer = r.accelerometer;
  in.accel_ms2_per_unit =
      AccelMs2PerUnit(args.imu.accel_units, args.imu.gravity);
  in.accel_axes = AccelAxes(args.imu);
  in.method = "imu";
  in.source = args.input;
  return in;
}

// The model's field in the JSON (field_source, with the fitted dip against
// the model's inclination), its warnings, and its line in the text report.
void AddImuModelField(const ModelField& model, const ImuFitResult& r,
                      nlohmann::json* json, std::string* report) {
  if (model.json.is_null()) return;
  nlohmann::json source = model.json;
  std::string line = model.text;
  if (model.used && r.IsSolutionUsable()) {
    const double d = r.dip_deg - model.earth.inclination_deg;
    source["dip_minus_inclination_deg"] = d;
    line += internal::Format(
        "; the fitted dip %.2f +- %.2f deg is %+.2f deg from it (a site's "
        "anomaly or the vehicle's own field, where well beyond its error)",
        r.dip_deg, r.dip_std_deg, d);
  }
  AddFieldSource(model, json);
  (*json)["field_source"] = source;
  InsertReportLine(line, report);
}

int RunImu(const ImuArgs& given) {
  ImuArgs args = given;
  if (args.imu.list) {
    std::cout << ListInput(args.input, args.input_options.Resolve());
    return 0;
  }
  const bool exporting = args.export_options.given;
  std::vector<std::pair<std::string, std::string>> outputs = {
      {"--json", args.json_path}};
  if (exporting) outputs.emplace_back("--export-file", args.export_path);
  std::vector<OutputFolder> folders;
  if (!args.report_dir.empty()) {
    folders.push_back(ReportFolder("--report", args.report_dir));
  }
  RefuseOverwritingInputs({args.input}, outputs, folders);
  if (exporting && args.export_path == "-" && args.json_path == "-") {
    throw CLI::ValidationError(
        "--export-file",
        "the export and --json - cannot both go to standard "
        "output: name a file for one of them");
  }
  if (!args.imu.axis.empty()) AxisOf(args.imu.axis);  // before any work
  if (!args.imu.rolls.empty() && args.imu.axis.empty()) {
    throw CLI::ValidationError(
        "--rolls", "needs --axis: the nominal pointing axis the rolls turn "
                   "about (+y for a laser along +y)");
  }
  AccelAxesOf(args.imu.accel_axes);  // before any work
  const ImuInput input = ReadImuInput(args.input, args.input_options, args.imu);
  ResolveAccelerometerUnits(args.input, input.IsLog(), &args.imu);
  // The field from the World Magnetic Model: at --location or the log's GPS.
  const ModelField model =
      FieldFromModel(args.imu.location, args.imu.date,
                     args.field_magnitude > 0.0, input.units, input.gps);
  if (model.used) args.field_magnitude = model.field;
  const std::vector<ImuPose>& poses = input.poses;
  ImuFitOptions o;
  o.field_magnitude = args.field_magnitude;
  o.gravity = args.imu.gravity;
  if (!args.imu.rolls.empty()) {
    o.pointing_groups = RollsOf(args.imu.rolls, poses.size());
    o.pointing_axis = AxisOf(args.imu.axis);
  }
  if (!args.imu.axis.empty()) o.azimuth_axis = AxisOf(args.imu.axis);
  const ImuFitResult r = FitImu(poses, o);
  // Every output made in memory before the first is written.
  nlohmann::json json = ImuJson(args, input, r);
  std::string report =
      ImuText(args.input, args.imu, args.field_magnitude, input, r);
  AddImuModelField(model, r, &json, &report);
  const std::string series_note =
      OtherSeriesNote(input.magnetometers, input.instance);
  if (!series_note.empty()) {
    json["log_series"] = {{"magnetometers", input.magnetometers},
                          {"instance", input.instance}};
    InsertReportLine(series_note, &report);
  }
  const bool export_made = exporting && r.IsSolutionUsable();
  ExportInput export_input;
  ExportResult export_result;
  if (export_made) {
    export_input = ImuExportInput(args, r, input.units);
    export_result = RenderExport(export_input, args.export_options);
  }
  const bool export_to_stdout = export_made && args.export_path == "-";
  if (!args.json_path.empty()) {
    WriteFileAtomic(args.json_path, json.dump(2) + "\n");
  }
  if (!args.report_dir.empty()) {
    ReportOptions report;
    report.out_dir = args.report_dir;
    report.gnuplot = args.gnuplot;
    const ReportFiles files = WriteImuReport(json, report);
    if (!files.note.empty()) std::cerr << "report: " << files.note << "\n";
  }
  if (!args.quiet) {
    (args.json_path == "-" || export_to_stdout ? std::cerr : std::cout)
        << report;
  }
  if (export_made) {
    WriteExport(export_result, export_input, args.export_options,
                args.export_path);
  } else if (exporting) {
    std::cerr << "export: nothing written: the poses give no calibration ("
              << ToString(r.status) << ")\n";
  }
  return r.IsSolutionUsable() ? 0 : kExitNoCalibration;
}

}  // namespace

Runner AddImuCommand(CLI::App& app) {
  return AddCommand<ImuArgs>(app, "imu",
                             "Calibrate a magnetometer with its accelerometer "
                             "from static poses (one row a pose: "
                             "bx,by,bz,ax,ay,az; a turntable's steps; a "
                             "recording's still intervals; a log): both "
                             "sensors, the rotation between them, the dip and "
                             "the predicted heading error",
                             AddImuFileOptions, RunImu);
}

int RunImuFit(const std::string& file, const InputOptions& input, double field,
              const ImuCliOptions& options, const std::string& json_path,
              bool quiet, const ExportCommandOptions& export_options,
              const std::string& export_path, const std::string& report_dir,
              const std::string& gnuplot) {
  ImuArgs args;
  args.report_dir = report_dir;
  args.gnuplot = gnuplot;
  args.export_options = export_options;
  args.export_path = export_path;
  args.input = file;
  args.input_options = input;
  args.field_magnitude = field;
  args.imu = options;
  args.json_path = json_path;
  args.quiet = quiet;
  return RunImu(args);
}

}  // namespace magcal::cli
