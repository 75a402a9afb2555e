// magcal report FILE.csv -o DIR [--json OUT|-] [--static FILE.csv [--rate HZ]]
#include "cli/commands/commands.h"
#include "cli/io.h"

namespace magcal::cli {
namespace {

struct ReportArgs {
  std::string out_dir;
  std::string json_path;
  bool quiet = false;
  CalibrateInput input;
};

void AddReportCommandOptions(CLI::App* cmd, ReportArgs* args) {
  cmd->add_option("-o,--output", args->out_dir, "Report folder")->required();
  AddJsonOption(cmd, &args->json_path);
  cmd->add_flag("-q,--quiet", args->quiet, "No progress on standard error");
  AddCalibrateInputOptions(cmd, &args->input);
}

// The report, and the JSON of `calibrate --json` where asked for.
int RunReportCommand(const ReportArgs& args) {
  if (args.input.imu) {
    throw CLI::ValidationError(
        "--method",
        "imu: the joint fit's report is written by magcal "
        "calibrate FILE --method imu --report DIR (with the "
        "accelerometer's options)");
  }
  CalibrateOutputs outputs{args.json_path, args.out_dir, "--output", false};
  outputs.quiet_progress = args.quiet;
  return CalibrateAndWrite(args.input, outputs);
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
