// What `calibrate` and `report` share: input, static record and report.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>

#include "cli/calibrate.h"
#include "cli/commands/calibrate_run.h"
#include "cli/commands/calibration_file.h"
#include "cli/commands/commands.h"
#include "cli/input.h"
#include "cli/location.h"
#include "cli/progress.h"
#include "cli/views/json_view.h"
#include "cli/views/text_view.h"
#include "magcal/csv.h"
#include "magcal/error.h"
#include "magcal/flight_log.h"
#include "magcal/static_detect.h"

namespace magcal::cli {
namespace {

// The report options of `report` and `calibrate --report`, the static
// record's among them.
void AddReportOptions(CLI::App* cmd, CalibrateInput* input) {
  ReportCommandOptions* o = &input->report;
  cmd->add_option("--static", o->static_file,
                  "A static record (bx,by,bz[,t_s]) for the Allan deviation "
                  "figure");
  cmd->add_option("--static-columns", input->static_columns,
                  "Names of the static record's three field columns "
                  "(default: those of --columns)");
  cmd->add_option("--rate", o->rate_hz,
                  "Sample rate of the static record, Hz (default: estimated "
                  "from its t_s column)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--gnuplot", o->gnuplot, "The gnuplot program")
      ->capture_default_str();
}

// How to read the static record: as the input (`read`) but with the field
// columns of --static-columns where given.
ReadOptions StaticReadOptions(const CalibrateInput& input,
                              const ReadOptions& read) {
  ReadOptions r = read;
  if (!input.static_columns.empty()) {
    r.field_columns =
        ParseColumnNames(input.static_columns, "--static-columns");
  }
  return r;
}

// --static-detect: the static intervals of the recording `data`
// (DetectStaticIntervals, default options), their summary on standard
// error, and the dataset of their means to calibrate. Needs every sample in
// order: free rotation, not decimated.
Dataset DetectPositions(const Dataset& data, const LogContents& log,
                        StaticDetection* detection,
                        std::vector<Eigen::Vector3d>* accel,
                        std::string* accel_name) {
  if (data.kind == DataKind::kTurntable) {
    throw CLI::ValidationError(
        "--static-detect", data.source + " is turntable data (sweep and angle columns): its "
                                         "steps are its positions already");
  }
  if (data.samples.size() != data.SampleCount()) {
    throw CLI::ValidationError(
        "--static-detect", "needs every sample of " + data.source + " in order, and the file (" +
                               std::to_string(data.SampleCount()) +
                               " rows) was read binned: give --bin off");
  }
  // A log's accelerometer, where it has one: an interval must be still in
  // both (imu_tk's detector works on the accelerometer alone).
  *accel = AccelerometerAt(log.accelerometers, data, accel_name);
  if (!accel->empty()) {
    std::cerr << "static-detect: " << data.source << ": with the accelerometer "
              << *accel_name << "\n";
  }
  try {
    *detection =
        DetectStaticIntervals(data.samples, accel->empty() ? nullptr : accel);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError("--static-detect", data.source + ": " + e.what());
  }
  std::cerr << "static-detect: " << data.source << ": " << detection->summary << "\n";
  return StaticDataset(data, *detection);
}

}  // namespace

std::chrono::steady_clock::time_point& MainStart() {
  // Until main sets it: the first call (static initialization of this file
  // at the latest).
  static std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  return start;
}

void PrintTimings(const std::vector<std::pair<std::string, double>>& timings,
                  std::ostream& out) {
  const double total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - MainStart()).count();
  double sum = 0.0;
  char line[160];
  for (const auto& [stage, seconds] : timings) {
    std::snprintf(line, sizeof line, "timings: %s %.3f ms\n", stage.c_str(), 1e3 * seconds);
    out << line;
    sum += seconds;
  }
  std::snprintf(line, sizeof line, "timings: stages %.3f ms, total %.3f ms\n", 1e3 * sum,
                1e3 * total);
  out << line;
}

