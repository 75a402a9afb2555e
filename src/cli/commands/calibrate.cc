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
};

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
}

int RunCalibrateCommand(const CalibrateArgs& args) {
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
      "free rotation (bx,by,bz)",
      AddCalibrateCommandOptions, RunCalibrateCommand);
}

}  // namespace magcal::cli
