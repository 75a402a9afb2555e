// What `calibrate` and `report` share: input, static record and report.
#include <iostream>

#include "cli/commands.h"
#include "magcal/csv.h"

namespace magcal::cli {
namespace {

// The report options of `report` and `calibrate --report`.
void AddReportOptions(CLI::App* cmd, ReportCommandOptions* o) {
  cmd->add_option("--static", o->static_file,
                  "A static record (bx,by,bz) for the Allan deviation figure");
  cmd->add_option("--rate", o->rate_hz, "Sample rate of the static record, Hz")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--gnuplot", o->gnuplot, "The gnuplot program")
      ->capture_default_str();
}

}  // namespace

void AddCalibrateInputOptions(CLI::App* cmd, CalibrateInput* input) {
  cmd->add_option("file", input->file, "Input CSV file")->required();
  AddInputOptions(cmd, &input->input_options);
  AddReportOptions(cmd, &input->report);
  AddCalibrateOptions(cmd, &input->options);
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

CalibrateJob ReadCalibrateInput(
    const CalibrateInput& input,
    const std::vector<std::pair<std::string, std::string>>& outputs,
    bool with_static) {
  RefuseOverwritingInputs({input.file, input.report.static_file}, outputs);
  const ReadOptions read = input.input_options.Resolve();
  CalibrateJob job{ReadCsv(input.file, read), input.options};
  if (with_static) ReadStaticRecord(input.report, read, &job.options);
  return job;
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

}  // namespace magcal::cli