void AddCalibrateInputOptions(CLI::App* cmd, CalibrateInput* input) {
  cmd->add_option("file", input->file,
                  "Input CSV file, or a PX4 ULog or ArduPilot DataFlash log")
      ->required();
  AddInputOptions(cmd, &input->input_options);
  cmd->add_option_function<std::string>(
         "--instance",
         [input](const std::string& text) {
           input->instance_given = true;
           input->all_instances = text == "all";
           if (!input->all_instances) input->instance = std::stoi(text);
         },
         "A log's magnetometer series, by the index --list shows, or 'all': "
         "every compass (the default for a log of several), each reported "
         "with its device ID and exported to the slot that ID owns")
      ->check(CLI::Validator(
          [](std::string& text) {
            if (text == "all") return std::string();
            if (!text.empty() && text.size() < 6 &&
                text.find_first_not_of("0123456789") == std::string::npos)
              return std::string();
            return "'" + text + "' is neither 'all' nor an index 0, 1, ...";
          },
          "N|all"))
      ->option_text("N|all");
  cmd->add_flag("--list", input->list,
                "Print the input's series, topics and magnetometer "
                "parameters, and calibrate nothing");
  AddReportOptions(cmd, input);
  AddCalibrateOptions(cmd, &input->options, &input->imu, &input->planar);
  cmd->add_flag("--static-detect", input->static_detect,
                "A hand-held static test: find the recording's static intervals "
                "(moving variance against the record's quiet level) and calibrate "
                "their means, weighted by their standard errors; the intervals "
                "found go to standard error and the JSON (static_detect)");
  AddLocationOptions(cmd, &input->location, &input->date);
  cmd->add_option("--current-compensation", input->current_compensation,
                  "A log with a battery current: fit the field that follows "
                  "it and calibrate the readings without it; auto applies it "
                  "where significant, on wherever determined (else exit 3), "
                  "off never; exported as CAL_MAGn_*COMP or COMPASS_MOT*")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  cmd->add_flag("--timings", input->timings,
                "Print the wall time of each stage (read, each estimator, "
                "diagnostics, rendering, writing) and of the whole process to "
                "standard error");
}

void ReadStaticRecord(const ReportCommandOptions& o, const ReadOptions& read,
                      CalibrateOptions* options) {
  if (o.static_file.empty()) return;
  ReadOptions r = read;
  r.skip_rows = 0;
  r.binning = Binning::kOff;  // the Allan deviation needs every sample
  const Dataset record = ReadCsv(o.static_file, r);
  double rate_hz = o.rate_hz;
  std::string rate_note;
  if (!(rate_hz > 0) &&
      !RateFromTimeStamps(record.samples, &rate_hz, &rate_note)) {
    throw CLI::ValidationError(
        "--static", "needs --rate HZ: " + o.static_file + " has no " +
                        read.time_column +
                        " column to estimate the sample rate from");
  }
  if (!rate_note.empty()) {
    std::cerr << "report: static record " << o.static_file << ": "
              << rate_note << "\n";
  }
  for (const Sample& s : record.samples) options->static_record.push_back(s.b);
  for (const Step& s : record.steps) options->static_record.push_back(s.mean);
  options->static_rate_hz = rate_hz;
}

ExportInput ExportInputOf(const ChosenCalibration& c, FieldUnits units,
                          const std::string& source) {
  // The same as the calibration written to a file and read back.
  const CalibrationFile file{c.calibration,      units,
                             c.field_magnitude,  c.field_given,
                             ToString(c.method), source};
  return file.ToExportInput();
}

void RequireFieldForOffsetOnly(const CalibrateOptions& options) {
  if (options.fit.model == FitModel::kOffsetOnly && !(options.field_magnitude > 0.0)) {
    throw CLI::ValidationError(
        "--model",
        "offset_only holds M = I, the readings in the field's units, "
        "and needs the field they should have: give --field F (or "
        "--location, or a log with GPS)");
  }
}

