// magcal calibrate FILE.csv [--json OUT|-]
#include "cli/commands/commands.h"
#include "cli/io.h"

namespace magcal::cli {
namespace {

struct CalibrateArgs {
  std::string json_path;
  bool quiet = false;
  std::string report_dir;
  ExportCommandOptions export_options;
  std::string export_path = "-";
  CalibrateInput input;
  ImuCliOptions imu;
  CLI::App* cmd = nullptr;  // to tell which options were given
};

// The options that apply to the pipeline only, and those to --method imu
// only.
constexpr const char* kPipelineOnly[] = {
    "--gauge",     "--robust",      "--bias-correction",
    "--model",     "--no-fallback", "--keep-outliers",
    "--weighting", "--bin",         "--reverse-angles",
    "--static",    "--rate",        "--static-columns",
    "--timings"};
constexpr const char* kImuOnly[] = {
    "--accel-columns", "--gravity",        "--accel-units", "--accel-sign",
    "--accel-axes",    "--accel-instance", "--axis",        "--rolls"};

// Throws CLI::ValidationError for an option given that the method does not
// take.
void RefuseOptionsOfTheOtherMethod(const CalibrateArgs& args) {
  if (args.cmd == nullptr) return;
  if (args.input.imu) {
    for (const char* name : kPipelineOnly) {
      if (args.cmd->get_option_no_throw(name) != nullptr &&
          args.cmd->count(name) > 0) {
        throw CLI::ValidationError(
            name,
            "does not apply to --method imu (the joint fit of both "
            "sensors)");
      }
    }
    return;
  }
  for (const char* name : kImuOnly) {
    if (args.cmd->count(name) > 0) {
      throw CLI::ValidationError(name, "applies to --method imu only");
    }
  }
}

void AddCalibrateCommandOptions(CLI::App* cmd, CalibrateArgs* args) {
  AddJsonOption(cmd, &args->json_path);
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the report");
  cmd->add_option("--report", args->report_dir,
                  "Also write the report (figures and HTML page) to this "
                  "folder");
  AddExportOptions(cmd, &args->export_options, "--export", "--export-instance");
  cmd->add_option("--export-file", args->export_path,
                  "Where --export writes ('-' = standard output, default; the "
                  "report then goes to standard error)");
  AddCalibrateInputOptions(cmd, &args->input);
  AddImuCliOptions(cmd, &args->imu);
  args->cmd = cmd;
}

int RunCalibrateCommand(const CalibrateArgs& args) {
  RefuseOptionsOfTheOtherMethod(args);
  if (args.input.imu) {
    if (args.input.all_instances) {
      throw CLI::ValidationError(
          "--instance",
          "all does not apply to --method imu: the joint fit "
          "takes one magnetometer series (give its index)");
    }
    ImuCliOptions imu = args.imu;
    imu.list = args.input.list;
    imu.instance = args.input.instance;
    imu.static_detect = args.input.static_detect;
    imu.location = args.input.location;
    imu.date = args.input.date;
    return RunImuFit(args.input.file, args.input.input_options,
                     args.input.options.field_magnitude, imu, args.json_path,
                     args.quiet, args.export_options, args.export_path,
                     args.report_dir, args.input.report.gnuplot);
  }
  CalibrateOutputs outputs{args.json_path, args.report_dir, "--report", !args.quiet};
  outputs.export_options = args.export_options;
  outputs.export_path = args.export_path;
  outputs.quiet_progress = args.quiet;
  return CalibrateAndWrite(args.input, outputs);
}

}  // namespace

Runner AddCalibrateCommand(CLI::App& app) {
  return AddCommand<CalibrateArgs>(
      app, "calibrate",
      "Calibrate from a CSV file: turntable (sweep,angle_deg,bx,by,bz) or "
      "free rotation (bx,by,bz); with --method imu, the magnetometer with "
      "its accelerometer (bx,by,bz,ax,ay,az: one row a pose, turntable steps, "
      "a recording's still intervals, or a log)",
      AddCalibrateCommandOptions, RunCalibrateCommand);
}

}  // namespace magcal::cli
