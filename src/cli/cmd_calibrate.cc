// magcal calibrate FILE.csv [--json OUT|-]
#include <iostream>
#include <memory>

#include "cli/calibrate.h"
#include "cli/commands.h"
#include "cli/html_report.h"
#include "cli/io.h"
#include "magcal/csv.h"

namespace magcal::cli {

Runner AddCalibrateCommand(CLI::App& app) {
  struct Args {
    std::string input;
    std::string json_path;
    bool quiet = false;
    std::string report_dir;
    ReportCommandOptions report;
    InputOptions input_options;
    CalibrateOptions options;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Calibrate from a CSV file: turntable (sweep,angle_deg,bx,by,bz) or "
      "free rotation (bx,by,bz)");
  cmd->add_option("file", args->input, "Input CSV file")->required();
  cmd->add_option("--json", args->json_path,
                  "Write the result as JSON to this file ('-' = stdout)");
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the report");
  cmd->add_option("--report", args->report_dir,
                  "Also write the report (figures and HTML page) to this folder");
  AddInputOptions(cmd, &args->input_options);
  AddReportOptions(cmd, &args->report);
  AddCalibrateOptions(cmd, &args->options);
  return [args]() {
    RefuseOverwritingInputs({args->input, args->report.static_file},
                            {{"--json", args->json_path}, {"--report", args->report_dir}});
    const ReadOptions read = args->input_options.Resolve();
    const Dataset data = ReadCsv(args->input, read);
    CalibrateOptions options = args->options;
    if (!args->report_dir.empty()) ReadStaticRecord(args->report, read, &options);
    const CalibrateOutput out = RunCalibrate(data, options);
    if (!args->report_dir.empty()) {
      RunReport(data, out.results, args->report_dir, args->report);
    }
    const bool json_to_stdout = args->json_path == "-";
    if (!args->json_path.empty()) {
      WriteFileAtomic(args->json_path, out.json.dump(2) + "\n");
    }
    if (!args->quiet) (json_to_stdout ? std::cerr : std::cout) << out.report;
    return out.results.calibration ? 0 : kExitNoCalibration;
  };
}

}  // namespace magcal::cli