namespace {

// Refuses, before anything is read, options that cannot be met: offset_only
// without --field, an export's instance out of range, the JSON and the
// export both to standard output, and outputs that name an input.
void RefuseBadOutputs(const CalibrateInput& input, const CalibrateOutputs& outputs) {
  const bool with_report = !outputs.report_dir.empty();
  // A log's GPS or --location may give F (checked again once read).
  bool is_log = false;
  try {
    is_log = DetectLogFormat(input.file) != LogFormat::kNotALog;
  } catch (const InputError&) {
    // The read says what is wrong with the file.
  }
  if (input.location.empty() && !is_log)
    RequireFieldForOffsetOnly(input.options);
  const bool exporting = outputs.export_options.given;
  if (exporting) {
    const ExportOptions& e = outputs.export_options.options;
    if (e.instance < 0 || e.instance > MaxExportInstance(e.format)) {
      throw CLI::ValidationError(
          outputs.export_options.instance_option,
          std::to_string(e.instance) + ": " + ToString(e.format) + " has sensor slots 0 to " +
              std::to_string(MaxExportInstance(e.format)));
    }
  }
  if (exporting && outputs.export_path == "-" && outputs.json_path == "-") {
    throw CLI::ValidationError(
        "--export", "the JSON (--json -) and the export both to standard "
                    "output: give --export-file PATH");
  }
  std::vector<OutputFolder> folders;
  if (with_report) {
    folders.push_back(ReportFolder(outputs.report_option, outputs.report_dir));
    // A log of several compasses: a report folder for each.
    for (int k = 0; is_log && k < 4; ++k) {
      folders.push_back(ReportFolder(outputs.report_option,
                                     CompassFolder(outputs.report_dir, k)));
    }
  }
  RefuseOverwritingInputs(
      {input.file, input.report.static_file},
      {{"--json", outputs.json_path},
       {"--export-file", exporting ? outputs.export_path : std::string()}},
      folders);
}

// Reads the input of `input` with `read` (the series --instance names, or
// every compass), with a progress line of the rows read unless `quiet`.
std::vector<Dataset> ReadWithProgress(const CalibrateInput& input,
                                      ReadOptions read, bool quiet,
                                      LogContents* contents,
                                      std::vector<int>* indices) {
  Progress reading("calibrate: rows read", ProgressWanted(quiet));
  read.progress = [&reading](std::size_t rows) {
    reading.Update(static_cast<double>(rows), 0.0);
  };
  InstanceChoice choice;
  choice.index = input.instance;
  choice.all = input.all_instances;
  choice.given = input.instance_given;
  std::vector<Dataset> data =
      ReadInputs(input.file, read, choice, contents, indices);
  reading.Finish();
  return data;
}

// Writes the JSON, the text report and the export (`export_input`, none
// without a calibration) that `outputs` ask for; `export_options` those of
// the export rendered.
void WriteOutputs(const CalibrateOutput& out, const CalibrateOutputs& outputs,
                  const std::optional<ExportInput>& export_input,
                  const ExportResult& export_result,
                  const ExportCommandOptions& export_options) {
  const bool exporting = outputs.export_options.given;
  const bool export_to_stdout = exporting && outputs.export_path == "-";
  if (export_to_stdout && out.results.calibration && outputs.print_report) {
    // The parameter file takes standard output; the report goes to stderr.
    WriteResults(outputs.json_path, out.json, true, out.report);
    std::cerr << out.report;
  } else {
    WriteResults(outputs.json_path, out.json, !outputs.print_report, out.report);
  }
  if (exporting) {
    if (!export_input) {
      std::cerr << "export: nothing written: the data determine no calibration\n";
    } else {
      WriteExport(export_result, *export_input, export_options,
                  outputs.export_path);
    }
  }
}

}  // namespace

void AddModelField(const ModelField& model, CalibrateOutput* out) {
  if (model.json.is_null()) return;
  AddFieldSource(model, &out->json);
  InsertReportLine(model.text, &out->report);
}

