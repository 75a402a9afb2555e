// magcal export CAL.json --format px4|ardupilot|matlab|c|json [-o FILE]
#include <iostream>

#include "cli/commands/calibration_file.h"
#include "cli/commands/commands.h"
#include "cli/io.h"
#include "magcal/firmware_export.h"

namespace magcal::cli {
namespace {

struct ExportArgs {
  std::string calibration_file;
  std::string output = "-";
  std::string units;
  ExportCommandOptions options;
};

void AddExportCommandOptions(CLI::App* cmd, ExportArgs* args) {
  cmd->add_option("calibration", args->calibration_file,
                  "The calibration: JSON of magcal calibrate --json")
      ->required();
  cmd->add_option("-o,--output", args->output,
                  "The file to write ('-' = standard output, default)");
  cmd->add_option("--units", args->units,
                  "Units of the readings the calibration was made from "
                  "(gauss, mG, uT, nT), where the JSON does not say");
  AddExportOptions(cmd, &args->options, "--format", "--instance");
}

int RunExportCommand(const ExportArgs& args) {
  RefuseOverwritingInputs({args.calibration_file}, {{"--output", args.output}});
  CalibrationFile f = ReadCalibrationFile(args.calibration_file);
  if (!args.units.empty()) {
    FieldUnits u = FieldUnits::kRaw;
    if (!FieldUnitsFromString(args.units, &u)) {
      throw CLI::ValidationError(
          "--units", "'" + args.units + "' is not one of gauss, mG, uT, nT, raw");
    }
    if (f.units != FieldUnits::kRaw && f.units != u) {
      throw CLI::ValidationError(
          "--units", args.calibration_file + " says its readings are in " +
                         ToString(f.units) + ", not " + ToString(u));
    }
    f.units = u;
  }
  ExportInput in = f.ToExportInput();
  if (in.source.empty()) in.source = args.calibration_file;
  WriteExport(RenderExport(in, args.options), in, args.options, args.output);
  return 0;
}

}  // namespace

void AddExportOptions(CLI::App* cmd, ExportCommandOptions* options,
                      const std::string& format_option,
                      const std::string& instance_option) {
  cmd->add_option_function<std::string>(
         format_option,
         [options](const std::string& text) {
           ExportFormatFromString(text, &options->options.format);
           options->given = true;
         },
         "Firmware or tool format: px4 (QGroundControl parameter file, "
         "CAL_MAGn_*), ardupilot (.parm, COMPASS_*), matlab (A, b), c "
         "(header), json")
      ->check(CLI::IsMember({"px4", "ardupilot", "matlab", "c", "json"}))
      ->required(format_option == "--format");
  options->instance_option = instance_option;
  cmd->add_option_function<int>(
         instance_option,
         [options](int n) {
           options->options.instance = n;
           options->instance_given = true;
         },
         "The firmware's sensor slot: PX4 CAL_MAG<n> (0-3), ArduPilot "
         "compass n+1 (0-2); default: from a log, the slot whose stored ID "
         "is the compass's (else a free one), else 0")
      ->default_str("0");
  // calibrate's --export options are named after it: --export-system-id.
  const std::string prefix = format_option == "--format" ? "--" : "--export-";
  cmd->add_option(prefix + "system-id", options->options.system_id,
                  "px4: the MAVLink system (vehicle) id of the "
                  "QGroundControl file's lines")
      ->check(CLI::Range(1, 255))
      ->capture_default_str();
  cmd->add_option(prefix + "component-id", options->options.component_id,
                  "px4: the MAVLink component id of its lines")
      ->check(CLI::Range(1, 255))
      ->capture_default_str();
}

ExportResult RenderExport(const ExportInput& input, const ExportCommandOptions& options) {
  try {
    return ExportCalibration(input, options.options);
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    const std::string option =
        what.find("--instance") != std::string::npos ? options.instance_option
        : what.find("gravity vector") != std::string::npos ? "--accel-sign"
        : what.find("--accel-axes") != std::string::npos   ? "--accel-axes"
        : what.find("accelerometer") != std::string::npos  ? "--method"
                                                           : "--units";
    throw CLI::ValidationError(option, what);
  }
}

void WriteExport(const ExportResult& r, const ExportInput& input,
                 const ExportCommandOptions& options, const std::string& path) {
  WriteFileAtomic(path, r.text);
  for (const Warning& w : r.warnings)
    std::cerr << "export: warning: " << w.message << "\n";
  if (r.dropped_rotation_deg > 0.0 && !input.keeps_rotation) {
    std::cerr << "export: written in the symmetric gauge "
              << ToString(options.options.format)
              << " assumes (the calibrated field turns by "
              << r.dropped_rotation_deg
              << " deg against magcal's M; its magnitude is the same)\n";
  }
}

Runner AddExportCommand(CLI::App& app) {
  return AddCommand<ExportArgs>(
      app, "export",
      "Write a calibration (magcal calibrate --json) as firmware parameters "
      "(PX4, ArduPilot) or for MATLAB, C, JSON",
      AddExportCommandOptions, RunExportCommand);
}

}  // namespace magcal::cli
