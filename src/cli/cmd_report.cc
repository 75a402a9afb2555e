// magcal report FILE.csv -o DIR [--static FILE.csv --rate HZ]
#include "cli/calibrate.h"
#include "cli/commands.h"
#include "cli/html_report.h"

namespace magcal::cli {
namespace {

struct ReportArgs {
  std::string out_dir;
  CalibrateInput input;
};

void AddReportCommandOptions(CLI::App* cmd, ReportArgs* args) {
  cmd->add_option("-o,--output", args->out_dir, "Report folder")->required();
  AddCalibrateInputOptions(cmd, &args->input);
}

int RunReportCommand(const ReportArgs& args) {
  const CalibrateJob job =
      ReadCalibrateInput(args.input, {{"--output", args.out_dir}}, true);
  const CalibrateResults results = Calibrate(job.data, job.options);
  RunReport(job.data, results, args.out_dir, args.input.report);
  return results.calibration ? 0 : kExitNoCalibration;
}

}  // namespace

Runner AddReportCommand(CLI::App& app) {
  return AddCommand<ReportArgs>(
      app, "report",
      "Calibrate FILE.csv and write figures like the paper's and an HTML page "
      "to DIR",
      AddReportCommandOptions, RunReportCommand);
}

}  // namespace magcal::cli