void AddLogSeries(const LogContents& log, int instance, CalibrateOutput* out) {
  const std::string note = OtherSeriesNote(log.magnetometers, instance);
  if (note.empty()) return;
  out->json["log_series"] = {{"magnetometers", log.magnetometers},
                             {"instance", instance}};
  InsertReportLine(note, &out->report);
}

CompassRun RunCompass(const CalibrateInput& input,
                      const CalibrateOutputs& outputs, const Dataset& data,
                      const LogContents& log, CalibrateOptions options,
                      const ModelField& model, bool text_report,
                      StageTimer* timer) {
  CompassRun run;
  run.static_detect = input.static_detect;
  run.current = CompensateCurrent(input.current_compensation, data, log, model);
  if (run.current.fitted) timer->Lap("current_compensation");
  if (input.static_detect) {
    run.positions = DetectPositions(run.Readings(data), log, &run.detection,
                                    &run.accel, &run.accel_name);
    timer->Lap("static_detect");
  }
  Progress progress("calibrate:", ProgressWanted(outputs.quiet_progress));
  options.progress = [&progress](const std::string& stage, int done,
                                 int total) {
    progress.Update(done, total, stage);
  };
  run.out = RunCalibrate(run.Calibrated(data), options, text_report);
  progress.Finish();
  timer->Add(run.out.results.timings);
  if (run.current.failed) {
    // --current-compensation on and k not determined: no calibration, in
    // the JSON, the text and the report alike (as any other failure).
    run.out.results.calibration.reset();
    run.out.results.no_calibration_reason =
        "--current-compensation on: " +
        std::string(ToString(run.current.fit.status)) + ": " +
        run.current.fit.message;
    run.out.json = ToJson(run.out.results);
    if (text_report)
      run.out.report = TextReport(run.Calibrated(data), run.out.results);
  }
  if (input.static_detect)
    run.out.json["static_detect"] = StaticDetectJson(run.detection);
  AddModelField(model, &run.out);
  AddCurrentCompensation(run.current, data.units, &run.out);
  const CalibrateResults& r = run.out.results;
  if (!r.calibration && r.fit &&
      r.fit->summary.status == FitStatus::kCoplanar) {
    // A vehicle that turns about one axis only: the 2-D calibration.
    const std::string hint =
        "the readings turn about one axis only (a ground vehicle, a boat): "
        "--model planar gives a 2-D calibration valid for that attitude";
    run.out.json["suggestion"] = hint;
    InsertReportLine(hint, &run.out.report);
  }
  return run;
}

