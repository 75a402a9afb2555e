// magcal report FILE.csv -o DIR [--static FILE.csv --rate HZ]
#include <iostream>
#include <memory>

#include "cli/calibrate.h"
#include "cli/commands.h"
#include "cli/io.h"
#include "cli/html_report.h"
#include "magcal/csv.h"

namespace magcal::cli {

void AddReportOptions(CLI::App* cmd, ReportCommandOptions* o) {
  cmd->add_option("--static", o->static_file,
                  "A static record (bx,by,bz) for the Allan deviation figure");
  cmd->add_option("--rate", o->rate_hz, "Sample rate of the static record, Hz")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--gnuplot", o->gnuplot, "The gnuplot program")
      ->capture_default_str();
}

void ReadStaticRecord(const ReportCommandOptions& o, const ReadOptions& read,
                      CalibrateOptions* options) {
  if (o.static_file.empty()) return;
  if (!(o.rate_hz > 0)) {
    throw CLI::ValidationError("--static", "needs --rate HZ");
  }
  ReadOptions r = read;
  r.skip_rows = 0;
  const Dataset record = ReadCsv(o.static_file, r);
  for (const Sample& s : record.samples) options->static_record.push_back(s.b);
  for (const Step& s : record.steps) options->static_record.push_back(s.mean);
  options->static_rate_hz = o.rate_hz;
}

ReportFiles RunReport(const Dataset& data, const CalibrateResults& results,
                      const std::string& dir, const ReportCommandOptions& o) {
  ReportOptions options;
  options.out_dir = dir;
  options.gnuplot = o.gnuplot;
  const ReportFiles files = WriteReport(data, results, options);
  std::cerr << "report: " << files.page << " (" << files.figures.size()
            << " figures)\n";
  if (!files.figures_drawn) std::cerr << "report: " << files.note << "\n";
  return files;
}

Runner AddReportCommand(CLI::App& app) {
  struct Args {
    std::string input;
    std::string out_dir;
    InputOptions input_options;
    CalibrateOptions options;
    ReportCommandOptions report;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Calibrate FILE.csv and write figures like the paper's and an HTML page "
      "to DIR");
  cmd->add_option("file", args->input, "Input CSV file")->required();
  cmd->add_option("-o,--output", args->out_dir, "Report folder")->required();
  AddInputOptions(cmd, &args->input_options);
  AddReportOptions(cmd, &args->report);
  AddCalibrateOptions(cmd, &args->options);
  return [args]() {
    RefuseOverwritingInputs({args->input, args->report.static_file},
                            {{"--output", args->out_dir}});
    const ReadOptions read = args->input_options.Resolve();
    const Dataset data = ReadCsv(args->input, read);
    CalibrateOptions options = args->options;
    ReadStaticRecord(args->report, read, &options);
    const CalibrateResults results = Calibrate(data, options);
    RunReport(data, results, args->out_dir, args->report);
    return results.calibration ? 0 : kExitNoCalibration;
  };
}

}  // namespace magcal::cli
