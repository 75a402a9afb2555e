// magcal calibrate FILE.csv [--json OUT|-]
#include "cli/calibrate.h"
#include "cli/commands.h"
#include "cli/html_report.h"
#include "cli/io.h"

namespace magcal::cli {
namespace {

struct CalibrateArgs {
  std::string json_path;
  bool quiet = false;
  std::string report_dir;
  CalibrateInput input;
};

void AddCalibrateCommandOptions(CLI::App* cmd, CalibrateArgs* args) {
  cmd->add_option("--json", args->json_path,
                  "Write the result as JSON to this file ('-' = stdout)");
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the report");
  cmd->add_option("--report", args->report_dir,
                  "Also write the report (figures and HTML page) to this "
                  "folder");
  AddCalibrateInputOptions(cmd, &args->input);
}

int RunCalibrateCommand(const CalibrateArgs& args) {
  const bool with_report = !args.report_dir.empty();
  const CalibrateJob job = ReadCalibrateInput(
      args.input, {{"--json", args.json_path}, {"--report", args.report_dir}},
      with_report);
  const CalibrateOutput out = RunCalibrate(job.data, job.options);
  if (with_report) {
    RunReport(job.data, out.results, args.report_dir, args.input.report);
  }
  WriteResults(args.json_path, out.json, args.quiet, out.report);
  return out.results.calibration ? 0 : kExitNoCalibration;
}

}  // namespace

Runner AddCalibrateCommand(CLI::App& app) {
  return AddCommand<CalibrateArgs>(
      app, "calibrate",
      "Calibrate from a CSV file: turntable (sweep,angle_deg,bx,by,bz) or "
      "free rotation (bx,by,bz)",
      AddCalibrateCommandOptions, RunCalibrateCommand);
}

}  // namespace magcal::cli