int CalibrateAndWrite(const CalibrateInput& input,
                      const CalibrateOutputs& outputs) {
  if (input.list) {
    std::cout << ListInput(input.file, input.input_options.Resolve());
    return 0;
  }
  const bool with_report = !outputs.report_dir.empty();
  RefuseBadOutputs(input, outputs);
  const bool exporting = outputs.export_options.given;
  StageTimer timer;
  ReadOptions read = input.input_options.Resolve();
  const ReadOptions static_read = StaticReadOptions(input, read);
  read.binning = input.options.fit.binning;
  LogContents log;
  std::vector<int> indices;
  const std::vector<Dataset> datasets =
      ReadWithProgress(input, read, outputs.quiet_progress, &log, &indices);
  timer.Lap("read");
  CalibrateOptions options = input.options;
  // The field from the World Magnetic Model: at --location or the log's GPS.
  const ModelField model = FieldFromModel(input.location, input.date,
                                          input.options.field_magnitude > 0.0,
                                          datasets.front().units, log.gps);
  if (model.used) options.field_magnitude = model.field;
  RequireFieldForOffsetOnly(options);
  if (with_report && !input.report.static_file.empty()) {
    ReadStaticRecord(input.report, static_read, &options);
    timer.Lap("read_static_record");
  }
  if (input.planar) {
    return CalibratePlanar(input, outputs, datasets, indices, log, options,
                           model);
  }
  if (datasets.size() > 1) {
    return CalibrateCompasses(input, outputs, datasets, indices, log, options,
                              model, &timer);
  }
  const Dataset& data = datasets.front();
  // The export's slot, from the compass's device ID (refused before the fit).
  std::vector<int> taken;
  const SeriesSlot slot =
      SlotFor(outputs.export_options, log, indices.front(), &taken);
  ExportCommandOptions export_options = slot.export_options;
  // The text report only where it is printed.
  CompassRun run = RunCompass(input, outputs, data, log, options, model,
                              outputs.print_report, &timer);
  CalibrateOutput& out = run.out;
  AddLogSeries(log, indices.front(), &out);
  if (!slot.json.is_null()) out.json["firmware_slot"] = slot.json;
  if (!slot.note.empty()) InsertReportLine(slot.note, &out.report);
  AddMounting(input, run.Readings(data), log, indices.front(), slot, model,
              &out, &export_options);
  // Every output made in memory before the first is written: an export
  // that cannot be made (no units) leaves no JSON and no report behind.
  std::optional<ExportInput> export_input;
  ExportResult export_result;
  const bool calibrated = out.results.calibration && !run.current.failed;
  if (exporting && calibrated) {
    export_input = ExportInputOf(*out.results.calibration, out.results.units, data.source);
    AddCurrentToExport(run.current, log, &*export_input);
    export_result = RenderExport(*export_input, export_options);
  }
  if (with_report) {
    const StillRecording still = run.Still(data);
    RunReport(run.Calibrated(data), out.results, outputs.report_dir,
              input.report, ProgressWanted(outputs.quiet_progress), &out.json,
              run.Context(log, slot, &still, false));
    timer.Lap("report");
  }
  WriteOutputs(out, outputs, export_input, export_result, export_options);
  timer.Lap("write");
  if (input.timings) PrintTimings(timer.timings(), std::cerr);
  return calibrated ? 0 : kExitNoCalibration;
}

ReportContext CompassRun::Context(const LogContents& log,
                                  const SeriesSlot& slot,
                                  const StillRecording* still,
                                  bool any_current) const {
  ReportContext c;
  c.firmware = slot.known ? &slot.firmware : nullptr;
  c.still = still;
  ExportInput e;
  e.has_current_compensation = any_current;
  AddCurrentToExport(current, log, &e);
  c.has_current_compensation = e.has_current_compensation;
  c.current_per_amp = e.current_per_amp;
  c.current_compensation_type = e.current_compensation_type;
  return c;
}

ReportFiles RunReport(const Dataset& data, const CalibrateResults& results,
                      const std::string& dir, const ReportCommandOptions& o,
                      bool show_progress, const nlohmann::json* json,
                      const ReportContext& context) {
  ReportOptions options;
  if (context.firmware != nullptr) {
    (context.firmware->format == ExportFormat::kPx4 ? options.px4
                                                    : options.ardupilot) =
        *context.firmware;
  }
  if (context.still != nullptr) options.still = *context.still;
  options.out_dir = dir;
  options.result = json;
  options.gnuplot = o.gnuplot;
  options.has_current_compensation = context.has_current_compensation;
  options.current_per_amp = context.current_per_amp;
  options.current_compensation_type = context.current_compensation_type;
  // The mounting rotation found for an external PX4 compass.
  if (json != nullptr && json->contains("mounting") &&
      (*json)["mounting"].contains("export_rotation")) {
    options.px4.rotation = (*json)["mounting"]["export_rotation"].get<int>();
  }
  Progress progress("report: figures", show_progress);
  options.progress = [&progress](int done, int total) { progress.Update(done, total); };
  const ReportFiles files = WriteReport(data, results, options);
  std::cerr << "report: " << files.page << " (" << files.figures.size()
            << " figures)\n";
  if (!files.figures_drawn) std::cerr << "report: " << files.note << "\n";
  return files;
}

}  // namespace magcal::cli
